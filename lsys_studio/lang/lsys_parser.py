"""Parse ``.lsys`` text into an :class:`~lsys_studio.lang.lsystem_model.LSystem` (grammar: ``lsys.lark``).

Words are lexed as runs of letters; a run is split here into modules: a declared multi-character
name or a player command (``absN``, ``velN``, ``QN``: :mod:`lsys_studio.music.commands`) is one
module, a note name (``C#4``, ``e&``) is one module, any other letter is a module of
its own. Every problem becomes a :class:`~lsys_studio.errors.SourceError` with a caret; lark's own
exceptions never escape.
"""

from __future__ import annotations

import bisect
import contextlib
import functools
import gc
import itertools
import math
import re
import threading
from dataclasses import replace
from pathlib import Path

from lark import Lark, Token, Tree
from lark.exceptions import LarkError, UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from lsys_studio.errors import Diagnostic, SourceError
from lsys_studio.geometry.turtle_commands import COMMANDS, SETTINGS, command_names
from lsys_studio.lang import development_syntax as dev
from lsys_studio.lang.composition_syntax import build_composition
from lsys_studio.lang.development_syntax import TimedPattern
from lsys_studio.lang.expr import (
    MAX_EXPR_DEPTH,
    Expr,
    Num,
    Var,
    args_children,
    check_expr,
    check_expr_depth,
    fold_constant,
    fold_constant_parts,
    from_tree,
    is_constant,
    suggest,
)
from lsys_studio.lang.live_syntax import check_live_names, live_binding
from lsys_studio.lang.lsys_fast_parser import FastParseError, fast_parse, fast_parse_records, window_text
from lsys_studio.lang.lsystem_model import (
    KNOWN_SETTINGS,
    RESOLVE_STRATEGIES,
    SETTING_SYNONYMS,
    LSystem,
    ModuleTemplate,
    Pattern,
    Production,
    new_pattern,
    new_production,
    new_template,
)
from lsys_studio.lang.source import Source, preprocess
from lsys_studio.lang.syntax_errors import describe_expected, find_repair, repair_diagnostic
from lsys_studio.music.commands import BY_NAME, MULTI_LETTER_NAMES
from lsys_studio.music.live import LiveBinding
from lsys_studio.music.theory import flat_spelling, parse_note_name

__all__ = ["parse_lsys", "parse_lsys_lark", "split_run", "NOTE_LETTERS", "lark_error_to_diagnostic"]

NOTE_LETTERS = frozenset("ABCDEFGabcdefg")
_ACCIDENTALS = "#&@"
_WEIGHT_TOLERANCE = 1e-6
#: The item types of a word the fast parser read as templates and (kind, text, line, column, args) items only
_FLAT_ITEMS = frozenset({ModuleTemplate, tuple})
#: The tokens a word's tree holds directly: lark's group parentheses.
_BARE_TOKEN = {"LPAR": "(", "RPAR": ")"}

_TERMINAL_TEXT = {
    "SEMI": "';'", "ARROW": "'->'", "LT": "'<'", "GT": "'>'", "COLON": "':'", "LPAR": "'('", "RPAR": "')'",
    "COMMA": "','", "EQUAL": "'='", "RUN": "a module", "SYMCHAR": "a symbol", "CALL_OPEN": "a module with parameters",
    "NAME": "a name", "NUMBER": "a number", "STRING": "a string", "INTERPRET_MODE": "'all' or 'final'",
    "STRATEGY": "a strategy "
    "(first, random, specific or specific-random)", "$END": "end of file",
}


@functools.cache
def _player_command_names() -> frozenset[str]:
    """The interpreters' multi-letter commands (player: absN, velN, QN, ...; turtle: SX, sphere, ...):
    each is one module without a declaration."""
    return MULTI_LETTER_NAMES | frozenset(command_names(multi_character_only=True))


@functools.cache
def _parser() -> Lark:
    return Lark.open(str(Path(__file__).with_name("lsys.lark")), parser="lalr", lexer="contextual",
                     propagate_positions=True, maybe_placeholders=True)


def _describe(terminals) -> str:
    return describe_expected(terminals, _TERMINAL_TEXT)


def _parse(text: str) -> Tree:
    return _parser().parse(text)


def _statement(holders: tuple[Tree, ...]) -> str | None:
    """What a ';' inserted by a repair ends, when naming it helps (see :mod:`.syntax_errors`)."""
    if holders[0].data != "axiom_stmt":
        return None
    block = next((t for t in holders if t.data in ("lsystem_stmt", "lsystem_args_stmt")), None)
    return f"the axiom of lsystem '{str(block.children[0]).rstrip('(')}'" if block is not None else "the axiom"


