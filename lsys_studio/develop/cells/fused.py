"""Compiled kernels (numba) for large grid pools: the right-hand side of a homogeneous grid's ``rate``
equations as one loop over the cells, and the Runge-Kutta stage sums of :mod:`.ode` as one pass.

The numpy path (:mod:`.vector`) makes a temporary array for every operator of every equation, and the
integrator one for every term of every stage; on a 128 x 128 grid that memory traffic is most of a tick.
Here each cell is computed once, from the same validated expressions, with the same operations in the same
order (IEEE double, no reassociation, no fused multiply-add): the results are the numpy path's, bit for bit,
for operators and ``min``/``max``/``abs``/``clamp``/``linearstep``; the functions ``sqrt``, ``exp``,
``sin`` and ``cos`` come from the C library rather than numpy's own loops and may differ in the last bit.
Expressions with anything else, and grids that do not wrap round, keep the numpy path.

Compiling a kernel takes a moment (numba), so only grids of at least :data:`FUSED_CELLS` cells use one.
Nothing is cached on disk: numba's cache files are not safe to write from several processes at once (the
test suite runs in parallel), so each process compiles what it uses, once.
"""

from __future__ import annotations

import math
import re

import numba
import numpy as np

from lsys_studio.lang.cell_check import TRUTH, lower
from lsys_studio.lang.expr import Binary, Call, Num, Unary, Var, subexpressions, to_python

__all__ = ["FUSED_CELLS", "FUSED_VALUES", "advance", "rhs_kernel", "scaled_error", "stage"]

FUSED_CELLS = 4096  # a grid this big (64 x 64) gets a compiled right-hand side
FUSED_VALUES = 4096  # the integrator sums its stages in one compiled pass for at least this many values

_KERNELS: dict[str, object] = {}  # generated source -> compiled kernel, the last few of this process
_KEEP = 32
_JIT = {"error_model": "numpy", "boundscheck": False, "nogil": True}


@numba.njit(**_JIT)
def _max2(a, b):  # np.maximum: NaN wins
    return a if (a >= b or a != a) else b


@numba.njit(**_JIT)
def _min2(a, b):  # np.minimum: NaN wins
    return a if (a <= b or a != a) else b


@numba.njit(**_JIT)
def _clip(x, lo, hi):  # np.clip(x, lo, hi) = minimum(maximum(x, lo), hi)
    return _min2(_max2(x, lo), hi)


@numba.njit(**_JIT)
def _sqrt(x):
    return math.sqrt(x) if x >= 0 else math.nan


@numba.njit(**_JIT)
def _pow(x, y):
    return x ** y


@numba.njit(**_JIT)
def _pad(x, r):
    """``x`` (h x w) with ``r`` rows and columns wrapped round each side (r < h, r < w)."""
    h, w = x.shape
    out = np.empty((h + 2 * r, w + 2 * r))
    for yy in range(h + 2 * r):
        sy = (yy - r) % h
        for xx in range(r):
            out[yy, xx] = x[sy, w - r + xx]
            out[yy, r + w + xx] = x[sy, xx]
        for xx in range(w):
            out[yy, r + xx] = x[sy, xx]
    return out


_SCALAR = {"abs": "abs", "sqrt": "_sqrt", "exp": "math.exp", "sin": "math.sin", "cos": "math.cos"}
_FOLDS = {"max": "_max2", "min": "_min2"}
_OUTER = re.compile(r"^E\[(\d+)\]\[(\d+)\]$")


def _scalar_ok(expr) -> bool:
    """Whether ``expr`` has a scalar form here with the numpy path's results (see the module docstring)."""
    for e in subexpressions(expr):
        if isinstance(e, Binary) and e.op not in ("+", "-", "*", "/", "^"):
            return False
        if isinstance(e, Unary) and e.op not in ("-", "+"):
            return False
        if isinstance(e, Call):
            if e.name in _FOLDS:
                if len(e.args) < 2:
                    return False
            elif e.name == "sqrt":
                if len(e.args) != 1:
                    return False
            elif e.name not in (*_SCALAR, "clamp", "linearstep"):
                return False
        if isinstance(e, Var) and e.name.startswith("rate "):
            return False
    return True


def _calls_to_scalar(code: str) -> str:
    """Rename the numpy path's helpers in generated code to the scalar helpers."""
    for name, fn in _SCALAR.items():
        code = code.replace(f"_f_{name}(", f"{fn}(")
    return code


