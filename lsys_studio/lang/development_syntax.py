"""Builder for the ``.lsys`` syntax of development beyond discrete steps (called from :mod:`.lsys`).

* timed modules ``(A(x), age)`` (thesis 8.2): in a predecessor the age is the terminal age beta (a
  constant), in an axiom or successor the birth-age expression alpha;
* development functions ``g_A(x, age, T) = expr;`` (8.2.1, eq. 8.5);
* predecessors that match music (11.6.3, Table 11-1): the chord sounding now ``(C E G) -> ...``, what was
  played before ``C E | G -> ...``, or both ``(C E) | (G C) -> ...``;
* parametrised ``lsystem B(x, y) { ... }`` blocks that successors instantiate (hierarchical L-systems,
  11.5.5), and the table of blocks each system may instantiate.
"""

from __future__ import annotations

from typing import NamedTuple

from lark import Token, Tree

from lsys_studio.lang.expr import (
    CONSTANTS,
    Expr,
    Var,
    args_children,
    check_expr,
    fold_constant,
    fold_constant_parts,
    from_tree,
)
from lsys_studio.lang.lsystem_model import DevelopmentFunction, LSystem, ModuleTemplate, Pattern
from lsys_studio.music.theory import sound_token

__all__ = ["TimedPattern", "music_predecessor", "plain_context", "check_timed_successor", "check_terminal_ages",
           "check_music_context", "development_function", "check_development_functions", "parametrised_block",
           "block_names", "link_subsystems", "axiom_cycle", "BAR"]

BAR = "|"  # separates what was played before from the predecessor (Table 11-1)


class TimedPattern(NamedTuple):
    """A predecessor module written ``(A(i), beta)``: the pattern and its terminal-age expression."""

    pattern: Pattern
    age: Expr

    @property
    def line(self) -> int:
        return self.pattern.line

    @property
    def column(self) -> int:
        return self.pattern.column

    @property
    def name(self) -> str:
        return self.pattern.name


def _is(p, name: str) -> bool:
    return isinstance(p, Pattern) and p.name == name


def _events(b, items: list) -> list[tuple[Pattern, ...]]:
    """Split a run of patterns into sounding events: single modules and chord groups ``( ... )``."""
    events: list[tuple[Pattern, ...]] = []
    i = 0
    while i < len(items):
        p = items[i]
        if isinstance(p, TimedPattern):
            raise b.src.error("only the predecessor itself can carry a terminal age, not what was played "
                              "before it", p.line, p.column)
        if _is(p, ")"):
            raise b.src.error("unbalanced ')': no '(' opens this chord", p.line, p.column)
        if _is(p, "("):
            j = i + 1
            members: list[Pattern] = []
            while j < len(items) and not _is(items[j], ")"):
                q = items[j]
                if _is(q, "(") or isinstance(q, TimedPattern):
                    raise b.src.error("a chord in a predecessor holds plain notes; chords do not nest",
                                      q.line, q.column)
                members.append(q)
                j += 1
            if j == len(items):
                raise b.src.error("unbalanced '(': this chord is never closed with ')'", p.line, p.column)
            if not members:
                raise b.src.error("an empty chord '()' matches nothing; write the notes it holds", p.line,
                                  p.column)
            events.append(tuple(members))
            i = j + 1
        else:
            events.append((p,))
            i += 1
    for ev in events:
        for q in ev:
            if q.params is not None:
                raise b.src.error("notes of a chord or of what was played before are matched by name; "
                                  "they take no parameters", q.line, q.column)
    return events