def lark_error_to_diagnostic(src: Source, exc: LarkError, what: str = "program", parse=None) -> Diagnostic:
    """Turn a lark exception into our Diagnostic, with a message a composer can act on. ``parse`` re-parses
    repaired text (lark's own parser unless given; :func:`_repair_parse` is as exact and linear)."""
    if isinstance(exc, UnexpectedCharacters):
        ch = src.expanded.splitlines()[exc.line - 1][exc.column - 1:exc.column] if exc.line > 0 else "?"
        if ch == "_":
            return src.diag("names may not start with '_'", exc.line, exc.column)
        return src.diag(f"unexpected character '{ch}'", exc.line, exc.column)
    if isinstance(exc, UnexpectedToken):
        repair = find_repair(parse or _parse, src.expanded, exc)
        if repair is not None and repair.decisive:
            return repair_diagnostic(src, repair, _statement)
        tok = exc.token
        expected = set(exc.expected)
        prev = getattr(exc, "token_history", None)
        prev_tok = prev[-1] if prev else None
        if tok.type == "$END":
            lines = src.expanded.splitlines() or [""]
            line = len(lines)
            if prev_tok is not None:
                line, col = prev_tok.end_line, prev_tok.end_column
            else:
                col = len(lines[-1]) + 1
            if "SEMI" in expected:
                return src.diag("missing ';' at the end of the statement", line, col)
            return src.diag(f"unexpected end of {what}; expected {_describe(expected)}", line, col)
        if tok.type in ("LBRACE", "RBRACE") and tok.type not in expected:  # braces only open 'lsystem' blocks
            return src.diag(f"unexpected character '{tok.value}'", tok.line, tok.column)
        if "SEMI" in expected and prev_tok is not None and tok.line > prev_tok.end_line:
            return src.diag("missing ';' at the end of the statement", prev_tok.end_line, prev_tok.end_column)
        if tok.type == "ARROW" and "SEMI" in expected:
            lines = src.expanded.splitlines()
            before = lines[tok.line - 1][:tok.column - 1]
            k = tok.line - 2
            while k >= 0 and not lines[k].strip():
                k -= 1
            if k >= 0 and before.strip():
                return src.diag("missing ';' at the end of the statement", k + 1, len(lines[k].rstrip()) + 1)
            return src.diag("unexpected '->': is a ';' missing before this production?", tok.line, tok.column, 2)
        if tok.type == "SEMI" and "ARROW" in expected:
            return src.diag("missing '->' between predecessor and successor", tok.line, tok.column)
        if tok.type == "NUMBER" and src.expanded.splitlines()[tok.line - 1][:tok.column - 1].rstrip().endswith(","):
            return src.diag("a timed module '(A, age)' holds one module before its age (chord notes are "
                            "separated by spaces, without commas)", tok.line, tok.column, len(str(tok)))
        if tok.type == "RPAR" and "RPAR" not in expected:
            return src.diag("unmatched ')'", tok.line, tok.column)
        if "RPAR" in expected and tok.type in ("SEMI", "ARROW"):
            return src.diag("missing ')'", tok.line, tok.column)
        if repair is not None:
            return repair_diagnostic(src, repair, _statement)
        text = str(tok.value)
        return src.diag(f"unexpected '{text}'; expected {_describe(expected)}", tok.line, tok.column, len(text))
    if isinstance(exc, UnexpectedEOF):
        return src.diag(f"unexpected end of {what}", max(1, len(src.expanded.splitlines())), 1)
    if isinstance(exc, UnexpectedInput):
        return src.diag(f"cannot parse {what} here", getattr(exc, "line", 1) or 1, getattr(exc, "column", 1) or 1)
    return src.diag(f"cannot parse {what}: {exc.__class__.__name__}", 1, 1)


def split_run(text: str, declared: frozenset[str] | set[str]) -> list[tuple[str, int]]:
    """Split a lexed run into (module name, offset) pairs; raises ValueError(message, offset)."""
    if text in declared:
        return [(text, 0)]
    out: list[tuple[str, int]] = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c in NOTE_LETTERS:
            j = i + 1
            while j < n and text[j] in _ACCIDENTALS:
                j += 1
            if j < n and text[j].isdigit():
                j += 1
            out.append((text[i:j], i))
            i = j
        elif c.isalpha() or c in _ACCIDENTALS:
            out.append((c, i))
            i += 1
        else:
            raise ValueError(f"'{text}' is not a declared module, and '{c}' cannot stand alone as a module; "
                             f"declare it with 'module {text};'", i)
    return out


