"""Parse ``.cell`` text into a :class:`~lsys_studio.lang.cell_model.CellProgram` (grammar: ``cell.lark``).

The builder turns lark's tree into the model; :mod:`.cell_check` then resolves every name from
the current scope outwards (9.2.2.1) and checks types, arities and the access rules. Every problem
is a :class:`~lsys_studio.errors.SourceError` with a caret; lark's own exceptions never escape.
"""

from __future__ import annotations

import functools
from pathlib import Path

from lark import Lark, Token, Tree
from lark.exceptions import LarkError, UnexpectedCharacters, UnexpectedEOF, UnexpectedToken

from lsys_studio.errors import Diagnostic, SourceError, UsageError
from lsys_studio.lang.cell_check import BUILTINS, TRUTH, check_program
from lsys_studio.lang.cell_model import (
    MIN_SPACING,
    NEIGHBOURHOODS,
    POOL_KINDS,
    ROOT,
    SETTINGS,
    TYPES,
    Calc,
    CellProgram,
    CellRef,
    Context,
    Decl,
    Forward,
    GeomCmd,
    Init,
    ModuleDef,
    Param,
    Pattern,
    PoolSpec,
    Rule,
    SystemDef,
)
from lsys_studio.lang.composition_syntax import option_pairs, player_options
from lsys_studio.lang.expr import (
    Expr,
    Var,
    args_children,
    check_expr,
    check_expr_depth,
    fold_constant,
    from_tree,
    suggest,
)
from lsys_studio.lang.live_syntax import check_live_names, live_binding
from lsys_studio.lang.lsystem_model import SETTING_SYNONYMS, PlayerSpec
from lsys_studio.lang.source import Source, preprocess
from lsys_studio.lang.syntax_errors import OPERATORS, describe_expected, find_repair, repair_diagnostic
from lsys_studio.music.events import MAX_BPM, MIN_BPM, meter_events

__all__ = ["parse_cell"]

_WORDS = {
    "SEMI": "';'", "COLON": "':'", "ARROW": "'->'", "LBRACE": "'{'", "RBRACE": "'}'", "LPAR": "'('",
    "RPAR": "')'", "COMMA": "','", "LSQB": "'['", "RSQB": "']'", "NAME": "a name", "SCOPED": "a name",
    "CALL_OPEN": "a name with arguments", "SYM_OPEN": "a command", "SYMCHAR": "a command", "NUMBER": "a number",
    "STRING": "a string", "TYPE": "a type", "SYSTEM": "'system'", "MODULE": "'module'", "RULES": "'rules:'",
    "GEOM": "'geom:'", "POOL": "'pool'", "RATE": "'rate'", "ME": "'me'", "ME_OPEN": "'me('", "EQUAL": "'='",
    "$END": "end of file", "SET": "'set'", "PLAYER": "'player'", "NOTE": "a note", "NOTE_OPEN": "a note with arguments",
}


@functools.cache
def _parser() -> Lark:
    return Lark.open(str(Path(__file__).with_name("cell.lark")), parser="lalr", lexer="contextual",
                     propagate_positions=True, maybe_placeholders=True)


def _describe(expected) -> str:
    return describe_expected(expected, _WORDS)


def _parse(text: str) -> Tree:
    return _parser().parse(text)


def _statement(holders: tuple[Tree, ...]) -> str | None:
    """What a ';' inserted by a repair ends, when naming it helps (see :mod:`.syntax_errors`)."""
    if holders[0].data == "system_def":
        name, cells = holders[0].children[1], holders[0].children[-2]
        return f"the axiom of system '{name}'" if cells is not None else f"system '{name}'"
    return None


def _check_braces(src: Source) -> None:
    """Unbalanced braces get a message at the brace itself (lark would only see the end of file)."""
    stack: list[tuple[int, int]] = []
    in_string = False
    for ln, text in enumerate(src.expanded.split("\n"), 1):
        for col, ch in enumerate(text, 1):
            if ch == '"':
                in_string = not in_string
            elif in_string:
                continue
            elif ch == "{":
                stack.append((ln, col))
            elif ch == "}":
                if not stack:
                    raise src.error("unmatched '}': no '{' opens this block", ln, col)
                stack.pop()
        in_string = False
    if stack:
        ln, col = stack[-1]
        raise src.error("this '{' is never closed with '}'", ln, col)


