"""Mutation operators shared by every genotype language: expression trees (thesis 10.3.2.1, D.1-D.5),
module sequences (10.3.1, A.1-A.4) and bracket balancing.

The operators build new immutable nodes and never touch the originals. A :class:`Mutator` carries the
seeded generator, the probabilities and a log of what was done, so a run is repeatable and explainable.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

from lsys_studio.evolve.probabilities import Probabilities
from lsys_studio.lang.expr import (
    Binary,
    Call,
    Expr,
    Num,
    Str,
    Unary,
    Var,
    expr_text,
    map_children,
    subexpressions,
)
from lsys_studio.lang.functions import CONSTANTS

__all__ = ["Mutator", "ARITHMETIC", "ARITHMETIC_WEIGHTS", "RELATIONAL", "LOGICAL", "MAX_EXPR_NODES", "make_num", "perturb",
           "node_count", "mutate_expr", "printable", "random_operand", "random_comparison", "negate_comparison",
           "mutate_sequence", "sequence_op", "balance", "rename_vars", "numbers_in"]

ARITHMETIC = ("+", "-", "*", "/", "^")  # the thesis's binary operators (10.3.2.1)
#: How often each is drawn: a power overflows or leaves the reals far more often than the others.
ARITHMETIC_WEIGHTS = {"+": 1.0, "-": 1.0, "*": 1.0, "/": 0.75, "^": 0.25}
RELATIONAL = ("<=", ">=", "<", ">", "==", "!=")  # what conditions are made of (C.1)
LOGICAL = ("&&", "||")
_OPPOSITE = {"<=": ">", ">": "<=", ">=": "<", "<": ">=", "==": "!=", "!=": "=="}
MAX_EXPR_NODES = 24  # D.4 stops growing an expression beyond this many nodes
_D_KEYS = ("D.1", "D.2", "D.3", "D.4", "D.5")


@dataclass
class Mutator:
    """The seeded generator, the probabilities, and the log of one mutation."""

    rng: random.Random
    probabilities: Probabilities = field(default_factory=Probabilities)
    log: list[str] = field(default_factory=list)
    constants: tuple[float, ...] = (1.0, 2.0)  # values seen in the genotype: a scale for new numbers

    def chance(self, key: str) -> bool:
        p = self.probabilities[key]
        return p > 0 and self.rng.random() < p

    def note(self, key: str, text: str) -> None:
        self.log.append(f"{key}: {text}")


# ---------------------------------------------------------------- numbers and small expressions

def make_num(value: float) -> Expr:
    """A constant as the parser would build it: negative numbers are a unary minus on a literal."""
    value = float(value) + 0.0  # no -0.0
    return Num(0, 0, value) if value >= 0 else Unary(0, 0, "-", Num(0, 0, -value))


def perturb(value: float, rng: random.Random) -> float:
    """``value`` plus a random amount whose size is proportional to the value (D.2, 10.3.3)."""
    spread = max(abs(value), 1.0) * 0.5
    if float(value).is_integer():
        step = max(1, round(abs(rng.gauss(0.0, spread))))
        return float(value + rng.choice((-1, 1)) * step)
    new = float(f"{value + rng.gauss(0.0, spread):.3g}")
    return new if new != value else value + spread / 10


def node_count(e: Expr) -> int:
    """How many nodes ``e`` has (the size limit of D.4)."""
    return sum(1 for _ in subexpressions(e))


def numbers_in(exprs) -> list[float]:
    """Every literal number in some expressions (the scale new constants and thresholds are drawn from)."""
    return [e.value for e in subexpressions(*exprs) if isinstance(e, Num)]


def random_operand(m: Mutator, names: Sequence[str]) -> Expr:
    """A variable of the production (when it has any) or a constant on the genotype's scale."""
    if names and m.rng.random() < 0.6:
        return Var(0, 0, m.rng.choice(list(names)))
    base = m.rng.choice(m.constants) if m.constants else 1.0
    return make_num(perturb(base, m.rng) if m.rng.random() < 0.5 else base)


def random_comparison(m: Mutator, names: Sequence[str]) -> Expr:
    """``x <= 10``-like: a formal parameter, a relational operator and a threshold (C.1)."""
    var = Var(0, 0, m.rng.choice(list(names)))
    if len(names) > 1 and m.rng.random() < 0.3:
        other = Var(0, 0, m.rng.choice([n for n in names if n != var.name]))
    else:
        base = m.rng.choice(m.constants) if m.constants else 1.0
        other = make_num(perturb(base, m.rng))
    return Binary(0, 0, m.rng.choice(RELATIONAL), var, other)


def negate_comparison(cond: Expr) -> Expr:
    """The complement of a comparison (``l <= 10`` -> ``l > 10``); other conditions get a ``!``."""
    if isinstance(cond, Binary) and cond.op in _OPPOSITE:
        return replace(cond, op=_OPPOSITE[cond.op])
    return Unary(0, 0, "!", cond)


def rename_vars(e: Expr, mapping: dict[str, str]) -> Expr:
    """The expression with variables renamed (crossover between parents whose formal names differ)."""
    if isinstance(e, Var):
        return replace(e, name=mapping.get(e.name, e.name))
    return map_children(e, lambda a: rename_vars(a, mapping))