def music_predecessor(b, items: list, settings: dict[str, float]):
    """(strict, chord, before, terminal_age) for a plain predecessor word of patterns.

    Raises the builder's "must be one module" error when the word is several modules without ``|``.
    """
    bar = next((k for k, p in enumerate(items) if _is(p, BAR) and k > 0 and _depth(items, k) == 0), None)
    before_items, strict_items = ([], items) if bar is None else (items[:bar], items[bar + 1:])
    if bar is not None and not strict_items:
        p = items[bar]
        raise b.src.error("nothing after '|': write the predecessor after what was played before, e.g. "
                          "'C E | G -> D'", p.line, p.column)
    if any(_is(p, BAR) and _depth(strict_items, k) == 0 for k, p in enumerate(strict_items)):
        p = next(p for k, p in enumerate(strict_items) if _is(p, BAR))
        raise b.src.error("only one '|' may separate what was played before from the predecessor",
                          p.line, p.column)
    before = tuple(_events(b, before_items))
    chord: tuple[Pattern, ...] = ()
    age = None
    if len(strict_items) == 1 and isinstance(strict_items[0], TimedPattern):
        strict, age_expr = strict_items[0]
        age = terminal_age(b, age_expr, settings, strict.name)
    elif strict_items and _is(strict_items[0], "(") and _is(strict_items[-1], ")") and \
            len(_events(b, strict_items)) == 1:
        chord = _events(b, strict_items)[0]
        strict = Pattern("(", None, strict_items[0].line, strict_items[0].column)
    elif len(strict_items) == 1 and not _is(strict_items[0], "(") and not _is(strict_items[0], ")"):
        strict = strict_items[0]
    else:
        extra = strict_items[1] if len(strict_items) > 1 else strict_items[0]
        if bar is None:
            raise b.src.error("the predecessor must be one module; write context with '<' (left) and '>' "
                              "(right), e.g. 'A > B -> C'", extra.line, extra.column)
        raise b.src.error("after '|' comes one module or one chord '( ... )'", extra.line, extra.column)
    return strict, chord, before, age


def _depth(items: list, k: int) -> int:
    depth = 0
    for p in items[:k]:
        if _is(p, "("):
            depth += 1
        elif _is(p, ")"):
            depth -= 1
    return depth


def plain_context(b, items: list, where: str) -> list[Pattern]:
    """Patterns of a '<' or '>' context: no chords, no ages."""
    for p in items:
        if isinstance(p, TimedPattern):
            raise b.src.error(f"a {where} context module carries no age", p.line, p.column)
        if _is(p, "(") or _is(p, ")"):
            raise b.src.error("chords '( ... )' cannot be used in '<' '>' context; to match the chord played "
                              "before, write it before '|': '(C E) | G -> D'", p.line, p.column)
    return items


def terminal_age(b, e: Expr, settings: dict[str, float], symbol: str) -> float:
    check_expr(e, b.src, settings, " in a terminal age (a constant)")
    value = float(fold_constant(e, b.src, "terminal age"))
    if not value > 0:
        raise b.src.error(f"the terminal age of '{symbol}' must be greater than 0, not {value:g}", e.line, e.column)
    return value


def check_timed_successor(b, successor: list[ModuleTemplate], names) -> None:
    """Check birth-age expressions; a bare unknown name suggests a chord written with commas."""
    for m in successor:
        if m.age is None:
            continue
        a = m.age
        if isinstance(a, Var) and a.name not in names:
            if a.name not in CONSTANTS:
                raise b.src.error(f"'({m.name}, {a.name})' reads as a timed module with birth age '{a.name}', "
                                  f"an unknown name; chord notes are separated by spaces: '({m.name} {a.name})'",
                                  a.line, a.column, len(a.name))
        check_expr(a, b.src, names, " in a birth age")
        fold_constant_parts(a, b.src)


def check_terminal_ages(b, productions) -> None:
    """Thesis 8.2: each symbol has at most one terminal age; timed and untimed productions do not mix."""
    ages: dict[tuple[str, int], object] = {}
    for p in productions:
        if p.chord:
            if p.terminal_age is not None:
                raise b.src.error("a chord predecessor carries no age", p.line, p.column)
            continue
        key = (p.strict.name, p.strict.arity)
        if key in ages and ages[key].terminal_age != p.terminal_age:
            first = ages[key]
            what = (f"terminal age {p.terminal_age:g}" if p.terminal_age is not None else "no terminal age")
            was = (f"terminal age {first.terminal_age:g}" if first.terminal_age is not None
                   else "no terminal age")
            raise b.src.error(f"'{p.strict.name}' has {what} here but {was} on line {first.line}; a symbol has "
                              f"one terminal age (thesis 8.2)", p.line, p.column)
        ages.setdefault(key, p)


