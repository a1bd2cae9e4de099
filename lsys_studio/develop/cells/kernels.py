"""The numba half of :mod:`.fused`: the scalar helpers the generated grid kernels call, and the integrator's
stage sums, compiled for one signature each (C-contiguous float64 arrays, float64 scalars) and cached on
disk, so a later process loads their machine code instead of compiling them again (about 2 s).

Imported only through :func:`.fused.kernels` (numba takes about 0.4 s and some 28 000 objects to import;
only grids and systems large enough for a compiled pass need it), under the cache folder's lock: with one
signature a function and one process at a time compiling, numba's cache files are never written by two
processes at once (its index of a function's compiled versions is read, changed and written back whole).
The generated kernels of :func:`.fused.rhs_kernel` are modules in the cache folder that import these helpers;
their names include a hash of this file, as numba does not see a change here from a module that calls it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from lsys_studio import cache

__all__ = ["JIT", "RHS_SIGNATURE", "advance", "scaled_error", "stage"]

#: numba caches their machine code (beside this file, in __pycache__, as numba does) unless the cache is off
CACHE = cache.folder("cell-kernels") is not None
JIT = {"error_model": "numpy", "boundscheck": False, "nogil": True}
_F1, _F2, _F3 = numba.float64[::1], numba.float64[:, ::1], numba.float64[:, :, ::1]
#: kernel(S, Y, t, dt, age, ev, OUT) of a generated grid kernel (see fused.rhs_kernel)
RHS_SIGNATURE = numba.void(_F3, _F3, numba.float64, numba.float64, numba.float64, _F1, _F3)
_STAGE_SIGNATURE = numba.void(_F2, _F1, numba.float64, _F1, _F1)


# the scalar helpers are compiled inside each kernel that calls them (their own signatures do not matter)
@numba.njit(**JIT)
def _max2(a, b):  # np.maximum: NaN wins
    return a if (a >= b or a != a) else b


@numba.njit(**JIT)
def _min2(a, b):  # np.minimum: NaN wins
    return a if (a <= b or a != a) else b


@numba.njit(**JIT)
def _clip(x, lo, hi):  # np.clip(x, lo, hi) = minimum(maximum(x, lo), hi)
    return _min2(_max2(x, lo), hi)


@numba.njit(**JIT)
def _sqrt(x):
    return math.sqrt(x) if x >= 0 else math.nan


@numba.njit(**JIT)
def _pow(x, y):
    return x ** y


@numba.njit(**JIT)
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


@numba.njit(_STAGE_SIGNATURE, cache=CACHE, **JIT)
def _stage1(k, a, step, y, out):
    for m in range(y.shape[0]):
        out[m] = (k[0, m] * a[0]) * step + y[m]


@numba.njit(_STAGE_SIGNATURE, cache=CACHE, **JIT)
def _stage2(k, a, step, y, out):
    for m in range(y.shape[0]):
        out[m] = (k[0, m] * a[0] + k[1, m] * a[1]) * step + y[m]


@numba.njit(_STAGE_SIGNATURE, cache=CACHE, **JIT)
def _stage3(k, a, step, y, out):
    for m in range(y.shape[0]):
        out[m] = (k[0, m] * a[0] + k[1, m] * a[1] + k[2, m] * a[2]) * step + y[m]


@numba.njit(_STAGE_SIGNATURE, cache=CACHE, **JIT)
def _stage4(k, a, step, y, out):
    for m in range(y.shape[0]):
        out[m] = (k[0, m] * a[0] + k[1, m] * a[1] + k[2, m] * a[2] + k[3, m] * a[3]) * step + y[m]


@numba.njit(_STAGE_SIGNATURE, cache=CACHE, **JIT)
def _stage5(k, a, step, y, out):
    for m in range(y.shape[0]):
        out[m] = (k[0, m] * a[0] + k[1, m] * a[1] + k[2, m] * a[2] + k[3, m] * a[3] + k[4, m] * a[4]) * step + y[m]


_STAGES = (None, _stage1, _stage2, _stage3, _stage4, _stage5)


def stage(k: np.ndarray, i: int, a: np.ndarray, step: float, y: np.ndarray, out: np.ndarray) -> None:
    """out = (k[0] a[0] + k[1] a[1] + ... + k[i-1] a[i-1]) * step + y, term by term in that order (what
    :func:`.ode.integrate` computes with numpy in place), for the stages i = 1 ... 5 of Dormand-Prince."""
    _STAGES[i](k, a, step, y, out)


@numba.njit(numba.boolean(_F1, numba.float64, _F1), cache=CACHE, **JIT)
def advance(yn, step, y):
    """yn = yn * step + y (yn holds B k); whether every value is finite."""
    finite = True
    for m in range(y.shape[0]):
        v = yn[m] * step + y[m]
        yn[m] = v
        if not math.isfinite(v):
            finite = False
    return finite


@numba.njit(numba.void(_F1, numba.float64, _F1, _F1, numba.float64, numba.float64), cache=CACHE, **JIT)
def scaled_error(e, step, y, yn, rtol, atol):
    """e = (e * step) / (max(|y|, |yn|) * rtol + atol), e holding E k: the step's scaled error estimate."""
    for m in range(y.shape[0]):
        e[m] = (e[m] * step) / (_max2(abs(y[m]), abs(yn[m])) * rtol + atol)