class _Builder:
    """Walks the parse tree and builds the model, checking as it goes."""

    def __init__(self, src: Source):
        self.src = src
        self.declared: list[str] = []
        self.warnings: list[Diagnostic] = []
        # inside an 'lsystem NAME { ... }' block: the file's settings and seed, and the block's name/place
        self.base_settings: dict[str, float] = {}
        self.base_seed: int | None = None
        self.block: Token | None = None
        self.formals: tuple[str, ...] = ()  # an 'lsystem B(x) { }' block's parameters (development_syntax)
        self.live: tuple[LiveBinding, ...] = ()  # the file's 'live' names (lang/live_syntax), seen in blocks too
        self._live_known: tuple = (None, ())  # (live, its names): see _live_names
        self._names: tuple[int, frozenset[str]] = (-1, frozenset())  # (len(declared), names one module)
        self._runs: dict[tuple[str, bool], list[tuple[str, int]]] = {}  # runs read without a warning
        self.memo: _Memo | None = None  # productions built by the last parse of this file (top level only)

    def _module_names(self) -> frozenset[str]:
        """Declared names and the interpreters' multi-letter commands, as a set: rebuilt only when
        ``declared`` (which only grows) has grown, not for every run of letters."""
        if self._names[0] != len(self.declared):
            self._names = (len(self.declared), frozenset(self.declared) | _player_command_names())
            self._runs = {}
        return self._names[1]

    def block_builder(self, name_tok: Token, settings: dict[str, float], seed: int | None) -> _Builder:
        """A builder for the body of ``lsystem NAME { ... }``: it sees the file's modules, settings and seed."""
        sub = _Builder(self.src)
        sub.declared = list(self.declared)
        sub.warnings = self.warnings
        sub.base_settings = dict(settings)
        sub.base_seed = seed
        sub.block = name_tok
        sub.live = self.live
        return sub

    # ---- words
    def span(self, tree: Tree) -> tuple:
        """Where a statement is in the original text (for tree edits), or () inside a macro expansion."""
        m = tree.meta
        maps = self.src.colmaps
        line, end_line = m.line, m.end_line
        if (line > len(maps) or not maps[line - 1]) and (end_line > len(maps) or not maps[end_line - 1]):
            return (line, m.column, end_line, m.end_column)  # no macro on its lines: the same columns
        return self.src.original_span(line, m.column, end_line, m.end_column)

    def _pos(self, node) -> tuple[int, int]:
        if isinstance(node, Token):
            return node.line, node.column
        return node.meta.line, node.meta.column

    def _warn_unread_setting(self, name_tok: Token) -> None:
        """``set tempo = 90;``: a name LSys Studio does not read and no expression uses does nothing."""
        name = str(name_tok)
        if name in KNOWN_SETTINGS or len(re.findall(rf"\b{re.escape(name)}\b", self.src.expanded)) > 1:
            return
        hint = f" (did you mean '{SETTING_SYNONYMS[name]}'?)" if name in SETTING_SYNONYMS else \
            suggest(name, KNOWN_SETTINGS)
        self.warnings.append(self.src.diag(
            f"'set {name}' does nothing: LSys Studio reads no setting '{name}' and no expression uses it"
            f"{hint or ' (settings: ' + ', '.join(KNOWN_SETTINGS) + ')'}", name_tok.line, name_tok.column,
            len(name), "warning"))

    def _run_modules(self, text: str, line: int, column: int, with_params: bool) -> list[tuple[str, int]]:
        """The modules a run of letters ``text`` at (line, column) stands for, with their offsets, warning
        where a reading may surprise; a run already read without a warning is looked up."""
        declared = self._module_names()
        known = self._runs.get((text, with_params))
        if known is not None:
            return known
        warned = len(self.warnings)
        parts = self._read_run(text, line, column, declared, with_params)
        if len(self.warnings) == warned:
            self._runs[(text, with_params)] = parts
        return parts

    def _read_run(self, text: str, line: int, column: int, declared: frozenset[str],
                  with_params: bool) -> list[tuple[str, int]]:
        flat = flat_spelling(text) if text not in declared else None
        if flat:
            self.warnings.append(self.src.diag(
                f"'{text}' is not a flat: 'b' is the note B, so it reads as {text[0]} b{text[2:]}; the flat is '&': "
                f"write '{flat}'", line, column, len(text), "warning"))
        try:
            parts = split_run(text, declared)
        except ValueError as exc:
            msg, offset = exc.args
            raise self.src.error(msg, line, column + offset, len(text)) from None
        if with_params and len(parts) > 1:
            last = parts[-1][0]
            raise self.src.error(
                f"'{text}' is not a declared module name, so '{text}(' would read as "
                f"{' '.join(p for p, _ in parts[:-1])} {last}(...); declare it with 'module {text};' "
                f"or put spaces between the modules", line, column, len(text))
        if len(parts) > 1:
            flats = [p for p, _ in parts if "&" in p]
            if flats:
                spaced = " ".join(" ".join(p.replace("&", " & ").split()) for p, _ in parts)  # each '&' alone
                self.warnings.append(self.src.diag(
                    f"'{text}' reads as {' '.join(p for p, _ in parts)} ('{flats[0]}' is a flat note); "
                    f"for the turtle's pitch-down write spaces: '{spaced}'",
                    line, column, len(text), "warning"))
            lowers = [p for p, _ in parts if p.islower()]
            if len(lowers) >= 2 and any(p not in NOTE_LETTERS for p in lowers):
                self.warnings.append(self.src.diag(
                    f"'{text}' is not declared, so it reads as {len(parts)} modules "
                    f"({' '.join(p for p, _ in parts)}); declare it with 'module {text};' if it is one name",
                    line, column, len(text), "warning"))
        elif text in ("F&", "f&"):
            self.warnings.append(self.src.diag(
                f"'{text}' is the note {text[0]}-flat; for the turtle's F then pitch-down write '{text[0]} &'",
                line, column, len(text), "warning"))
        return parts

    def word(self, tree: Tree | None, *, pattern: bool = False) -> list:
        """Templates (or patterns) for a ``word`` subtree; groups become '(' and ')' modules."""
        if tree is None:
            return []
        checked = getattr(tree, "checked", None)  # the fast parser made every module (lsys_fast_parser)
        if checked is not None and checked.pure:
            if not checked.balanced:
                self._check_brackets(tree.children)
            return tree.children
        if checked is not None and not pattern and set(map(type, tree.children)) <= _FLAT_ITEMS:
            return self._flat_word(tree.children, checked.balanced)
        out: list = []
        stack: list = [iter(tree.children)]
        while stack:
            try:
                node = next(stack[-1])
            except StopIteration:
                stack.pop()
                continue
            if type(node) is ModuleTemplate:  # made by the fast parser: needed no declared names
                out.append(node)
                continue
            if type(node) is tuple:  # the fast parser's (kind, text, line, column, args)
                kind, text, line, col, args = node
            elif isinstance(node, Token):  # group parentheses
                kind = _BARE_TOKEN.get(node.type)
                if kind is None:
                    continue
                text, line, col, args = kind, node.line, node.column, None
            else:
                kind = node.data
                if kind == "group":
                    stack.append(iter(node.children))
                    continue
                if kind == "timed":  # (A(x), age): thesis 8.2
                    inner = self.word(Tree("word", [node.children[1]]), pattern=pattern)
                    if len(inner) != 1:
                        raise self.src.error("a timed module '(A, age)' holds one module before its age",
                                             inner[1].line, inner[1].column)
                    age = from_tree(node.children[3])
                    out.append(TimedPattern(inner[0], age) if pattern else replace(inner[0], age=age))
                    continue
                tok = node.children[0]
                text, line, col = str(tok), tok.line, tok.column
                args = tuple(from_tree(a) for a in args_children(node.children[1])) if kind == "call_module" \
                    else None
            if kind == "run":
                for name, off in self._run_modules(text, line, col, False):
                    out.append(self._make(name, None, line, col + off, pattern))
            elif kind == "call_module":
                head = text[:-1]
                name = self._run_modules(head, line, col, True)[0][0] if head[0].isalpha() else head
                out.append(self._make(name, args, line, col, pattern))
            else:  # a symbol, or a group's '(' or ')'
                out.append(self._make(text, None, line, col, pattern))
        if not pattern and not (checked is not None and checked.balanced):  # (runs and calls make no brackets)
            self._check_brackets(out)
        return out

    def _flat_word(self, items: list, balanced: bool) -> list[ModuleTemplate]:
        """:meth:`word` of a word the fast parser read as templates and items only (no timed module): the
        runs and multi-letter calls left to split by the declared names."""
        out: list = []
        append = out.append
        for node in items:
            if type(node) is ModuleTemplate:
                append(node)
                continue
            kind, text, line, col, args = node
            if kind == "run":
                for name, off in self._run_modules(text, line, col, False):
                    append(new_template(name, None, line, col + off))
            elif kind == "call_module":
                head = text[:-1]
                name = self._run_modules(head, line, col, True)[0][0] if head[0].isalpha() else head
                append(new_template(name, args, line, col))
            else:  # a symbol, or a group's '(' or ')'
                append(new_template(text, None, line, col))
        if not balanced:
            self._check_brackets(out)
        return out

    def _make(self, name: str, args: tuple[Expr, ...] | None, line: int, col: int, pattern: bool):
        if not pattern:
            return new_template(name, args, line, col)
        params: list[str] = []
        for a in args or ():
            if not isinstance(a, Var):
                raise self.src.error("formal parameters in a predecessor must be names, like A(x, y)",
                                     a.line, a.column)
            params.append(a.name)
        return new_pattern(name, tuple(params) if args is not None else None, line, col)

    def _check_brackets(self, modules: list[ModuleTemplate]) -> None:
        for open_, close, what in (("[", "]", "branch"), ("(", ")", "chord")):
            stack = []
            for m in modules:
                if m.name == open_:
                    stack.append(m)
                elif m.name == close:
                    if not stack:
                        raise self.src.error(f"unbalanced '{close}': no '{open_}' opens this {what}", m.line,
                                             m.column)
                    stack.pop()
            if stack:
                m = stack[-1]
                raise self.src.error(f"unbalanced '{open_}': this {what} is never closed with '{close}'",
                                     m.line, m.column)

    # ---- statements
    def _live(self, stmts) -> None:
        """The file's ``live`` statements (top level only; any order: they bind names for the whole file)."""
        found = [st for st in stmts if st.data == "live_stmt"]
        if not found:
            return
        if self.block is not None:
            st = found[0]
            raise self.src.error(f"'live' statements belong at the top level of the file, not inside lsystem "
                                 f"'{self.block}'", st.meta.line, st.meta.column, 4)
        settings = {}
        for st in stmts:  # the constants the arguments may name
            if st.data == "set_stmt":
                e = from_tree(st.children[1])
                check_expr(e, self.src, settings, "")
                settings[str(st.children[0])] = fold_constant(e, self.src, f"set {st.children[0]}", settings)
        bindings = [live_binding(st, self.src, settings) for st in found]
        check_live_names(bindings, self.src, settings, "a 'set' name")
        self.live = tuple(bindings)

    def _live_names(self) -> tuple[str, ...]:
        """The live names expressions may read (asked for every production: kept while ``live`` is the same)."""
        live = self.live
        known = self._live_known
        if known[0] is not live:
            known = self._live_known = (live, tuple(b.name for b in live if b.source != "notes"))
        return known[1]

    def build(self, tree: Tree) -> LSystem:
        stmts = tree.children
        explicit: list[str] = []  # names from 'module' statements: the model keeps only these
        for st in stmts:
            if st.data == "module_stmt":
                explicit.extend(str(t) for t in st.children if isinstance(t, Token) and t.type.endswith("NAME"))
                self.declared.extend(explicit)
            elif st.data == "equiv_stmt":
                self.declared.extend(str(t) for t in st.children if t.type == "RUN" and len(str(t)) > 1)
        self.declared.extend(n for n in dev.block_names(stmts) if len(n) > 1)
        self._live(stmts)
        development = []
        blocks: list[tuple[str, LSystem]] = []
        axiom: list[ModuleTemplate] | None = None
        axiom_pos = None
        axiom_span = ()
        productions: list[Production] = []
        equiv: list[tuple[str, tuple[str, ...]]] = []
        ignore: list[str] = []
        resolve = "first"
        seed = self.base_seed
        sections: tuple[str, ...] = ()
        settings: dict[str, float] = dict(self.base_settings)
        for st in stmts:
            kind = st.data
            if kind == "axiom_stmt":
                if axiom is not None:
                    raise self.src.error(f"a second axiom (the first is on line {axiom_pos[0]})",
                                         st.meta.line, st.meta.column, 5)
                axiom = self.word(st.children[0])
                axiom_pos = (st.meta.line, st.meta.column)
                axiom_span = self.span(st)
                names = dict.fromkeys([*settings, *self.formals, *self._live_names()])
                if not _clean(st.children[0], "checked", names):
                    for m in axiom:
                        for a in m.args or ():
                            if _checked_leaf(a, names):
                                continue
                            check_expr(a, self.src, names, " in an axiom")
                            fold_constant_parts(a, self.src)
                dev.check_timed_successor(self, axiom, dict.fromkeys([*settings, *self.formals]))
            elif kind == "seed_stmt":
                e = from_tree(st.children[0])
                check_expr(e, self.src, {}, "")
                value = fold_constant(e, self.src, "seed")
                if not float(value).is_integer():
                    raise self.src.error("seed must be a whole number", e.line, e.column)
                seed = int(value)
            elif kind == "resolve_stmt":
                strategy = str(st.children[0])
                assert strategy in RESOLVE_STRATEGIES
                resolve = strategy
            elif kind == "equiv_stmt":
                syms = [str(t) for t in st.children if t.type in ("RUN", "SYMCHAR")]
                equiv.append((syms[0], tuple(syms[1:])))
            elif kind == "ignore_stmt":
                ignore.extend(str(t) for t in st.children if t.type in ("RUN", "SYMCHAR"))
            elif kind == "set_stmt":
                name_tok = st.children[0]
                e = from_tree(st.children[1])
                check_expr(e, self.src, settings, "")
                settings[str(name_tok)] = fold_constant(e, self.src, f"set {name_tok}", settings)
                self._warn_unread_setting(name_tok)
            elif kind == "sections_stmt":
                if sections:
                    raise self.src.error("a second 'sections' statement", st.meta.line, st.meta.column, 8)
                sections = tuple(str(t) for t in st.children if isinstance(t, Token) and t.type == "RUN")
            elif kind == "production":
                productions.append(self.production(st, settings) if self.memo is None else
                                   self._production_again(st, settings))
            elif kind == "devfn_stmt":
                development.append(dev.development_function(self, st, settings))
            elif kind == "lsystem_args_stmt":
                blocks.append(dev.parametrised_block(self, st, settings, seed))
        composition = _composition(self, stmts, settings, seed)
        for name, block in blocks:
            if name in dict(composition["systems"]):
                raise self.src.error(f"a second lsystem named '{name}'", block.axiom[0].line if block.axiom else 1, 1)
        composition["systems"] = composition["systems"] + tuple(blocks)
        _give_spans(self, stmts, composition)
        if axiom is None and self.block is not None:
            raise self.src.error(f"lsystem '{self.block}' has no axiom: add a line like 'axiom: C;' inside its "
                                 f"braces", self.block.line, self.block.column, len(self.block))
        if axiom is None and not composition["systems"]:
            lines = self.src.text.splitlines() or [""]
            raise self.src.error("the program has no axiom: add a line like 'axiom: F;'", len(lines),
                                 len(lines[-1]) + 1, expanded=False)
        self._check_weights(productions)
        self._warn_never_applying(axiom or [], productions)
        if (self.block is None and axiom and not productions and "steps" not in settings and not development
                and not composition["systems"] and not any(m.age is not None for m in axiom)
                and _sounds_as_music(axiom, settings)):
            line, col = axiom_pos
            self.warnings.append(self.src.diag(
                "the axiom will be played twice: without 'set steps', derivation steps 0 and 1 are both played "
                "and no production changes the word; add 'set steps = 0;' to play it once", line, col, 5,
                "warning"))
        dev.check_terminal_ages(self, productions)
        dev.check_music_context(self, productions, equiv)
        model = LSystem(axiom=tuple(axiom or ()), productions=tuple(productions),
                        declared=tuple(dict.fromkeys(explicit)),
                        equiv=tuple(equiv), ignore=tuple(ignore), resolve=resolve, seed=seed,
                        settings=tuple(settings.items()), name=self.src.name, folder=self.src.folder,
                        warnings=tuple(self.warnings), source_text=self.src.text, development=tuple(development),
                        axiom_span=axiom_span, sections=sections, live=self.live, **composition)
        dev.check_development_functions(self, model)
        return dev.link_subsystems(self, model) if self.block is None else model

    def _one_pattern(self, pred: Tree) -> Pattern | None:
        """The predecessor's Pattern where it is one run of one module or one call of distinct names, as the
        fast parser gives it (``music_predecessor`` makes it the strict predecessor and nothing else); None
        for anything else, and where a check would fail (the general path words the error)."""
        if pred.data != "pred_plain":
            return None
        items = pred.children[0].children
        if len(items) != 1 or type(items[0]) is not tuple:
            return None
        kind, text, line, col, args = items[0]
        if kind == "run":
            parts = self._run_modules(text, line, col, False)
            if len(parts) != 1:
                return None
            return new_pattern(parts[0][0], None, line, col)
        if kind != "call_module":
            return None
        params = []
        for a in args:
            if type(a) is not Var or a.name in params:
                return None
            params.append(a.name)
        head = text[:-1]
        name = self._run_modules(head, line, col, True)[0][0] if head[0].isalpha() else head
        if name in ("(", ")", dev.BAR):
            return None
        return new_pattern(name, tuple(params), line, col)

    def production(self, st: Tree, settings: dict[str, float]) -> Production:
        pred, cond_tree, _arrow, succ_tree, weight_tree, _semi = st.children
        strict = self._one_pattern(pred)
        if strict is not None:
            left = right = ()
            chord = before = ()
            terminal = None
            seen = dict.fromkeys(strict.params or ())
        else:
            left, right, strict, chord, before, terminal, seen = self._predecessor(pred, settings)
        names = dict.fromkeys([*settings, *self.formals, *seen, *self._live_names()])
        condition = None
        if cond_tree is not None:
            condition = from_tree(cond_tree)
            if not _clean(st, "cond_checked", names):
                check_expr(condition, self.src, names, " in this production")
                fold_constant_parts(condition, self.src)
        successor = self.word(succ_tree) if succ_tree is not None else []
        if not _clean(succ_tree, "checked", names):
            for m in successor:
                for a in m.args or ():
                    if _checked_leaf(a, names):
                        continue
                    check_expr(a, self.src, names, " in this production")
                    fold_constant_parts(a, self.src)
        dev.check_timed_successor(self, successor, names)
        weight = None
        if weight_tree is not None:
            we = from_tree(weight_tree)
            check_expr(we, self.src, names, " in a weight")
            if not is_constant(we, settings):
                raise self.src.error("a production weight must be a constant number", we.line, we.column)
            weight = fold_constant(we, self.src, "weight", settings)
            if not (0 < weight <= 1):
                raise self.src.error(f"a production weight must be in (0, 1], not {weight:g}", we.line, we.column)
        m = st.meta
        return new_production(strict, tuple(successor), tuple(left), tuple(right), condition, weight, m.line,
                              m.column, terminal, before, chord, self.span(st))

    def _predecessor(self, pred: Tree, settings: dict[str, float]) -> tuple:
        """(left, right, strict, chord, before, terminal age, formal names) of any predecessor."""
        words = [c for c in pred.children if isinstance(c, Tree)]
        parts = [self.word(w, pattern=True) for w in words]
        left: list[Pattern] = []
        right: list[Pattern] = []
        if pred.data == "pred_plain":
            strict_w = parts[0]
        elif pred.data == "pred_left":
            left, strict_w = parts
        elif pred.data == "pred_right":
            strict_w, right = parts
        else:
            left, strict_w, right = parts
        left = dev.plain_context(self, left, "left")
        right = dev.plain_context(self, right, "right")
        if pred.data != "pred_plain":
            strict_w = dev.plain_context(self, strict_w, "strict") if len(strict_w) != 1 else strict_w
        strict, chord, before, terminal = dev.music_predecessor(self, strict_w, settings)
        if (left or right) and (before or chord):
            raise self.src.error("a predecessor matches either the word around it ('<' '>') or the music "
                                 "played ('|' and chords), not both", strict.line, strict.column)
        seen: dict[str, Pattern] = {}
        for p in (*left, strict, *right):
            for name in p.params or ():
                if name in seen:
                    raise self.src.error(f"formal parameter '{name}' appears twice in this predecessor",
                                         p.line, p.column)
                seen[name] = p
        return left, right, strict, chord, before, terminal, seen

    def _production_again(self, st: Tree, settings: dict[str, float]) -> Production:
        """:meth:`production`, or the Production (and its warnings) the last parse built from this same tree
        object (a statement the parser reused) in the same context: settings, formals, live names and
        declared module names."""
        memo = self.memo
        if memo.declared_same is None:
            declared = self._module_names()
            memo.declared_same = memo.declared == declared
            memo.declared = declared
        ctx = (tuple(settings.items()), self.formals, self._live_names())
        old = memo.before.get(id(st))
        if old is not None and old[0] is st and memo.declared_same and old[1] == ctx:
            prod, warns = old[2], old[3]
            self.warnings.extend(warns)
        else:
            n = len(self.warnings)
            prod = self.production(st, settings)
            warns = tuple(self.warnings[n:])
        memo.now[id(st)] = (st, ctx, prod, warns)
        return prod

    def _warn_never_applying(self, axiom: list[ModuleTemplate], productions: list[Production]) -> None:
        """Warn at a production whose predecessor (or context) has a parameter count no module of that name
        can have: modules come only from this system's axiom and the successors of productions that can
        apply (blocks develop on their own). Music-context productions match by sound: skipped."""
        def arities(templates) -> set[tuple[str, int]]:
            return {(t.name, len(t.args) if t.args is not None else 0) for t in templates}

        plain = [p for p in productions if not (p.before or p.chord)]
        if not plain:
            return
        made = arities(axiom) | arities(t for p in productions if p.before or p.chord for t in p.successor)
        grew = True
        while grew:  # the (name, parameter count) pairs that can ever occur
            grew = False
            for p in plain:
                if all((q.name, q.arity) in made for q in (p.strict, *p.left, *p.right)):
                    new = arities(p.successor) - made
                    made |= new
                    grew = grew or bool(new)
        counts: dict[str, list[int]] = {}
        for name, n in sorted(made):
            counts.setdefault(name, []).append(n)
        for p in plain:
            for q in (p.strict, *p.left, *p.right):
                has = counts.get(q.name)
                if has and q.arity not in has:
                    if len(has) == 1:
                        what = f"always has {has[0] or 'no'} parameter{'' if has[0] == 1 else 's'}"
                    else:
                        what = f"has {', '.join(map(str, has[:-1]))} or {has[-1]} parameters"
                    self.warnings.append(self.src.diag(f"never applies: {q.name} {what} here", q.line, q.column,
                                                       len(q.name), "warning"))
                    break

    def _check_weights(self, productions: list[Production]) -> None:
        if all(p.weight is None for p in productions):  # no weights: no group to check (keys cost)
            return
        groups: dict[tuple, list[Production]] = {}
        for p in productions:
            groups.setdefault(p.group_key(), []).append(p)
        for members in groups.values():
            weighted = [p for p in members if p.weight is not None]
            if not weighted:
                continue
            if len(weighted) != len(members):
                bare = next(p for p in members if p.weight is None)
                raise self.src.error(
                    f"this production for '{bare.strict.name}' has no weight, but other productions with the "
                    f"same predecessor and context have weights; give it one (after the successor: ': 1/2')",
                    bare.line, bare.column)
            total = math.fsum(p.weight for p in weighted)
            if abs(total - 1.0) > _WEIGHT_TOLERANCE:
                first = weighted[0]
                raise self.src.error(
                    f"the weights of the {len(weighted)} productions for '{first.strict.name}' sum to "
                    f"{total:.6g}; they must sum to 1", first.line, first.column, len(first.strict.name))