def _unknown_type(src: Source, exc: UnexpectedToken) -> Diagnostic | None:
    """Two names in a row where a parameter or declaration is written: the first is a misspelt type."""
    prev = exc.token_history[-1] if getattr(exc, "token_history", None) else None
    expected = {t.rsplit("__", 1)[-1] for t in exc.expected}
    if prev is None or prev.type != "NAME" or exc.token.type != "NAME":
        return None
    word = str(prev)
    hint = suggest(word, TYPES)
    if expected <= {"COMMA", "RPAR"} or (expected == {"EQUAL"} and hint):  # 'integr n)' or 'integr x;'
        return src.diag(f"unknown type '{word}'{hint or ' (types: ' + ', '.join(TYPES) + ')'}", prev.line,
                        prev.column, len(word))
    return None


def _lark_diagnostic(src: Source, exc: LarkError) -> Diagnostic:
    """A lark exception as a Diagnostic a composer can act on."""
    lines = src.expanded.splitlines() or [""]
    if isinstance(exc, UnexpectedCharacters):
        ch = lines[exc.line - 1][exc.column - 1:exc.column] if 0 < exc.line <= len(lines) else "?"
        if ch == "#":
            return src.diag("'#' is only allowed in note names like C#4 and in '#define' lines", exc.line,
                            exc.column)
        return src.diag(f"unexpected character '{ch}'", exc.line, exc.column)
    if isinstance(exc, UnexpectedToken):
        unknown_type = _unknown_type(src, exc)
        if unknown_type is not None:
            return unknown_type
        repair = find_repair(_parse, src.expanded, exc)
        if repair is not None and repair.decisive:
            return repair_diagnostic(src, repair, _statement)
        tok = exc.token
        expected = set(exc.expected)
        prev = exc.token_history[-1] if getattr(exc, "token_history", None) else None
        if tok.type == "$END":
            line, col = (prev.end_line, prev.end_column) if prev is not None else (len(lines), len(lines[-1]) + 1)
            if "SEMI" in expected:
                return src.diag("missing ';' at the end of the statement", line, col)
            return src.diag(f"unexpected end of file; expected {_describe(expected)}", line, col)
        text = str(tok.value)
        base = tok.type.rsplit("__", 1)[-1]
        if "SEMI" in expected and prev is not None and (tok.type == "RBRACE" or tok.line > prev.end_line):
            return src.diag("missing ';' at the end of the statement", prev.end_line, prev.end_column)
        if tok.type in ("SEMI", "COMMA") and expected == {"EQUAL"} and prev is not None:
            return src.diag("missing '->' before the successor cells (a state calculation is 'x = value')",
                            prev.line, prev.column, len(str(prev.value)))
        if base in OPERATORS and "COLON" in expected and prev is not None and prev.type == "NAME":
            return src.diag("a rule is 'context : predicate : actions;': is the ':' before the predicate "
                            "missing?", prev.line, prev.column, len(str(prev.value)))
        if tok.type == "ARROW" and "COLON" in expected:
            return src.diag("missing ':' before '->' (a rule is 'context : predicate : actions;')", tok.line,
                            tok.column, 2)
        if tok.type in ("SEMI", "COMMA") and "ARROW" in expected and "RATE" in expected:
            return src.diag("a rule needs actions after its second ':' ('-> cells' or 'x = value')",
                            tok.line, tok.column)
        if tok.type in ("NAME", "CALL_OPEN", "ME", "ME_OPEN") and "ARROW" in expected and prev is not None \
                and prev.type == "COLON":
            return src.diag("missing '->' before the successor cells", tok.line, tok.column, len(text))
        if tok.type == "RPAR" and "RPAR" not in expected:
            return src.diag("unmatched ')'", tok.line, tok.column)
        if "RPAR" in expected and tok.type in ("SEMI", "COLON", "ARROW", "RBRACE", "LBRACE"):
            return src.diag("missing ')'", tok.line, tok.column)
        if tok.type == "COLON" and prev is not None and prev.type == "RULES":
            return src.diag("'rules' takes a single ':'", tok.line, tok.column)
        if tok.type == "NAME" and text in ("rules", "geom"):
            return src.diag(f"missing ':' after '{text}'", tok.line, tok.column + len(text))
        if repair is not None:
            return repair_diagnostic(src, repair, _statement)
        return src.diag(f"unexpected '{text}'; expected {_describe(expected)}", tok.line, tok.column, len(text))
    if isinstance(exc, UnexpectedEOF):
        return src.diag("unexpected end of file", len(lines), len(lines[-1]) + 1)
    return src.diag(f"cannot parse the program: {exc.__class__.__name__}", 1, 1)


