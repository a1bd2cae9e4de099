"""Python generated from checked ``.cell`` expressions, and what the engine needs to know about them.

:class:`Names` says how each visible name reads in generated code (``s[i]`` own state, ``E[k][i]``
an enclosing system's, ``C[m][i]`` a context cell's, ``D[i]`` a derivative); :func:`py` writes an
expression through it (user text is never executed: only code generated from the validated AST).
:func:`deps` and :func:`affine` classify predicates for the event machinery.
"""

from __future__ import annotations

from lsys_studio.lang.cell_check import COMPONENTS, STRING_OPS, TRUTH, lower, lower_vector
from lsys_studio.lang.cell_model import CellProgram
from lsys_studio.lang.expr import (
    Binary,
    Call,
    Expr,
    Str,
    Unary,
    Var,
    map_children,
    runtime_namespace,
    subexpressions,
    to_python,
)
from lsys_studio.lang.functions import FUNCTIONS, Env
from lsys_studio.music.theory import parse_note_name

__all__ = ["Gen", "Names", "walk", "py", "value_code", "deps", "affine", "comparisons", "note_of", "is_played_note",
           "REL"]

REL = ("<", ">", "<=", ">=")


class Gen:
    """Generates and compiles the Python functions of one program (shared namespace)."""

    def __init__(self, program: CellProgram, env: Env):
        self.program = program
        self.env = env
        self.ns = runtime_namespace(env)
        self.ns["_int"] = _to_int
        self.ns["_vec"] = _vec_args
        self.count = 0
        self.cache: dict[tuple[str, str], object] = {}  # identical code, one function

    def fn(self, body_lines: list[str], tag: str) -> object:
        self.count += 1
        name = f"_{tag}{self.count}"
        src = f"def {name}(s, age, t, dt, E, C, D, _mkey):\n" + "".join(f"    {ln}\n" for ln in body_lines)
        exec(compile(src, f"<cell {tag}>", "exec"), self.ns)  # generated from the validated AST only
        return self.ns[name]

    def expr_fn(self, code: str, tag: str):
        key = (tag, code)
        fn = self.cache.get(key)
        if fn is None:
            fn = self.cache[key] = self.fn([f"return {code}"], tag)
        return fn


def note_of(name: str):
    try:
        return parse_note_name(name)
    except ValueError:
        return None


def is_played_note(name: str) -> bool:
    note = note_of(name)
    return note is not None and note.upper


def _to_int(v) -> float:
    return float(int(v))


def _vec_args(*parts):
    return tuple(parts)


class Names:
    """How each visible name reads in generated code, with its kind (for classification)."""

    def __init__(self):
        self.code: dict[str, str] = {k: repr(v) for k, v in TRUTH.items()}
        self.code.update({"age": "age", "time": "t", "timestep": "dt"})
        self.continuous: set[str] = {"age", "time"}
        self.rate_vars: set[str] = set()
        self.types: dict[str, str] = {}

    def add(self, name: str, typ: str, slot_code: list[str], rate: bool = False) -> None:
        self.types[name] = typ
        if typ == "vector":
            for c, code in zip(COMPONENTS, slot_code, strict=True):
                self.code[f"{name}.{c}"] = code
                if rate:
                    self.rate_vars.add(f"{name}.{c}")
        else:
            self.code[name] = slot_code[0]
            if rate:
                self.rate_vars.add(name)
        self.code.pop(f"rate {name}", None)

    def copy(self) -> Names:
        n = Names()
        n.code = dict(self.code)
        n.continuous = set(self.continuous)
        n.rate_vars = set(self.rate_vars)
        n.types = dict(self.types)
        return n


walk = subexpressions


def py(e: Expr, names: Names) -> str:
    """Python for a lowered scalar expression; string comparisons become == / != on the values."""
    if isinstance(e, Call) and e.name in STRING_OPS:
        a, b = (_strpy(x, names) for x in e.args)
        op = "==" if e.name == "__streq" else "!="
        return f"float({a} {op} {b})"
    if any(isinstance(x, Call) and x.name in STRING_OPS for x in walk(e)):
        subst = {}
        for k, x in enumerate(x for x in walk(e) if isinstance(x, Call) and x.name in STRING_OPS):
            subst[id(x)] = f"\x00s{k}"
        e2 = _replace(e, subst)
        code = dict(names.code)
        for x in walk(e):
            if id(x) in subst:
                code[subst[id(x)]] = py(x, names)
        return to_python(e2, code)
    return to_python(e, names.code)


def _replace(e: Expr, subst: dict[int, str]) -> Expr:
    if id(e) in subst:
        return Var(e.line, e.column, subst[id(e)])
    return map_children(e, lambda a: _replace(a, subst))


def _strpy(e: Expr, names: Names) -> str:
    if isinstance(e, Str):
        return repr(e.value)
    return names.code[e.name]


def value_code(e: Expr, typ: str, names: Names) -> list[str]:
    """Code for a value of a declared type: one expression, or three for a vector."""
    if typ == "vector":
        return [py(c, names) for c in lower_vector(e, names.types)]
    if typ == "string":
        return [_strpy(e, names)]
    return [py(lower(e, names.types), names)]


def deps(e: Expr, changing: frozenset[str] = frozenset()) -> tuple[set[str], bool, bool]:
    """Names used, whether an impure (random) function is called, and whether == or != compares a
    value that changes between updates (one of ``changing``): such a test holds only at instants."""
    used, impure, eq = set(), False, False
    for x in walk(e):
        if isinstance(x, Var):
            used.add(x.name)
        elif isinstance(x, Call):
            fn = FUNCTIONS.get(x.name)
            if fn is not None and fn.uses_env and x.name != "data":
                impure = True
        elif isinstance(x, Binary) and x.op in ("==", "!=") and changing:
            if any(isinstance(y, Var) and y.name in changing for y in walk(x)):
                eq = True
    return used, impure, eq


def affine(e: Expr, clock: set[str]) -> int | None:
    """Degree (0 or 1) of ``e`` in the clock variables, or None when it is not affine."""
    if isinstance(e, Var):
        return 1 if e.name in clock else 0
    if isinstance(e, Unary):
        return affine(e.operand, clock) if e.op in "+-" else (None if affine(e.operand, clock) else 0)
    if isinstance(e, Binary):
        a, b = affine(e.left, clock), affine(e.right, clock)
        if a is None or b is None:
            return None
        if e.op in "+-":
            return max(a, b)
        if e.op == "*":
            return None if a and b else a + b
        if e.op == "/":
            return a if not b else None
        return None if (a or b) else 0
    if isinstance(e, Call):
        return None if any(affine(x, clock) != 0 for x in e.args) else 0
    return 0


def comparisons(e: Expr) -> list[Binary]:
    return [x for x in walk(e) if isinstance(x, Binary) and x.op in REL]