# ---------------------------------------------------------------- expression trees (D.1-D.5)

def _kind(e: Expr) -> str:
    if isinstance(e, Binary):
        if e.op in ("&&", "&", "||", "|"):
            return "logical"
        if e.op in _OPPOSITE:
            return "relational"
        return "arithmetic"
    if isinstance(e, Unary):
        return "not" if e.op == "!" else "negate"
    if isinstance(e, Var):
        return "constant-name" if e.name in CONSTANTS else "variable"
    if isinstance(e, Num):
        return "constant"
    return "other"  # calls and strings are not mutated themselves (their arguments are)


def _applicable(e: Expr, names: Sequence[str], boolean: bool) -> list[str]:
    kind = _kind(e)
    out = []
    if kind == "variable" and any(n != e.name for n in names):
        out.append("D.1")
    if kind == "constant":
        out.append("D.2")
    if kind in ("arithmetic", "relational", "logical"):
        out.append("D.3")
    if kind in ("arithmetic", "negate") or (boolean and kind in ("logical", "not")):
        out.append("D.5")
    out.append("D.4")
    return out


def _apply(m: Mutator, key: str, e: Expr, names: Sequence[str], boolean: bool, label: str, size: list[int]) -> Expr:
    """One change at node ``e``; ``size`` is the whole expression's node count, kept up to date."""
    rng = m.rng
    before = expr_text(e)
    if key == "D.1":
        new: Expr = replace(e, name=rng.choice([n for n in names if n != e.name]))
    elif key == "D.2":
        new = make_num(perturb(e.value, rng))
    elif key == "D.3":
        kind = _kind(e)
        pool = {"arithmetic": ARITHMETIC, "relational": RELATIONAL, "logical": LOGICAL}[kind]
        current = {"&": "&&", "|": "||"}.get(e.op, e.op)
        new = replace(e, op=_draw_op(rng, [o for o in pool if o != current]))
    elif key == "D.5":
        new = e.operand if isinstance(e, Unary) else rng.choice((e.left, e.right))
    else:  # D.4
        if boolean:
            other = random_comparison(m, names) if names else make_num(1.0)
            op = rng.choice(LOGICAL)
        else:
            other = random_operand(m, names)
            op = _draw_op(rng, ARITHMETIC)
        if size[0] + 1 + node_count(other) > MAX_EXPR_NODES:
            return e
        new = Binary(0, 0, op, other, e) if rng.random() < 0.5 else Binary(0, 0, op, e, other)
    size[0] += node_count(new) - node_count(e)
    m.note(label or key, f"{before} => {expr_text(new)}")
    return new


def _draw_op(rng: random.Random, ops: Sequence[str]) -> str:
    return rng.choices(list(ops), [ARITHMETIC_WEIGHTS.get(o, 1.0) for o in ops])[0]


def mutate_expr(m: Mutator, e: Expr, names: Sequence[str], *, boolean: bool = False, key: str | None = None,
                where: str = "", kinds: Sequence[str] = _D_KEYS) -> Expr:
    """Mutate every node of ``e`` with its own chance (D.1-D.5); ``boolean`` keeps a condition a condition.

    With ``key`` (C.2, T.2, K.1, K.2, K.4) the whole expression mutates with that operator's probability, at one
    node drawn at random, by a change that fits the node (among ``kinds``): a large expression (a macro
    expanded into hundreds of nodes) then changes as little as a small one. Children are mutated before their
    parent."""
    names, kinds = tuple(names), tuple(kinds)
    if key is None:
        return printable(_walk(m, e, names, boolean, None, where, [node_count(e)], kinds, None))
    if not m.chance(key):
        return e
    target = [0, -1]  # nodes seen, the one to change (-1: only count them)
    _walk(m, e, names, boolean, key, where, [node_count(e)], kinds, target)
    if target[0] == 0:
        return e
    target[:] = [0, m.rng.randrange(target[0])]
    return printable(_walk(m, e, names, boolean, key, where, [node_count(e)], kinds, target))


def printable(e: Expr) -> Expr:
    """The same expression in a shape the printer writes unambiguously: a power whose base is a unary
    operation (``(-x)^2``, which a parser never builds but a mutation can) becomes ``pow(-x, 2)``."""
    e = map_children(e, printable)
    if isinstance(e, Binary) and e.op == "^" and isinstance(e.left, Unary):
        return Call(e.line, e.column, "pow", (e.left, e.right))
    return e


