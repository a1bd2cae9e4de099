"""``rate`` equations solved properly (thesis 9.2.3.3, 9.6.1.2): Dormand-Prince 5(4) with dense output,
and location of the instant a predicate changes value inside a step.

:func:`integrate` solves dy/dt = f(t, y) over one segment with adaptive steps and returns a
:class:`Segment`, a continuous solution that can be read at any time of the segment (the 4th-order
continuous extension of the method). :func:`locate` then finds where a boolean function of time
changes value, to within ``tol``, by sampling on a fixed grid and bisecting, so that the instant found
does not depend on where the ticks fall.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from lsys_studio.develop.cells import fused
from lsys_studio.develop.cells.fused import FUSED_VALUES

__all__ = ["Segment", "integrate", "locate", "sample_points", "OdeError"]

# Dormand-Prince 5(4) tableau, error weights and dense-output polynomial (the standard RK45 numbers).
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = [
    [],
    [1 / 5],
    [3 / 40, 9 / 40],
    [44 / 45, -56 / 15, 32 / 9],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
]
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array([
    [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])
_A_ROWS = np.zeros((6, 5))  # _A as one array for the compiled stage sums
for _i, _row in enumerate(_A):
    _A_ROWS[_i, :len(_row)] = _row
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_MAX_STEPS = 2_000  # accepted steps in one tick (the examples need at most 12): more is too stiff
_MAX_STORED = 1 << 22  # numbers a segment keeps for its dense output (7 per value per step, 32 MB); the steps
# past it keep only their times and sizes and are computed again when read (Segment._replay): never a failure
_MAX_WORK = 1 << 24  # values computed by the right-hand sides in one segment (rejected tries count too)


class OdeError(ArithmeticError):
    """The equations could not be solved (a value grew without bound or the step became too small)."""


@dataclass
class Segment:
    """The solution on [t0, t1]: steps (t_start, h, y_start, K) with y(t) = y_start + h (K^T P) [x, x^2,
    x^3, x^4] (the product is formed the first time a step is read inside). Past the memory budget a step is
    kept as (t_start, h, None, None) and replayed from ``resume`` by the same arithmetic when read."""

    t0: float
    t1: float
    y0: np.ndarray
    steps: list[tuple[float, float, np.ndarray, np.ndarray]] = field(default_factory=list)
    y1: np.ndarray | None = None
    last_h: float | None = None
    f1: np.ndarray | None = None  # f(t1, y1), the last step's own last stage (first same as last)
    resume: tuple[int, np.ndarray, np.ndarray] | None = None  # (index, y, f) at the first step kept light
    stepper: Callable | None = None  # _Stepper of the integration, for the light steps
    _cursor: tuple | None = None  # (index, y, f, K) of the light step replayed last: reads move forward

    def __call__(self, t: float) -> np.ndarray:
        if not self.steps or t <= self.t0:
            return self.y0.copy()
        if t >= self.t1:
            return self.y1.copy()
        lo, hi = 0, len(self.steps) - 1
        while lo < hi:  # last step starting at or before t
            mid = (lo + hi + 1) // 2
            if self.steps[mid][0] <= t:
                lo = mid
            else:
                hi = mid - 1
        entry = self.steps[lo]
        ts, h, y, k = entry[:4]
        if y is None:  # a light step: replayed, its matrix not kept
            y, k = self._replay(lo)
            q = k.T @ _P
        else:
            q = entry[4] if len(entry) > 4 else None
            if q is None:  # form the dense-output matrix the first time this step is read
                q = k.T @ _P
                self.steps[lo] = (ts, h, y, k, q)
        x = (t - ts) / h
        return y + h * (q @ np.array([x, x * x, x ** 3, x ** 4]))


    def _replay(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """(y_start, K) of light step ``index``, recomputed from the nearest replayed or resume state by the
        steps' own sizes and the integration's own arithmetic (so the same numbers, bit for bit)."""
        cur = self._cursor
        if cur is None or cur[0] > index:
            i, y, fy = self.resume
            cur = (i, y, fy, None)
        i, y, fy, k = cur
        while k is None or i < index:
            if k is not None:  # move on one step: the stages of step i give y and f at its end
                y, fy, i = self._y_end, k[6], i + 1
            ts, h = self.steps[i][:2]
            t_new = self.steps[i + 1][0] if i + 1 < len(self.steps) else self.t1
            k = np.empty((7, y.size))
            self._y_end, _finite = self.stepper(ts, h, t_new, y, fy, k)
        self._cursor = (i, y, fy, k)
        return y, k


class _Stepper:
    """One Runge-Kutta step of size h from (t, y) with f(t, y) = fy: fills the 7 stages into k and returns
    (y_new, finite). The one place the stage sums are formed, for integrate and for replaying light steps."""

    def __init__(self, f, n: int):
        self.f = f
        self.into = getattr(f, "into", None)  # f(t, y) written straight into a row of k: into(t, y, out)
        self.big = n >= FUSED_VALUES
        self.tmp = np.empty(n)
        self.stage_y = np.empty(n) if self.big else None  # the stage's argument (f keeps no reference to it)
        self.compiled = fused.kernels() if self.big else None  # the compiled stage sums (numba: only when big)

    def __call__(self, t: float, step: float, t_new: float, y: np.ndarray, fy: np.ndarray, k: np.ndarray):
        big, into, f, tmp = self.big, self.into, self.f, self.tmp
        k[0] = fy
        for i in range(1, 6):
            if big:  # the same sums in one compiled pass (fused.py): the same roundings
                dy = self.stage_y
                self.compiled.stage(k, i, _A_ROWS[i], step, y, dy)
            else:
                dy = k[0] * _A[i][0]
                for j in range(1, i):  # dy = dy + k[j] * a, in place (the same roundings)
                    np.multiply(k[j], _A[i][j], out=tmp)
                    dy += tmp
                dy *= step
                dy += y
            if into is not None:
                into(t + _C[i] * step, dy, k[i])
            else:
                k[i] = f(t + _C[i] * step, dy)
        y_new = _B @ k[:6]  # y + step * (B k), in place (the same roundings; fresh memory is slow to touch)
        if big:
            finite = self.compiled.advance(y_new, step, y)
        else:
            y_new *= step
            y_new += y
            finite = np.all(np.isfinite(y_new))
        if into is not None:
            into(t_new, y_new, k[6])
        else:
            k[6] = np.asarray(f(t_new, y_new), dtype=float)
        return y_new, finite


def _norm(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


def _initial_step(f, t0, y0, f0, rtol, atol, span) -> float:
    scale = atol + np.abs(y0) * rtol
    d0, d1 = _norm(y0 / scale), _norm(f0 / scale)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, span)
    f1 = f(t0 + h0, y0 + h0 * f0)
    d2 = _norm((f1 - f0) / scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1 / 5)
    return min(100 * h0, h1, span)


def integrate(f: Callable[[float, np.ndarray], np.ndarray], t0: float, y0: np.ndarray, t1: float, *,
              rtol: float = 1e-9, atol: float = 1e-12, h: float | None = None,
              f0: np.ndarray | None = None) -> Segment:
    """Solve dy/dt = f(t, y), y(t0) = y0, up to t1; ``h`` is a first step to try (from the last segment),
    ``f0`` is f(t0, y0) when the caller has it (the last segment's ``f1``: the same values, not computed again)."""
    y = np.array(y0, dtype=float)
    seg = Segment(t0, t1, y.copy())
    span = t1 - t0
    if span <= 0 or y.size == 0:
        seg.y1 = y
        return seg
    fy = f0 if f0 is not None else np.asarray(f(t0, y), dtype=float)
    h_abs = min(h, span) if h else _initial_step(f, t0, y, fy, rtol, atol, span)
    t = t0
    k = np.empty((7, y.size))  # a fresh array after each accepted step the segment keeps
    tmp = np.empty(y.size)
    big = y.size >= FUSED_VALUES
    stepper = _Stepper(f, y.size)
    compiled = stepper.compiled
    stored, stored_max = 0, _MAX_STORED // (7 * y.size)  # steps kept whole (dense output); then light ones
    max_steps = _MAX_STEPS
    max_tries = max(200, _MAX_WORK // (7 * y.size))  # Runge-Kutta steps tried, accepted or not
    tries = 0
    too_stiff = (f"the rate equations are too stiff (or too erratic) to follow: more than {min(max_steps, max_tries):,} "
                 f"integration steps between {t0:g} and {t1:g} beats")
    for accepted in range(max_steps):
        if t >= t1:
            break
        min_step = 10 * abs(math.nextafter(t, math.inf) - t)
        while True:
            if t1 - t > h_abs * _reach(min(max_steps - accepted, max_tries - tries)):
                raise OdeError(too_stiff)  # the steps (or tries) left cannot reach t1 growing as fast as allowed
            tries += 1
            if tries > max_tries:
                raise OdeError(f"the rate equations are too stiff (or too erratic) to follow: {max_tries:,} "
                               f"integration steps tried between {t0:g} and {t1:g} beats reached only {t:.6g}")
            if h_abs < min_step:
                raise OdeError(f"the rate equations need steps smaller than {min_step:.3g} beats at {t:.6g}")
            step = min(h_abs, t1 - t)
            t_new = t + step if t1 - t > h_abs else t1
            step = t_new - t
            y_new, finite = stepper(t, step, t_new, y, fy, k)
            f_new = k[6]  # this k is kept by the segment once the step is accepted
            if not finite:
                err = math.inf
            elif big:
                e = _E @ k
                compiled.scaled_error(e, step, y, y_new, rtol, atol)
                err = _norm(e)
            else:
                scale = np.abs(y, out=tmp)  # atol + max(|y|, |y_new|) * rtol
                np.maximum(scale, np.abs(y_new), out=scale)
                scale *= rtol
                scale += atol
                e = _E @ k  # step * (E k) / scale
                e *= step
                e /= scale
                err = _norm(e)
            if err < 1:
                factor = _MAX_FACTOR if err == 0 else min(_MAX_FACTOR, _SAFETY * err ** -0.2)
                if stored < stored_max:
                    seg.steps.append((t, step, y, k))
                    stored += 1
                    k = np.empty_like(k)
                else:  # past the memory budget: only where the step is, replayed when read
                    if seg.resume is None:
                        seg.resume, seg.stepper = (len(seg.steps), y, fy), stepper
                    seg.steps.append((t, step, None, None))
                    f_new = f_new.copy()  # k is used again for the next step
                t, y, fy = t_new, y_new, f_new
                if step >= h_abs * 0.999:  # a step cut short to land on t1 says nothing about h
                    h_abs *= factor
                break
            h_abs *= max(_MIN_FACTOR, _SAFETY * err ** -0.2) if math.isfinite(err) else _MIN_FACTOR
    else:
        raise OdeError(too_stiff)
    seg.y1 = y
    seg.last_h = h_abs
    seg.f1 = fy
    return seg


def _reach(steps: int) -> float:
    """How far ``steps`` more steps can go, in units of the size about to be tried: an accepted step grows
    the size by at most ``_MAX_FACTOR`` and a rejected one shrinks it, so 1 + F + F^2 + ... + F^(steps-1)."""
    if steps * math.log10(_MAX_FACTOR) > 300:
        return math.inf
    return (_MAX_FACTOR ** steps - 1) / (_MAX_FACTOR - 1)


def sample_points(t0: float, t1: float, resolution: float) -> list[float]:
    """Multiples of ``resolution`` strictly inside (t0, t1), then t1: a grid that does not move with t0."""
    k = math.floor(t0 / resolution) + 1
    out = []
    while k * resolution < t1:
        out.append(k * resolution)
        k += 1
    out.append(t1)
    return out


def locate(truth: Callable[[float], bool], t0: float, t1: float, resolution: float, tol: float = 1e-12,
           base: bool | None = None) -> float | None:
    """The first time in (t0, t1] where ``truth`` differs from its value at t0 (or ``base``): the right
    end of a bracket narrower than ``tol``. None if it keeps its value at every sample."""
    if base is None:
        base = truth(t0)
    lo = t0
    for s in sample_points(t0, t1, resolution):
        if truth(s) != base:
            hi = s
            while hi - lo > tol:
                mid = 0.5 * (lo + hi)
                if mid <= lo or mid >= hi:
                    break
                if truth(mid) != base:
                    hi = mid
                else:
                    lo = mid
            return hi
        lo = s
    return None