def _clean(node, attr: str, names) -> bool:
    """The fast parser saw that checking and folding what ``node`` holds would find nothing
    (:class:`~lsys_studio.lang.lsys_fast_parser.Checked`); False where it did not look (lark's trees)."""
    checked = getattr(node, attr, None)
    return checked is not None and checked.clean(names)


def _checked_leaf(e: Expr, names) -> bool:
    """A finite number or a known name: ``check_expr`` and ``fold_constant_parts`` would find nothing in it
    (most parameters of large programs are such leaves)."""
    kind = type(e)
    return (kind is Num and math.isfinite(e.value)) or (kind is Var and e.name in names)


def _give_spans(b: _Builder, stmts, composition: dict) -> None:
    """Each ``lsystem`` block and player gets its statement's span, matched by name (tree edits splice there)."""
    spans = {}
    for st in stmts:
        if st.data in ("lsystem_stmt", "player_stmt"):
            spans[(st.data[0], str(st.children[0]))] = b.span(st)
        elif st.data == "lsystem_args_stmt":
            spans[("l", str(st.children[0])[:-1])] = b.span(st)
    composition["systems"] = tuple((name, block.with_changes(span=spans.get(("l", name), ())))
                                   for name, block in composition["systems"])
    composition["players"] = tuple(replace(p, span=spans.get(("p", p.name), ())) for p in composition["players"])