def check_music_context(b, productions, equiv) -> None:
    """What was played before and a chord predecessor hold only what sounds: notes, '.', rests (11.6.3)."""
    equivalents = {alias: base for base, aliases in equiv for alias in aliases}
    for p in productions:
        for q in (*(q for ev in p.before for q in ev), *p.chord):
            if sound_token(q.name, equivalents) is None:
                raise b.src.error(f"'{q.name}' does not sound, so it can never have been played: what was "
                                  f"played before and chords hold upper-case notes (C, F#4), '.', rests ',' or "
                                  f"symbols made equivalent to a note ('equiv C2 {q.name};')", q.line, q.column,
                                  len(q.name))
            if p.chord and sound_token(q.name, equivalents)[0] == "rest" and q in p.chord:
                raise b.src.error("a rest cannot sound in a chord", q.line, q.column)


def development_function(b, st: Tree, settings: dict[str, float]) -> DevelopmentFunction:
    """``g_A(x, age, T) = expr;``: A's parameters, then its age, then its terminal age."""
    head = st.children[0]
    if head.data != "call_module" or not str(head.children[0]).startswith("g_"):
        tok = head.children[0]
        raise b.src.error("only a development function is written 'NAME(...) = expression;': name it g_ followed "
                          "by the module, e.g. 'g_A(x, age, T) = x * age / T;'", tok.line, tok.column, len(tok))
    tok = head.children[0]
    symbol = str(tok)[2:-1]
    if not symbol:
        raise b.src.error("name the module after 'g_', e.g. g_A(x, age, T)", tok.line, tok.column, len(tok))
    args = [from_tree(a) for a in args_children(head.children[1])]
    names: list[str] = []
    for a in args:
        if not isinstance(a, Var):
            raise b.src.error("the parameters of a development function are names: the module's parameters, "
                              "then its age, then its terminal age", a.line, a.column)
        if a.name in names:
            raise b.src.error(f"'{a.name}' appears twice in this development function", a.line, a.column)
        names.append(a.name)
    if len(names) < 2:
        raise b.src.error(f"g_{symbol} needs at least the age and terminal age: g_{symbol}(age, T) or "
                          f"g_{symbol}(x, age, T)", tok.line, tok.column, len(tok))
    expr = from_tree(st.children[1])
    check_expr(expr, b.src, dict.fromkeys([*settings, *names]), " in this development function")
    fold_constant_parts(expr, b.src)
    return DevelopmentFunction(symbol, tuple(names[:-2]), names[-2], names[-1], expr, tok.line, tok.column)


def check_development_functions(b, model: LSystem) -> None:
    """Each g_A names a module of the program, with as many parameters as that module has, once."""
    if not model.development:
        return
    arities: dict[str, set[int]] = {}
    for t in model.axiom:
        arities.setdefault(t.name, set()).add(len(t.args or ()))
    for p in model.productions:
        for t in p.successor:
            arities.setdefault(t.name, set()).add(len(t.args or ()))
        arities.setdefault(p.strict.name, set()).add(p.strict.arity)
    seen: dict[str, DevelopmentFunction] = {}
    for g in model.development:
        if g.symbol in seen:
            raise b.src.error(f"a second development function for '{g.symbol}' (the first is on line "
                              f"{seen[g.symbol].line})", g.line, g.column)
        seen[g.symbol] = g
        if g.symbol not in arities:
            raise b.src.error(f"g_{g.symbol}: no module '{g.symbol}' appears in this program", g.line, g.column)
        if len(g.params) not in arities[g.symbol]:
            want = " or ".join(str(n) for n in sorted(arities[g.symbol]))
            raise b.src.error(f"g_{g.symbol} names {len(g.params)} parameter(s) before the age and terminal age, "
                              f"but '{g.symbol}' has {want}", g.line, g.column)