def _fold(expr, names) -> str:
    """to_python with n-ary min/max as left folds of the binary helpers (numpy's reduce order)."""
    if isinstance(expr, Call) and expr.name in _FOLDS:
        parts = [_fold(a, names) for a in expr.args]
        code = parts[0]
        for p in parts[1:]:
            code = f"{_FOLDS[expr.name]}({code}, {p})"
        return code
    if isinstance(expr, Call) and expr.name == "clamp":
        x, lo, hi = (_fold(a, names) for a in expr.args)
        return f"_clip({x}, {lo}, {hi})"
    if isinstance(expr, Call) and expr.name == "linearstep":
        lo, hi, x = (_fold(a, names) for a in expr.args)
        return f"_clip((({x}) - ({lo})) / (({hi}) - ({lo})), 0.0, 1.0)"
    if isinstance(expr, (Binary, Unary, Call)):
        # rebuild through to_python with the children pre-rendered as opaque names
        sub = {}

        def hole(e):
            key = f"_h{len(sub)}"
            sub[key] = _fold(e, names)
            return Var(e.line, e.column, key)

        if isinstance(expr, Binary):
            shell = Binary(expr.line, expr.column, expr.op, hole(expr.left), hole(expr.right))
        elif isinstance(expr, Unary):
            shell = Unary(expr.line, expr.column, expr.op, hole(expr.operand))
        else:
            shell = Call(expr.line, expr.column, expr.name, tuple(hole(a) for a in expr.args))
        code = to_python(shell, {**names, **{k: k for k in sub}})
        for k, v in sub.items():
            code = re.sub(rf"\b{k}\b", lambda _m, v=v: f"({v})", code)
        return _calls_to_scalar(code)
    if isinstance(expr, Num):
        return repr(float(expr.value))
    return to_python(expr, names)


def rhs_kernel(master, pool, rated: list[int], outer_names: dict[str, str]):
    """(kernel, outer (i, j) pairs) for the grid's equations, or None when some part has no scalar form.

    ``kernel(S, Y, t, dt, age, ev, OUT)`` writes d/dt of each rated slot into OUT (rated x h x w); ``ev`` holds
    the enclosing systems' values the equations read (``E[i][j]`` for each pair, in order)."""
    if not pool.wrap:
        return None
    rules = master.defn.rules
    for rule in rules:
        if not all(_scalar_ok(lower(c.expr, master.types)) for c in rule.calcs):
            return None
    where = {s: k for k, s in enumerate(rated)}
    outer: list[tuple[int, int]] = []
    names = {k: repr(float(v)) for k, v in TRUTH.items()}
    names.update({"age": "age", "time": "t", "timestep": "dt"})
    for name, code in outer_names.items():
        m = _OUTER.match(code)
        if m is None:
            return None
        names[name] = f"ev[{len(outer)}]"
        outer.append((int(m.group(1)), int(m.group(2))))

    reach = max((max(abs(dx), abs(dy)) for rule in rules if rule.context is not None
                 for dx, dy, _p in rule.context.offsets()), default=0)
    if reach >= min(pool.height, pool.width):
        return None
    padded: set[int] = set()

    def slot_code(i: int, dx: int = 0, dy: int = 0) -> str:
        if dx or dy:  # a neighbour: read from the slot's array padded round by wrapping
            padded.add(i)
            return f"P{i}[y + {reach + dy}, x + {reach + dx}]"
        return f"Y[{where[i]}, y, x]" if i in where else f"S[{i}, y, x]"

    for name, i in master.slots.items():
        names[name] = slot_code(i)
    last: dict[int, str] = {}
    for rule in rules:
        local = dict(names)
        if rule.context is not None:
            for dx, dy, p in rule.context.offsets():
                for pname, (_own, slots) in zip(p.params or (), master.param_slots, strict=False):
                    local[pname] = slot_code(slots[0], dx, dy)
        for c in rule.calcs:
            slot = master.slots[c.target]
            last[slot] = _fold(lower(c.expr, master.types), local)  # the last rule to set a slot wins
    r = reach
    body = ["def _vk(S, Y, t, dt, age, ev, OUT):", "    h = Y.shape[1]", "    w = Y.shape[2]"]
    for i in sorted(padded):
        src = f"Y[{where[i]}]" if i in where else f"S[{i}]"
        body += [f"    P{i} = _pad({src}, {r})"]
    body += ["    for y in range(h):", "        for x in range(w):"]
    for s_ in rated:
        body.append(f"            OUT[{where[s_]}, y, x] = ({last[s_]}) + 0.0")
    src = "\n".join(body) + "\n"
    ns = {"np": np, "_pad": _pad, "math": math, "abs": abs, "_max2": _max2, "_min2": _min2, "_clip": _clip, "_sqrt": _sqrt,
          "_pow": _pow, "_fmod": math.fmod}
    kernel = _KERNELS.get(src)
    if kernel is not None:  # the same equations compiled before in this process (any grid size)
        return kernel, outer
    exec(compile(src, "<cell kernel>", "exec"), ns)  # generated from the validated AST only
    try:
        warm()
        kernel = numba.njit(**_JIT)(ns["_vk"])
        h, w = pool.height, pool.width
        kernel(np.zeros((master.nslots, h, w)), np.ones((len(rated), h, w)), 0.0, 1.0, 0.0,
               np.ones(len(outer)), np.empty((len(rated), h, w)))  # compile now, not inside a tick
    except Exception:  # noqa: BLE001 - whatever numba cannot compile keeps the numpy path (same results)
        return None
    if len(_KERNELS) >= _KEEP:
        _KERNELS.pop(next(iter(_KERNELS)))
    _KERNELS[src] = kernel
    return kernel, outer