def _sounds_as_music(axiom, settings) -> bool:
    """An axiom the player would sound (a note name or '.'/N) in a program that is no turtle program (no turtle
    setting, no turtle-only command): the one a second playing of would be heard."""
    if any(k in SETTINGS for k in settings) or any(m.name in COMMANDS and m.name not in BY_NAME and m.name != "F"
                                                   for m in axiom):
        return False
    return any(m.name in (".", "N") or (m.name[:1].isupper() and flat_spelling(m.name) is None
                                        and _is_note(m.name)) for m in axiom)


def _is_note(name: str) -> bool:
    try:
        return parse_note_name(name).upper
    except ValueError:
        return False


def _composition(b: _Builder, stmts, settings: dict[str, float], seed: int | None) -> dict:
    """The composition statements (lsystem blocks, players, interpret, meter): see lang/composition_syntax.py."""
    return build_composition(b, stmts, settings, seed)


def _repair_parse(text: str) -> Tree:
    """lark's tree for ``text``, or lark's exception at lark's place, in linear time: the fast parser, and
    lark only on the window of text around where the fast parser stopped (see :func:`window_text`)."""
    try:
        return fast_parse(text, trees=True)[0]
    except FastParseError as stop:
        _parser().parse(window_text(text, stop.keep))  # raises the error the whole text would
        return _parse(text)  # the window parsed: the fast parser refused valid text; lark decides