def _rewrite_rate_of(tree: Tree) -> None:
    """``rate y`` inside an expression becomes the variable named 'rate y' (its derivative)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        for i, ch in enumerate(node.children):
            if isinstance(ch, Tree):
                if ch.data == "rate_of":
                    name = ch.children[1]
                    var = Token("NAME", f"rate {name}", line=name.line, column=name.column)
                    new = Tree("expr__var", [var], meta=ch.meta)
                    new.meta.line, new.meta.column = ch.meta.line, ch.meta.column
                    node.children[i] = new
                else:
                    stack.append(ch)


class _Builder:
    """Walks lark's tree and builds the model (positions kept for the checker and the editor)."""

    def __init__(self, src: Source):
        self.src = src
        self.warnings: list[Diagnostic] = []

    def expr(self, tree) -> Expr:
        if isinstance(tree, Tree):
            _rewrite_rate_of(tree)
            if tree.data == "rate_of":
                name = tree.children[1]

                return Var(tree.meta.line, tree.meta.column, f"rate {name}")
        return from_tree(tree)

    def args(self, tree) -> tuple[Expr, ...]:
        return tuple(self.expr(a) for a in args_children(tree))

    # ---- headers and bodies
    def params(self, tree: Tree | None) -> tuple[tuple[Param, ...], bool]:
        if tree is None:
            return (), False
        out = []
        for p in tree.children:
            if isinstance(p, Tree) and p.data == "param":
                type_tok, name_tok = p.children
                typ = TYPES[str(type_tok)] if type_tok is not None else "real"
                out.append(Param(typ, str(name_tok), name_tok.line, name_tok.column))
        return tuple(out), True

    def decl(self, tree: Tree) -> list[Decl]:
        type_tok = tree.children[0]
        out = []
        for d in tree.children[1:]:
            if isinstance(d, Tree) and d.data == "declarator":
                name_tok, init = d.children
                out.append(Decl(TYPES[str(type_tok)], str(name_tok), self.expr(init) if init is not None else None,
                                name_tok.line, name_tok.column))
        return out

    def init(self, tree: Tree) -> Init:
        names = [c for c in tree.children if isinstance(c, Token) and c.type == "NAME"]
        value = next(c for c in tree.children if isinstance(c, Tree))
        return Init(tuple(str(n) for n in names), self.expr(value), names[0].line, names[0].column)

    def forward(self, tree: Tree) -> Forward:
        kind_tok, name_tok, params, _semi = tree.children
        ps, has = self.params(params)
        return Forward(str(kind_tok), str(name_tok), ps if has else None, name_tok.line, name_tok.column)

    def pool(self, tree: Tree) -> PoolSpec:
        kind, args, neigh, wrap, limit = "list", (), None, False, None
        seen_kind = None
        for item in tree.children[1:-1]:
            if item.data == "pool_word":
                tok = item.children[0]
                word, targs = str(tok), None
            else:
                tok = item.children[0]
                word, targs = str(tok)[:-1], self.args(item.children[1])
            line, col = tok.line, tok.column
            if word in POOL_KINDS:
                if seen_kind is not None:
                    raise self.src.error(f"a pool has one kind; '{seen_kind}' was already given", line, col,
                                         len(word))
                seen_kind, kind, args = word, word, targs or ()
                want = {"list": (0, 0), "grid": (2, 2), "spatial": (1, 1)}[word]
                if not want[0] <= len(args) <= want[1]:
                    usage = {"list": "list", "grid": "grid(width, height)", "spatial": "spatial(radius)"}[word]
                    raise self.src.error(f"write the pool as '{usage}'", line, col, len(word))
            elif word in NEIGHBOURHOODS and targs is None:
                neigh = word
            elif word == "wrap" and targs is None:
                wrap = True
            elif word == "limit":
                if targs is None or len(targs) != 1:
                    raise self.src.error("write the pool-size limit as 'limit(N)'", line, col, len(word))
                limit = targs[0]
            else:
                hint = suggest(word, [*POOL_KINDS, *NEIGHBOURHOODS, "wrap", "limit"])
                raise self.src.error(f"unknown pool option '{word}'{hint}; a pool is list, grid(w, h) or "
                                     f"spatial(r), with vonneumann, moore, wrap or limit(N)", line, col, len(word))
        if kind != "grid" and (neigh or wrap):
            what = neigh or "wrap"
            raise self.src.error(f"'{what}' is an option of a grid pool, not of a {kind} pool",
                                 tree.meta.line, tree.meta.column, 4)
        return PoolSpec(kind, args, neigh, wrap, limit, tree.meta.line, tree.meta.column)

    # ---- cells, contexts, rules, geom
    def cells(self, tree: Tree | None) -> tuple[CellRef, ...]:
        if tree is None:
            return ()
        out: list[CellRef] = []
        self._cells_into(tree.children, out)
        return tuple(out)

    def _cells_into(self, children, out: list[CellRef]) -> None:
        for c in children:
            if isinstance(c, Token):
                if c.type.endswith("LPAR") or c.type.endswith("RPAR") or c.type in ("LSQB", "RSQB"):
                    out.append(CellRef(str(c), None, c.line, c.column))
                elif c.type == "ME":
                    out.append(CellRef("me", None, c.line, c.column))
                continue
            if c.data == "ref_plain":
                tok = c.children[0]
                out.append(CellRef(str(tok), None, tok.line, tok.column))
            elif c.data == "ref_call":
                tok = c.children[0]
                out.append(CellRef(str(tok)[:-1], self.args(c.children[1]), tok.line, tok.column))
            elif c.data == "me_args":
                tok = c.children[0]
                out.append(CellRef("me", self.args(c.children[1]), tok.line, tok.column))
            elif c.data == "group":
                self._cells_into(c.children, out)

    def pattern(self, node) -> Pattern:
        if isinstance(node, Token):  # me
            return Pattern("me", None, node.line, node.column)
        tok = node.children[0]
        if node.data == "pat_plain":
            return Pattern(str(tok), None, tok.line, tok.column)
        names = tuple(str(t) for t in node.children[1:] if isinstance(t, Token) and t.type == "NAME")
        return Pattern(str(tok)[:-1], names, tok.line, tok.column)

    def context(self, tree: Tree | None) -> Context | None:
        if tree is None:
            return None
        items = tree.children
        groups = [c for c in items if isinstance(c, Tree) and c.data == "cgroup"]
        if not groups:
            row = tuple(self.pattern(c) for c in items)
            mes = [p for p in row if p.name == "me"]
            if not mes:
                raise self.src.error("a context must say where the cell itself is: add 'me' (e.g. 'A(x) me')",
                                     tree.meta.line, tree.meta.column)
            if len(mes) > 1:
                raise self.src.error("'me' appears twice in this context", mes[1].line, mes[1].column, 2)
            return Context((row,), 1)
        if len(groups) != len(items):
            odd = next(c for c in items if not (isinstance(c, Tree) and c.data == "cgroup"))
            p = self.pattern(odd)
            raise self.src.error("in a two-dimensional context every row is in parentheses: "
                                 "'(A)(B me C)(D)'", p.line, p.column, len(p.name))
        rows = []
        for g in groups:
            inner = [c for c in g.children if not (isinstance(c, Token) and c.type.endswith(("LPAR", "RPAR")))]
            for c in inner:
                if isinstance(c, Tree) and c.data == "cgroup":
                    raise self.src.error("a context row cannot hold another group", c.meta.line, c.meta.column)
            rows.append(tuple(self.pattern(c) for c in inner))
        mes = [p for row in rows for p in row if p.name == "me"]
        if len(mes) != 1:
            where = mes[1] if mes else None
            line, col = (where.line, where.column) if where else (tree.meta.line, tree.meta.column)
            raise self.src.error("a two-dimensional context has 'me' exactly once, in its middle row"
                                 if mes else "a context must say where the cell itself is: add 'me'", line, col)
        for r, row in enumerate(rows):
            if not any(p.name == "me" for p in row) and len(row) % 2 == 0:
                first = row[0] if row else None
                line, col = (first.line, first.column) if first else (groups[r].meta.line, groups[r].meta.column)
                raise self.src.error(f"a context row without 'me' is centred over the cell, so it needs an odd "
                                     f"number of cells, not {len(row)}", line, col)
        return Context(tuple(rows), 2)

    def rule(self, tree: Tree) -> Rule:
        if tree.data == "rule_empty":
            ctx_tree, colon, _c2, actions, _semi = tree.children
            raise self.src.error("a rule needs a predicate between its two ':' (write TRUE for always)",
                                 colon.line, colon.column + 1)
        ctx_tree, _c1, pred_tree, _c2, actions, _semi = tree.children
        context = self.context(ctx_tree)
        predicate = self.expr(pred_tree)
        calcs: list[Calc] = []
        successor = None
        items = [c for c in actions.children if isinstance(c, Tree)]
        if not items:
            raise self.src.error("a rule needs actions after its second ':' ('-> cells' or 'x = value')",
                                 _c2.line, _c2.column + 1)
        for k, item in enumerate(items):
            if item.data == "calc":
                rates = [t for t in item.children if isinstance(t, Token) and t.type == "RATE"]
                name_tok = next(t for t in item.children if isinstance(t, Token) and t.type == "NAME")
                value = item.children[-1]
                if len(rates) > 2:
                    raise self.src.error("at most 'rate rate x' (a second derivative) is supported",
                                         rates[0].line, rates[0].column, 4)
                pos = rates[0] if rates else name_tok
                calcs.append(Calc(str(name_tok), self.expr(value), len(rates), pos.line, pos.column))
            else:
                arrow = item.children[0]
                if k != len(items) - 1:
                    nxt = items[k + 1]
                    raise self.src.error("the action '->' ends the rule: put state calculations before it",
                                         nxt.meta.line, nxt.meta.column)
                if successor is not None:
                    raise self.src.error("a rule has at most one action '->'", arrow.line, arrow.column, 2)
                successor = self.cells(item.children[1])
        line, col = (ctx_tree.meta.line, ctx_tree.meta.column) if ctx_tree is not None else (_c1.line, _c1.column)
        return Rule(predicate, tuple(calcs), successor, context, line, col)

    def geom(self, tree: Tree) -> list[GeomCmd]:
        out: list[GeomCmd] = []
        for stmt in tree.children:
            if isinstance(stmt, Tree):
                self._geom_into(stmt.children, out)
        return out

    def _geom_into(self, children, out: list[GeomCmd]) -> None:
        for c in children:
            if isinstance(c, Token):
                if c.type.endswith(("LPAR", "RPAR")) or c.type in ("LSQB", "RSQB"):
                    out.append(GeomCmd(str(c), None, c.line, c.column))
                continue
            if c.data == "g_plain":
                tok = c.children[0]
                out.append(GeomCmd(str(tok), None, tok.line, tok.column))
            elif c.data == "g_call":
                tok = c.children[0]
                out.append(GeomCmd(str(tok)[:-1], self.args(c.children[1]), tok.line, tok.column))
            elif c.data == "ggroup":
                self._geom_into(c.children, out)

    # ---- definitions
    def module(self, tree: Tree) -> ModuleDef:
        _kw, name_tok, params_tree, _lb, *items, _rb, _semi = tree.children
        params, has = self.params(params_tree)
        body: list[Decl | Init] = []
        rules: tuple[Rule, ...] | None = None
        geom: list[GeomCmd] | None = None
        for it in items:
            if isinstance(it, Token):
                continue
            kind = it.data
            if kind == "decl":
                if rules is not None or geom is not None:
                    raise self.src.error("declarations come before 'rules:' and 'geom:'", it.meta.line,
                                         it.meta.column)
                body.extend(self.decl(it))
            elif kind == "init":
                if rules is not None or geom is not None:
                    raise self.src.error("initialisations come before 'rules:' and 'geom:'", it.meta.line,
                                         it.meta.column)
                body.append(self.init(it))
            elif kind == "rules_sec":
                if rules is not None:
                    raise self.src.error("a second 'rules:' section in this module", it.meta.line,
                                         it.meta.column, 5)
                rules = tuple(self.rule(r) for r in it.children if isinstance(r, Tree))
            elif kind == "geom_sec":
                if geom is not None:
                    raise self.src.error("a second 'geom:' section in this module", it.meta.line, it.meta.column, 4)
                geom = self.geom(it)
            elif kind in ("system_def", "module_def"):
                raise self.src.error(f"a module cannot contain definitions; put this {kind[:-4]} inside a system",
                                     it.meta.line, it.meta.column, 6)
        return ModuleDef(str(name_tok), params, tuple(body), rules or (), tuple(geom or ()), name_tok.line,
                         name_tok.column, has, self._span(tree))

    def system(self, tree: Tree) -> SystemDef:
        _kw, name_tok, params_tree, _lb, *items, _rb, cells, _semi = tree.children
        params, has = self.params(params_tree)
        built, geom = self.items(items, str(name_tok))
        return SystemDef(str(name_tok), params, tuple(built), tuple(geom or ()), self.cells(cells), name_tok.line,
                         name_tok.column, has, self._span(tree))

    def _span(self, tree: Tree) -> tuple:
        """Where a definition is in the original text (for tree edits), or () inside a macro expansion."""
        m = tree.meta
        return self.src.original_span(m.line, m.column, m.end_line, m.end_column)

    def items(self, items, owner: str) -> tuple[list, list[GeomCmd] | None]:
        built: list = []
        geom = None
        pools = 0
        for it in items:
            if isinstance(it, Token):
                continue
            kind = it.data
            if kind == "system_def":
                built.append(self.system(it))
            elif kind == "module_def":
                built.append(self.module(it))
            elif kind == "decl":
                built.extend(self.decl(it))
            elif kind == "init":
                built.append(self.init(it))
            elif kind == "forward":
                built.append(self.forward(it))
            elif kind == "pool_stmt":
                pools += 1
                if pools > 1:
                    raise self.src.error(f"a second 'pool' statement in {owner}", it.meta.line, it.meta.column, 4)
                built.append(self.pool(it))
            elif kind == "geom_sec":
                if owner == ROOT:
                    raise self.src.error("the root has no geom list; put it in a system", it.meta.line,
                                         it.meta.column, 4)
                if geom is not None:
                    raise self.src.error("a second 'geom:' section in this system", it.meta.line, it.meta.column, 4)
                geom = self.geom(it)
            elif kind == "stray_rules":
                where = "at the top level" if owner == ROOT else f"in system '{owner}'"
                raise self.src.error(f"rules belong to modules, not {where} (a system has no rules, thesis "
                                     f"9.2.1)", it.meta.line, it.meta.column, 5)
            elif kind == "set_stmt":
                raise self.src.error("'set' is only allowed at the top level", it.meta.line, it.meta.column, 3)
        return built, geom

    def player(self, tree: Tree, settings: dict[str, float]) -> PlayerSpec:
        """``player NAME [: cells], option value, ...;`` with the options (and checks) of ``.lsys`` players."""
        _kw, name_tok, binds, *rest = tree.children
        cells = tuple(str(t) for t in binds.children if isinstance(t, Token) and t.type != "COLON") \
            if binds is not None else ()
        fields = player_options(self.src, option_pairs(rest), settings)
        return PlayerSpec(str(name_tok), None, line=name_tok.line, column=name_tok.column, cells=cells,
                          span=self._span(tree), **fields)

    def program(self, tree: Tree, name: str, folder: Path | None, system: str | None) -> CellProgram:
        settings: dict[str, float] = {}
        items = []
        player_trees = []
        live_trees = []
        for it in tree.children:
            if isinstance(it, Tree) and it.data == "player_stmt":
                player_trees.append(it)
            elif isinstance(it, Tree) and it.data == "live_stmt":
                live_trees.append(it)
            elif isinstance(it, Tree) and it.data == "set_stmt":
                name_tok, value_tree, _semi = it.children
                key = str(name_tok)
                if key not in SETTINGS:
                    hint = f" (did you mean '{SETTING_SYNONYMS[key]}'?)" if SETTING_SYNONYMS.get(key) in SETTINGS \
                        else suggest(key, SETTINGS)
                    raise self.src.error(f"unknown setting '{key}'{hint} (settings: {', '.join(SETTINGS)})",
                                         name_tok.line, name_tok.column, len(key))
                e = self.expr(value_tree)
                check_expr(e, self.src, {}, "")
                value = fold_constant(e, self.src, f"set {key}")
                if key in ("timestep", "resolution", "control") and not value >= MIN_SPACING:
                    raise self.src.error(f"'{key}' must be at least 1/1024 beat (a positive number of beats "
                                         f"not finer than MIDI can time), not {value:g}", e.line, e.column)
                if key == "bpm" and not MIN_BPM <= value <= MAX_BPM:
                    raise self.src.error(f"'bpm' must lie in {MIN_BPM:g}..{MAX_BPM:g}", e.line, e.column)
                if key == "pickup":
                    try:
                        meter_events(4, 4, float(value))
                    except ValueError as exc:
                        raise self.src.error(f"set pickup: {exc}", e.line, e.column) from None
                if key == "seed" and not float(value).is_integer():
                    raise self.src.error("the seed must be a whole number", e.line, e.column)
                settings[key] = float(value)
            else:
                items.append(it)
        built, _geom = self.items(items, ROOT)
        root = SystemDef(ROOT, (), tuple(built), (), (), 0, 0, False)
        if system is not None and root.find(system) is None:
            names = ", ".join(s.name for s in root.systems) or "none"
            raise UsageError(f"{name}: no top-level system '{system}' (systems: {names})")
        players = _check_players([self.player(t, settings) for t in player_trees], root, self.src)
        live = [live_binding(t, self.src, {}) for t in live_trees]
        check_live_names(live, self.src, dict.fromkeys([*TRUTH, *BUILTINS, *(d.name for d in root.definitions)]),
                         "a built-in or a definition")
        return CellProgram(root, system, tuple(settings.items()), name, folder, (), self.src.text, players,
                           tuple(live))