@numba.njit(**_JIT)
def _stage1(k, a, step, y, out):
    for m in range(y.shape[0]):
        out[m] = (k[0, m] * a[0]) * step + y[m]


@numba.njit(**_JIT)
def _stage2(k, a, step, y, out):
    for m in range(y.shape[0]):
        out[m] = (k[0, m] * a[0] + k[1, m] * a[1]) * step + y[m]


@numba.njit(**_JIT)
def _stage3(k, a, step, y, out):
    for m in range(y.shape[0]):
        out[m] = (k[0, m] * a[0] + k[1, m] * a[1] + k[2, m] * a[2]) * step + y[m]


@numba.njit(**_JIT)
def _stage4(k, a, step, y, out):
    for m in range(y.shape[0]):
        out[m] = (k[0, m] * a[0] + k[1, m] * a[1] + k[2, m] * a[2] + k[3, m] * a[3]) * step + y[m]


@numba.njit(**_JIT)
def _stage5(k, a, step, y, out):
    for m in range(y.shape[0]):
        out[m] = (k[0, m] * a[0] + k[1, m] * a[1] + k[2, m] * a[2] + k[3, m] * a[3] + k[4, m] * a[4]) * step + y[m]


_STAGES = (None, _stage1, _stage2, _stage3, _stage4, _stage5)


def stage(k: np.ndarray, i: int, a: np.ndarray, step: float, y: np.ndarray, out: np.ndarray) -> None:
    """out = (k[0] a[0] + k[1] a[1] + ... + k[i-1] a[i-1]) * step + y, term by term in that order (what
    :func:`.ode.integrate` computes with numpy in place), for the stages i = 1 ... 5 of Dormand-Prince."""
    _STAGES[i](k, a, step, y, out)


@numba.njit(**_JIT)
def advance(yn, step, y):
    """yn = yn * step + y (yn holds B k); whether every value is finite."""
    finite = True
    for m in range(y.shape[0]):
        v = yn[m] * step + y[m]
        yn[m] = v
        if not math.isfinite(v):
            finite = False
    return finite


@numba.njit(**_JIT)
def scaled_error(e, step, y, yn, rtol, atol):
    """e = (e * step) / (max(|y|, |yn|) * rtol + atol), e holding E k: the step's scaled error estimate."""
    for m in range(y.shape[0]):
        e[m] = (e[m] * step) / (_max2(abs(y[m]), abs(yn[m])) * rtol + atol)


def warm() -> None:
    """Compile the integrator's kernels now (once a process), not inside the first tick that needs them."""
    n = 8
    k, y, out = np.ones((7, n)), np.ones(n), np.empty(n)
    for i in range(1, 6):
        stage(k, i, np.ones(5), 0.5, y, out)
    advance(out, 0.5, y)
    scaled_error(out, 0.5, y, y, 1e-9, 1e-12)