def _syntax_tree(src: Source, reuse: dict | None = None) -> tuple[Tree, list | None]:
    """The parse tree of the expanded text: the fast parser's, or, at a syntax error, lark's located message;
    and the fast parser's top-level statements (None when lark made the tree)."""
    lark_made = False
    records = None
    try:
        tree, depth, records = fast_parse_records(src.expanded, reuse=reuse)
    except FastParseError as stop:
        lark_made = True
        try:
            _parser().parse(window_text(src.expanded, stop.keep))
            tree = _parser().parse(src.expanded)  # the window parsed: lark decides on the whole text
        except LarkError as exc:
            raise SourceError(lark_error_to_diagnostic(src, exc, parse=_repair_parse)) from None
        except RecursionError:
            raise src.error("program nested too deeply", 1, 1) from None
        depth = MAX_EXPR_DEPTH + 1
    if depth > MAX_EXPR_DEPTH:  # on lark's tree (the fast parser's, node for node), for the same place
        check_expr_depth(fast_parse(src.expanded, trees=True)[0] if not lark_made else tree, src)
    return tree, records


class _Memo:
    """The productions of the last parse of a file, by tree (``before``), and those of this one (``now``)."""

    __slots__ = ("before", "now", "declared", "declared_same")

    def __init__(self, last: _Last | None):
        self.before = last.productions if last is not None else {}
        self.now: dict[int, tuple] = {}
        self.declared = last.declared if last is not None else None
        self.declared_same: bool | None = None


