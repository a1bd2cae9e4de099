"""Expressions compiled to numpy: one call evaluates a condition or parameter for many modules at once.

The source is generated from the validated AST (as :func:`~lsys_studio.lang.expr.to_python` does for one
module), so no user text runs. Arithmetic, comparisons and logic map to numpy operators; a few functions
have exact numpy equivalents; every other function of the table runs its own scalar implementation per
element (``np.frompyfunc``), so results agree with the one-module path. Functions that draw random numbers
or read the environment are not vectorisable: :func:`vectorizable` says so and the caller loops instead.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from lsys_studio.lang.expr import Binary, Call, Expr, Num, Str, Unary, Var
from lsys_studio.lang.functions import CONSTANTS, FUNCTIONS, power

__all__ = ["vectorizable", "to_numpy", "compile_vector"]

# Functions whose numpy form gives the same value as the scalar implementation, element by element.
_NATIVE = {
    "floor": "_np.floor({0})", "ceil": "_np.ceil({0})", "abs": "_np.abs({0})", "sign": "_np.sign({0})",
    "fmod": "_np.fmod({0}, {1})", "if": "_np.where(({0}) != 0, {1}, {2})",
    "step": "_f((({1}) >= ({0})))", "pulse": "_f(((({0}) <= ({2})) & (({2}) <= ({1}))))",
    "clamp": "_np.where(({0}) < ({1}), {1}, _np.where(({0}) > ({2}), {2}, {0}))",
    "linear": "(({0}) + ({2}) * (({1}) - ({0})))",
}


_MAX_DEPTH = 40  # deeper expressions take the scalar path: this code nests up to 4 parentheses a level and
#                 Python's compiler refuses more than 200 (a 100-term '&&' condition)


def vectorizable(expr: Expr) -> bool:
    """No random draw, no file read: the value depends on the bound names only; and shallow enough for
    the nested code :func:`to_numpy` writes."""
    stack = [(expr, 1)]
    while stack:
        e, depth = stack.pop()
        if depth > _MAX_DEPTH:
            return False
        if isinstance(e, Call):
            if FUNCTIONS[e.name].uses_env or FUNCTIONS[e.name].keyed_module:
                return False
            stack.extend((a, depth + 1) for a in e.args)
        elif isinstance(e, Unary):
            stack.append((e.operand, depth + 1))
        elif isinstance(e, Binary):
            stack.extend(((e.left, depth + 1), (e.right, depth + 1)))
        elif isinstance(e, Str):
            return False
    return True


def to_numpy(expr: Expr, names: Mapping[str, str]) -> str:
    """numpy source for ``expr``; ``names`` maps bound variables to array (or literal) identifiers."""
    if isinstance(expr, Num):
        return repr(expr.value)
    if isinstance(expr, Var):
        return names[expr.name] if expr.name in names else repr(CONSTANTS[expr.name])
    if isinstance(expr, Unary):
        inner = to_numpy(expr.operand, names)
        if expr.op == "!":
            return f"_f(({inner}) == 0)"
        return f"({expr.op}{inner})"
    if isinstance(expr, Binary):
        a, b = to_numpy(expr.left, names), to_numpy(expr.right, names)
        op = expr.op
        if op in ("&&", "&"):
            return f"_f((({a}) != 0) & (({b}) != 0))"
        if op in ("||", "|"):
            return f"_f((({a}) != 0) | (({b}) != 0))"
        if op == "^":
            return f"_vpow({a}, {b})"
        if op == "%":
            return f"_np.fmod({a}, {b})"
        if op in ("<", ">", "<=", ">=", "==", "!="):
            return f"_f(({a}) {op} ({b}))"
        return f"({a} {op} {b})"
    if isinstance(expr, Call):
        args = [to_numpy(a, names) for a in expr.args]
        if expr.name in _NATIVE:
            return _NATIVE[expr.name].format(*args)
        if expr.name in ("min", "max"):
            fold = "_np.minimum" if expr.name == "min" else "_np.maximum"
            out = args[0]
            for a in args[1:]:
                out = f"{fold}({out}, {a})"
            return out
        return f"_vf({expr.name!r}, {len(args)})({', '.join(args)})"
    raise TypeError(expr)


def _f(x):
    """Truth values as 0.0/1.0 (scalars stay Python floats)."""
    return np.asarray(x, dtype=float) if isinstance(x, np.ndarray) else float(x)


_UFUNCS: dict[tuple[str, int], object] = {}


def _vf(name: str, nargs: int):
    key = (name, nargs)
    fn = _UFUNCS.get(key)
    if fn is None:
        u = np.frompyfunc(FUNCTIONS[name].impl, nargs, 1)

        def fn(*args, _u=u):
            out = _u(*args)
            return out.astype(float) if isinstance(out, np.ndarray) else float(out)

        _UFUNCS[key] = fn
    return fn


def _power(a, b):
    out = np.frompyfunc(power, 2, 1)(a, b)
    return out.astype(float) if isinstance(out, np.ndarray) else float(out)


def compile_vector(exprs: Sequence[Expr], formals: Sequence[str], settings: Mapping[str, float], tag: str):
    """A function of one array per formal returning one value (array or scalar) per expression."""
    names = {k: repr(float(v)) for k, v in settings.items()}
    names.update({name: f"v{i}" for i, name in enumerate(formals)})
    body = ", ".join(to_numpy(e, names) for e in exprs)
    src = f"def {tag}({', '.join(f'v{i}' for i in range(len(formals)))}):\n    return [{body}]\n"
    ns = {"__builtins__": {}, "_np": np, "_f": _f, "_vf": _vf, "_vpow": _power}
    exec(compile(src, f"<vector {tag}>", "exec"), ns)  # generated from the validated AST only
    return ns[tag]