def parse_cell(text: str, name: str = "<string>", folder: Path | None = None, *,
               system: str | None = None) -> CellProgram:
    """Parse and check a ``.cell`` program; ``system`` picks the top-level system to run (default:
    the last one defined). Raises :class:`SourceError` for any problem in the text."""
    src = preprocess(text, name, folder)
    _check_braces(src)
    try:
        tree = _parser().parse(src.expanded)
    except LarkError as exc:
        raise SourceError(_lark_diagnostic(src, exc)) from None
    except RecursionError:
        raise src.error("program nested too deeply", 1, 1) from None
    check_expr_depth(tree, src)
    builder = _Builder(src)
    program = builder.program(tree, name, folder, system)
    warnings = check_program(program, src)
    return CellProgram(program.root, program.top, program.settings, name, folder,
                       tuple(builder.warnings) + tuple(warnings), text, program.players, program.live)


def _check_players(players: list[PlayerSpec], root: SystemDef, src: Source) -> tuple[PlayerSpec, ...]:
    """Players have distinct names, at most one is unbound (the default), and each bound name is a
    system or module of the program (a plain name binds every definition of that name)."""
    paths = [tuple(path[1:]) + (d.name,) for path, d in _definitions(root)]
    seen: dict[str, PlayerSpec] = {}
    bound_by: dict[str, str] = {}
    default = None
    for p in players:
        if p.name in seen:
            raise src.error(f"a second player named '{p.name}' (the first is on line {seen[p.name].line})",
                            p.line, p.column, len(p.name))
        seen[p.name] = p
        if not p.cells:
            if default is not None:
                raise src.error(f"players '{default.name}' and '{p.name}' are both unbound: only one player can "
                                f"play the cells no player is bound to; bind this one: 'player {p.name}: "
                                f"SYSTEM'", p.line, p.column, len(p.name))
            default = p
        for c in p.cells:
            want = tuple(c.split("::"))
            if not any(path[-len(want):] == want for path in paths):
                names = sorted({path[-1] for path in paths})
                raise src.error(f"player '{p.name}' plays '{c}', which is no system or module of this program"
                                f"{suggest(c.split('::')[-1], names)}", p.line, p.column, len(p.name))
            if c in bound_by:
                raise src.error(f"'{c}' is bound to two players, '{bound_by[c]}' and '{p.name}'", p.line,
                                p.column, len(p.name))
            bound_by[c] = p.name
    return tuple(players)


def _definitions(root: SystemDef):
    stack = [((ROOT,), root)]
    while stack:
        path, system = stack.pop()
        for d in system.definitions:
            yield path, d
            if isinstance(d, SystemDef):
                stack.append(((*path, d.name), d))