class _Last:
    """What the last successful parse of a file leaves for the next (the studio re-checks on every edit): its
    expanded lines, their column maps and offsets, its top-level statements and productions."""

    __slots__ = ("lines", "colmaps", "starts", "records", "productions", "declared")

    def __init__(self, src: Source, records: list, memo: _Memo):
        self.lines = src.expanded.split("\n")
        self.colmaps = src.colmaps
        self.starts = list(itertools.accumulate((len(line) + 1 for line in self.lines), initial=0))
        self.records = records
        self.productions = memo.now
        self.declared = memo.declared


_LAST: dict[tuple[str, Path | None], _Last] = {}  # by (name, folder); the few files parsed last
_LAST_KEEP = 4
_LAST_LOCK = threading.Lock()


def _reuse_map(src: Source, last: _Last) -> dict[int, tuple[int, Tree, int]]:
    """The last parse's top-level statements that lie on lines the same now (same text, same number, no
    macro expansion on them), by their offset in the new expanded text: the fast parser reuses them."""
    lines = src.expanded.split("\n")
    old = last.lines
    same_count = len(lines) == len(old)
    changed = [0]  # changed lines before each line
    count = 0
    colmaps, old_maps = src.colmaps, last.colmaps
    for i, (a, b) in enumerate(zip(old, lines, strict=False)):
        if a != b or (i < len(colmaps) and colmaps[i]) or (i < len(old_maps) and old_maps[i]):
            if not same_count:
                break
            count += 1
        changed.append(count)
    reach = len(changed) - 1  # lines compared
    starts = list(itertools.accumulate((len(line) + 1 for line in lines[:reach]), initial=0))
    old_starts = last.starts
    out = {}
    for s, e, tree, depth in last.records:
        l0 = bisect.bisect_right(old_starts, s) - 1
        l1 = bisect.bisect_right(old_starts, e - 1) - 1
        if l1 < reach and changed[l1 + 1] == changed[l0]:
            out[starts[l0] + s - old_starts[l0]] = (starts[l1] + e - old_starts[l1], tree, depth)
    return out