def parametrised_block(b, st: Tree, settings: dict[str, float], seed) -> tuple[str, LSystem]:
    """``lsystem B(x, y) { ... }``: a block whose parameters are bound when a successor writes ``B(1, 2)``."""
    tok = st.children[0]
    name = str(tok)[:-1]
    name_tok = Token("NAME", name, line=tok.line, column=tok.column)
    if b.block is not None:
        raise b.src.error(f"'lsystem' statements belong at the top level of the file, not inside lsystem "
                          f"'{b.block}'", st.meta.line, st.meta.column, 7)
    formals: list[str] = []
    for a in (from_tree(x) for x in args_children(st.children[1])):
        if not isinstance(a, Var) or a.name in formals:
            raise b.src.error("the parameters of an lsystem block are distinct names, like 'lsystem B(x, y)'",
                              a.line, a.column)
        formals.append(a.name)
    sub = b.block_builder(name_tok, settings, seed)
    sub.formals = tuple(formals)
    body = [c for c in st.children[2:] if isinstance(c, Tree)]
    model = sub.build(Tree("start", body))
    return name, model.with_changes(formals=tuple(formals))


def block_names(stmts) -> list[str]:
    """Names of the file's lsystem blocks (declared as modules, so successors can name them)."""
    out = []
    for st in stmts:
        if st.data == "lsystem_stmt":
            out.append(str(st.children[0]))
        elif st.data == "lsystem_args_stmt":
            out.append(str(st.children[0])[:-1])
    return out


def _references(model: LSystem, names: set[str]) -> bool:
    return any(t.name in names for t in model.axiom) or any(
        t.name in names for p in model.productions for t in p.successor)


def link_subsystems(b, model: LSystem) -> LSystem:
    """Give every system that instantiates a block (11.5.5) the table of blocks, checking arities."""
    table = dict(model.systems)
    if not table:
        return model
    names = set(table)
    plain = tuple((k, v.with_changes(subsystems=())) for k, v in table.items())
    for owner in (model, *table.values()):
        for t in (*owner.axiom, *(t for p in owner.productions for t in p.successor)):
            if t.name in names:
                want = len(table[t.name].formals)
                got = len(t.args or ())
                if want != got:
                    raise b.src.error(f"lsystem '{t.name}' takes {want} parameter(s), not {got}", t.line, t.column,
                                      len(t.name))
        for p in owner.productions:
            if p.strict.name in names:
                raise b.src.error(f"'{p.strict.name}' is an lsystem block: it develops by its own rules, so no "
                                  f"production may rewrite it", p.strict.line, p.strict.column, len(p.strict.name))
    cycle = axiom_cycle(table)
    if cycle is not None:
        message, t = cycle
        raise b.src.error(message, t.line, t.column, len(t.name))
    systems = tuple((k, v.with_changes(subsystems=plain) if _references(v, names) else v) for k, v in table.items())
    model = model.with_changes(systems=systems)
    if _references(model, names):
        model = model.with_changes(subsystems=plain)
    return model


def axiom_cycle(blocks: dict[str, LSystem]) -> tuple[str, ModuleTemplate] | None:
    """Blocks whose axioms hold each other (B -> C -> B) could never finish starting an instance: the
    message and the axiom module that closes the loop, or None."""
    done: set[str] = set()

    def visit(name: str, path: list[str]):
        for t in blocks[name].axiom:
            if t.name not in blocks:
                continue
            if t.name in path:
                return [*path[path.index(t.name):], t.name], t
            if t.name not in done:
                found = visit(t.name, [*path, t.name])
                if found:
                    return found
        done.add(name)
        return None

    for name in blocks:
        if name not in done:
            found = visit(name, [name])
            if found:
                chain, t = found
                return (f"lsystem '{chain[-2]}' holds '{t.name}' in its axiom, which leads back to itself "
                        f"({' -> '.join(chain)}): its instances could never finish starting"), t
    return None