def _walk(m: Mutator, e: Expr, names, boolean, key, where, size, kinds, target) -> Expr:
    kind = _kind(e)
    if isinstance(e, Binary):
        sub_bool = kind == "logical"
        e = replace(e, left=_walk(m, e.left, names, boolean and sub_bool, key, where, size, kinds, target),
                    right=_walk(m, e.right, names, boolean and sub_bool, key, where, size, kinds, target))
    elif isinstance(e, Unary):
        e = replace(e, operand=_walk(m, e.operand, names, boolean and kind == "not", key, where, size, kinds,
                                     target))
    elif isinstance(e, Call):
        e = replace(e, args=tuple(a if isinstance(a, Str) else _walk(m, a, names, False, key, where, size, kinds,
                                                                     target) for a in e.args))
    at_bool = boolean and kind in ("logical", "relational", "not")
    # a comparison never reduces to an operand (it stays boolean)
    choices = [c for c in _applicable(e, names, at_bool) if c in kinds]
    if not choices:
        return e
    label = f"{where} " if where else ""
    if key is not None:
        hit = target[0] == target[1]
        target[0] += 1
        if hit:
            d = m.rng.choice(choices)
            return _apply(m, d, e, names, at_bool, f"{key} {label}({d})".strip(), size)
        return e
    for d in _D_KEYS:
        if d in choices and m.chance(d):
            new = _apply(m, d, e, names, at_bool, f"{d} {label}".strip(), size)
            if new is not e:
                return new
    return e


# ---------------------------------------------------------------- sequences (A.1-A.4) and brackets

def mutate_sequence(m: Mutator, items: Sequence, *, name: Callable[[object], str], mutable: Callable[[str], bool],
                    new_item: Callable[[], object | None], limit: int, where: str = "") -> list:
    """A.1 remove, A.2 copy, A.3 change (into another module of the same sequence), A.4 add new (from psi).

    Only modules whose names are ``mutable`` (in psi) are removed, copied or changed; the sequence never
    grows beyond ``limit``. Brackets are balanced afterwards by the caller (:func:`balance`)."""
    rng = m.rng
    out = list(items)
    label = f" in {where}" if where else ""
    i = 0
    while i < len(out):
        item = out[i]
        nm = name(item)
        if not mutable(nm):
            i += 1
            continue
        if m.chance("A.1"):
            m.note("A.1", f"removed '{nm}'{label}")
            del out[i]
            continue
        if len(out) < limit and m.chance("A.2"):
            pos = rng.randrange(len(out) + 1)
            out.insert(pos, item)
            m.note("A.2", f"added a copy of '{nm}'{label}")
            if pos <= i:
                i += 1
        if m.chance("A.3"):
            others = [x for x in out if name(x) != nm and mutable(name(x)) and name(x) not in _CLOSERS]
            repl = rng.choice(others) if others else new_item()
            if repl is not None and name(repl) != nm:
                out[i] = repl
                m.note("A.3", f"changed '{nm}' into '{name(repl)}'{label}")
        i += 1
    if len(out) < limit and m.chance("A.4"):
        new = new_item()
        if new is not None:
            out.insert(rng.randrange(len(out) + 1), new)
            m.note("A.4", f"added new '{name(new)}'{label}")
    return out


_CLOSERS = frozenset("])")


def sequence_op(m: Mutator, items: Sequence, op: str, *, name: Callable[[object], str],
                new_item: Callable[[], object | None], where: str = "") -> list:
    """Exactly one of A.1-A.4 at a random place (the successor-list operator of cell programs, K.3)."""
    rng, out = m.rng, list(items)
    label = f" in {where}" if where else ""
    if op in ("A.1", "A.2", "A.3") and not out:
        op = "A.4"
    if op == "A.1":
        i = rng.randrange(len(out))
        m.note("A.1", f"removed '{name(out.pop(i))}'{label}")
    elif op == "A.2":
        item = rng.choice(out)
        out.insert(rng.randrange(len(out) + 1), item)
        m.note("A.2", f"added a copy of '{name(item)}'{label}")
    elif op == "A.3":
        i = rng.randrange(len(out))
        others = [x for x in out if name(x) != name(out[i]) and name(x) not in _CLOSERS]
        repl = rng.choice(others) if others else new_item()
        if repl is not None and name(repl) != name(out[i]):
            m.note("A.3", f"changed '{name(out[i])}' into '{name(repl)}'{label}")
            out[i] = repl
    else:
        new = new_item()
        if new is not None:
            out.insert(rng.randrange(len(out) + 1), new)
            m.note("A.4", f"added new '{name(new)}'{label}")
    return out


def balance(items: Sequence, rng: random.Random, bracket: Callable[[object], tuple[str, bool] | None],
            closer: Callable[[str], object]) -> list:
    """Make brackets match (10.3.1's preferred option): a closer without its opener is deleted; an opener
    left open gets its closer inserted at a random later place where the enclosed modules are balanced."""
    out: list = []
    stack: list[tuple[str, int]] = []
    for item in items:
        b = bracket(item)
        if b is None:
            out.append(item)
            continue
        kind, is_open = b
        if is_open:
            stack.append((kind, len(out)))
            out.append(item)
        elif stack and stack[-1][0] == kind:
            stack.pop()
            out.append(item)
        # else: an unmatched or crossing closer is dropped
    while stack:  # innermost first: everything after its opener is balanced by now
        kind, start = stack.pop()
        depth, spots = 0, []
        for pos in range(start + 1, len(out) + 1):
            if depth == 0:
                spots.append(pos)
            if pos < len(out):
                b = bracket(out[pos])
                if b is not None:
                    depth += 1 if b[1] else -1
        out.insert(rng.choice(spots), closer(kind))
    return out