_GC_LOCK = threading.Lock()
_GC_HOLDERS = [0, False]  # parses running (any thread), and whether the collector was on before the first


@contextlib.contextmanager
def _collector_paused():
    """The cyclic garbage collector paused while any parse runs (it is one for the process; the studio checks
    in several threads): a large program makes hundreds of thousands of small objects and no cycles, and the
    collector's passes over them made parsing super-linear. It is back on when the last parse ends.

    Then, where nothing is frozen (``gc.freeze``: the studio's GcPolicy freezes what lives), what the parse
    made is put in the oldest generation at once (a freeze and an unfreeze: two list splices), where the
    young collections that would scan the model only to move it there (about 8 % of a large parse, and the
    collections in whatever runs next: see :func:`_scan_what_the_parse_made`) leave it: the model lives as
    long as the caller keeps it, and a full collection scans it as before. The caller's own young objects
    move with it; nothing is frozen afterwards. Where something is frozen, a large parse's objects are
    scanned once as it ends instead."""
    with _GC_LOCK:
        if _GC_HOLDERS[0] == 0:
            _GC_HOLDERS[1] = gc.isenabled()
            gc.disable()
        _GC_HOLDERS[0] += 1
    try:
        yield
    finally:
        with _GC_LOCK:
            _GC_HOLDERS[0] -= 1
            if _GC_HOLDERS[0] == 0 and _GC_HOLDERS[1]:
                moved = gc.get_freeze_count() == 0
                if moved:
                    gc.freeze()
                    gc.unfreeze()
                gc.enable()
                if not moved:
                    _scan_what_the_parse_made()


_SCAN_AFTER = 50_000  # objects made while the collector was paused that are scanned when it comes back


def _scan_what_the_parse_made() -> None:
    """The collection a large parse's objects would trigger anyway, done once, as the parse ends: left to the
    collector, they are scanned young, then again as they age, and then in the full collection their number
    sets off (one 10 000-module axiom: 78 + 78 + 99 ms), inside whatever runs next (a timed system's first
    frames). The full one only when the collector would do it too (the new objects over a quarter of the old)."""
    young = gc.get_count()[0]
    if young > _SCAN_AFTER:
        gc.collect(2 if young * 4 > len(gc.get_objects(generation=2)) else 1)


def parse_lsys(text: str, name: str = "<string>", folder: Path | None = None) -> LSystem:
    """Parse and check an ``.lsys`` program; raises :class:`SourceError` for any problem."""
    with _collector_paused():
        src = preprocess(text, name, folder)
        key = (name, folder)
        last = _LAST.get(key)
        tree, records = _syntax_tree(src, _reuse_map(src, last) if last is not None else None)
        builder = _Builder(src)
        if records is not None:
            builder.memo = _Memo(last)
        model = builder.build(tree)
        if records is not None:
            last = _Last(src, records, builder.memo)
            with _LAST_LOCK:  # the studio checks in several threads
                _LAST.pop(key, None)
                while len(_LAST) >= _LAST_KEEP:
                    _LAST.pop(next(iter(_LAST)))
                _LAST[key] = last
        return model


def parse_lsys_lark(text: str, name: str = "<string>", folder: Path | None = None) -> LSystem:
    """The reference path: lark parses the whole text (what :func:`parse_lsys` did before the fast parser);
    tests prove both give equal models and errors, benchmarks measure one beside the other."""
    src = preprocess(text, name, folder)
    try:
        tree = _parser().parse(src.expanded)
    except LarkError as exc:
        raise SourceError(lark_error_to_diagnostic(src, exc)) from None
    except RecursionError:
        raise src.error("program nested too deeply", 1, 1) from None
    check_expr_depth(tree, src)
    return _Builder(src).build(tree)
