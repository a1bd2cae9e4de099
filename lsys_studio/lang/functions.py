"""The built-in functions of the expression language (thesis 6.8), defined once in one table.

The parser checks names and arities against :data:`FUNCTIONS`, the compiler binds the
implementations, and the language reference is generated from the ``doc`` fields.
Random functions come in non-keyed form (drawing from the development's seeded generator) and
keyed forms (thesis 6.8.2): ``*_k(key, ...)`` keyed to a number, ``*_p(x, y, z, ...)`` keyed to a
point, and ``*_s(...)`` keyed to the module (its symbol and parameter values).
"""

from __future__ import annotations

import hashlib
import math
import os
import random as _random
import stat
import struct
from array import array
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from lsys_studio.errors import LSysError
from lsys_studio.music.live import LiveInputs

__all__ = ["Function", "FUNCTIONS", "CONSTANTS", "Env", "FunctionError", "RUNTIME_ERRORS", "DEFAULT_SEED"]

#: The seed of a program that sets none (``seed`` statement, ``set seed``, ``--seed``): every engine's default.
DEFAULT_SEED = 1


MAX_DATA_BYTES = 16 * 1024 * 1024  # the largest file data() reads
_DATA_CHUNK = 64 * 1024


class FunctionError(LSysError):
    """A built-in function was called with values it cannot handle (reported at the call site)."""


#: What evaluating an expression (walked or compiled) may raise on values the program computed: a division
#: by zero, an overflow, a bad function argument... Every engine turns these into an EvaluationError placed at
#: the rule that failed; anything else is a bug and is not caught.
RUNTIME_ERRORS = (ArithmeticError, ValueError, TypeError, IndexError, FunctionError)


@dataclass(frozen=True, slots=True)
class Function:
    name: str
    min_args: int
    max_args: int | None  # None: any number (spline)
    impl: Callable
    doc: str
    group: str
    uses_env: bool = False  # impl(env, *args)
    keyed_module: bool = False  # impl(env, module_key, *args)

    def arity_text(self) -> str:
        if self.max_args is None:
            return f"at least {self.min_args}"
        if self.min_args == self.max_args:
            return str(self.min_args)
        return f"{self.min_args} to {self.max_args}"


@dataclass
class Env:
    """What impure functions may touch: the seeded generator and the program's own folder."""

    rng: _random.Random = field(default_factory=lambda: _random.Random(DEFAULT_SEED))
    folder: Path | None = None
    seed: int = DEFAULT_SEED
    _data: dict[str, array] = field(default_factory=dict)
    _open: dict[str, int] = field(default_factory=dict)  # files read only in part: where to read on
    #: the live inputs the program's bound names read (:class:`lsys_studio.music.live.LiveInputs`); None:
    #: each bound name is its default (offline, nothing connected)
    live: LiveInputs | None = None
    live_defaults: dict[str, float] = field(default_factory=dict)  # the program's bound names and defaults

    def live_value(self, name: str, default: float) -> float:
        """A bound name's value where the development is (its default without live inputs)."""
        live = self.live
        return default if live is None else live.value(name, default)

    def data(self, filename: str, line: float) -> float:
        """The number on line ``line`` of ``filename``: only a regular file in the program's folder, at
        most :data:`MAX_DATA_BYTES` long, read as far as the line asked for (a FIFO would block, a
        50 MB file cost 1.4 GB for one value)."""
        if self.folder is None:
            raise FunctionError("data(): this program has no folder (it was not loaded from a file)")
        root = self.folder.resolve()
        path = (root / filename).resolve()
        if root != path and root not in path.parents:
            raise FunctionError(f"data(): '{filename}' is outside the program's folder")
        idx = int(line) if math.isfinite(line) else 0
        key = str(path)
        values = self._data.get(key)
        if values is None or (len(values) < idx and key in self._open):
            values = self._read_numbers(path, filename, idx)
        if not 1 <= idx <= len(values):
            raise FunctionError(f"data(): '{filename}' has {len(values)} lines, no line {idx}")
        return values[idx - 1]

    def _read_numbers(self, path: Path, filename: str, upto: int) -> array:
        """Numbers of ``path`` up to the ``upto``-th (at least a chunk), appended to those read before."""
        key = str(path)
        values = self._data.setdefault(key, array("d"))
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO must not block the open itself
            try:
                info = os.fstat(fd)
                if not stat.S_ISREG(info.st_mode):
                    raise FunctionError(f"data(): '{filename}' is not a regular file")
                if info.st_size > MAX_DATA_BYTES:
                    raise FunctionError(f"data(): '{filename}' is {info.st_size:,} bytes; a data file may hold "
                                        f"at most {MAX_DATA_BYTES:,}")
                offset = self._open.get(key, 0)
                os.lseek(fd, offset, os.SEEK_SET)
                tail = b""
                while len(values) < max(upto, 1):
                    chunk = os.read(fd, _DATA_CHUNK)
                    if not chunk:  # the whole file is read
                        values.extend(_numbers(tail, filename))
                        self._open.pop(key, None)
                        return values
                    offset += len(chunk)
                    text = tail + chunk
                    cut = max(text.rfind(b"\n"), text.rfind(b" "), text.rfind(b"\t"))
                    tail, text = (text[cut + 1:], text[:cut + 1]) if cut >= 0 else (text, b"")
                    values.extend(_numbers(text, filename))
                self._open[key] = offset - len(tail)  # resume at the first number not read
                return values
            finally:
                os.close(fd)
        except OSError as exc:
            self._data.pop(key, None)
            raise FunctionError(f"data(): cannot read numbers from '{filename}': {exc.strerror or exc}") from None
        except FunctionError:
            self._data.pop(key, None)
            self._open.pop(key, None)
            raise


def _numbers(text: bytes, filename: str) -> list[float]:
    try:
        return [float(r) for r in text.split()]
    except ValueError as exc:
        raise FunctionError(f"data(): cannot read numbers from '{filename}': {exc}") from None


# ---------------------------------------------------------------- plain maths

def _log10(x):
    if x <= 0:
        raise FunctionError(f"log({x:g}): argument must be positive")
    return math.log10(x)


def _ln(x):
    if x <= 0:
        raise FunctionError(f"ln({x:g}): argument must be positive")
    return math.log(x)


def _asin(x):
    if not -1 <= x <= 1:
        raise FunctionError(f"arcsin({x:g}): argument must lie in [-1, 1]")
    return math.asin(x)


def _acos(x):
    if not -1 <= x <= 1:
        raise FunctionError(f"arccos({x:g}): argument must lie in [-1, 1]")
    return math.acos(x)


def power(x: float, y: float) -> float:
    """``x ^ y`` in floating point; overflow is an error instead of a hang or an infinity."""
    try:
        r = math.pow(x, y)
    except OverflowError:
        raise FunctionError(f"{x:g} ^ {y:g} is too large") from None
    except ValueError:
        raise FunctionError(f"{x:g} ^ {y:g} is not a real number") from None
    return r


def _sqrt(x, n=2.0):
    if n == 2.0:
        if x < 0:
            raise FunctionError(f"sqrt({x:g}): argument must not be negative")
        return math.sqrt(x)
    if x < 0 and float(n).is_integer() and int(n) % 2 == 1:
        return -power(-x, 1.0 / n)
    return power(x, 1.0 / n)


def _sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


# ---------------------------------------------------------------- interpolation (Table 6-7)

def _step(a, x):
    return 1.0 if x >= a else 0.0


def _pulse(lo, hi, x):
    return 1.0 if lo <= x <= hi else 0.0


def _clamp(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


def _linear(lo, hi, x):
    return lo + x * (hi - lo)


def _linearstep(lo, hi, x):
    if x < lo:
        return 0.0
    if x >= hi:
        return 1.0
    return (x - lo) / (hi - lo)


def _hermite(t):
    return t * t * (3.0 - 2.0 * t)


def _smooth(lo, hi, x):
    return lo + (hi - lo) * _hermite(_clamp(x, 0.0, 1.0))


def _smoothstep(lo, hi, x):
    if x < lo:
        return 0.0
    if x >= hi:
        return 1.0
    return _hermite((x - lo) / (hi - lo))


def _spline(v, *knots):
    """Catmull-Rom spline through equally spaced knots on [0, 1] (RenderMan convention, >= 4 knots)."""
    nseg = len(knots) - 3
    x = _clamp(v, 0.0, 1.0) * nseg
    seg = min(int(x), nseg - 1)
    t = x - seg
    p0, p1, p2, p3 = knots[seg:seg + 4]
    return 0.5 * ((2 * p1) + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t * t
                  + (-p0 + 3 * p1 - 3 * p2 + p3) * t * t * t)


# ---------------------------------------------------------------- random (Table 6-8)

def _uniform(u, lo, hi):
    return lo + (hi - lo) * u


def _iuniform(u, lo, hi):
    lo_i, hi_i = math.ceil(min(lo, hi)), math.floor(max(lo, hi))
    if hi_i < lo_i:
        return float(lo_i)
    return float(lo_i + min(int(u * (hi_i - lo_i + 1)), hi_i - lo_i))


def _gauss_from(u1, u2, mu, sigma):
    """Box-Muller, as the thesis specifies."""
    u1 = max(u1, 1e-300)
    return mu + sigma * math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


def _poisson_from(next_u, mu):
    if mu < 0:
        raise FunctionError(f"poisson({mu:g}): the mean must not be negative")
    total = 0
    while mu > 0:  # split large means so exp(-mu) does not underflow
        part = min(mu, 30.0)
        mu -= part
        limit, k, p = math.exp(-part), 0, next_u()
        while p > limit:
            k += 1
            p *= next_u()
        total += k
    return float(total)


class _KeyedStream:
    """Deterministic uniform numbers from a key: the same key always gives the same sequence."""

    __slots__ = ("_digest", "_i")

    def __init__(self, seed: int, key: tuple):
        self._digest = hashlib.blake2b(struct.pack(f"<q{len(key)}d", seed, *key), digest_size=32).digest()
        self._i = 0

    def __call__(self) -> float:
        if self._i >= 4:
            self._digest = hashlib.blake2b(self._digest, digest_size=32).digest()
            self._i = 0
        (v,) = struct.unpack_from("<Q", self._digest, 8 * self._i)
        self._i += 1
        return (v >> 11) * (1.0 / 9007199254740992.0)


def _make_random(kind: str):
    """Build the non-keyed, number-keyed, point-keyed and module-keyed forms of one distribution."""

    def draw(next_u, args):
        if kind == "random":
            return _uniform(next_u(), *args)
        if kind == "irandom":
            return _iuniform(next_u(), *args)
        if kind == "gaussian":
            return _gauss_from(next_u(), next_u(), *args)
        return _poisson_from(next_u, *args)

    def plain(env, *args):
        return draw(env.rng.random, args)

    def by_number(env, key, *args):
        return draw(_KeyedStream(env.seed, (float(key),)), args)

    def by_point(env, x, y, z, *args):
        return draw(_KeyedStream(env.seed, (float(x), float(y), float(z))), args)

    def by_module(env, module_key, *args):
        return draw(_KeyedStream(env.seed, module_key), args)

    return plain, by_number, by_point, by_module


# ---------------------------------------------------------------- noise (improved Perlin noise)

_PERM = list(range(256))
_random.Random(20031027).shuffle(_PERM)
_PERM = _PERM * 2


def _fade(t):
    return t * t * t * (t * (t * 6 - 15) + 10)


def _grad(h, x, y, z):
    h &= 15
    u = x if h < 8 else y
    v = y if h < 4 else (x if h in (12, 14) else z)
    return (u if h & 1 == 0 else -u) + (v if h & 2 == 0 else -v)


def noise3(x, y, z):
    """Perlin's improved gradient noise: smooth, band-limited, in [-1, 1]."""
    fx, fy, fz = math.floor(x), math.floor(y), math.floor(z)
    xi, yi, zi = int(fx) & 255, int(fy) & 255, int(fz) & 255
    x, y, z = x - fx, y - fy, z - fz
    u, v, w = _fade(x), _fade(y), _fade(z)
    p = _PERM
    a = p[xi] + yi
    aa, ab = p[a] + zi, p[a + 1] + zi
    b = p[xi + 1] + yi
    ba, bb = p[b] + zi, p[b + 1] + zi

    def lerp(t, a_, b_):
        return a_ + t * (b_ - a_)

    r = lerp(w, lerp(v, lerp(u, _grad(p[aa], x, y, z), _grad(p[ba], x - 1, y, z)),
                     lerp(u, _grad(p[ab], x, y - 1, z), _grad(p[bb], x - 1, y - 1, z))),
             lerp(v, lerp(u, _grad(p[aa + 1], x, y, z - 1), _grad(p[ba + 1], x - 1, y, z - 1)),
                  lerp(u, _grad(p[ab + 1], x, y - 1, z - 1), _grad(p[bb + 1], x - 1, y - 1, z - 1))))
    return max(-1.0, min(1.0, r))


def _noise1(x):
    return noise3(x, 0.5, 0.5)


def _noise2(x, y):
    return noise3(x, y, 0.5)


def _dnoise3(x, y, z, axis=0):
    """One component (axis 0, 1 or 2) of the gradient of noise3D, by central differences."""
    h = 1e-4
    d = [0.0, 0.0, 0.0]
    d[int(axis) % 3] = h
    return (noise3(x + d[0], y + d[1], z + d[2]) - noise3(x - d[0], y - d[1], z - d[2])) / (2 * h)


def _octaves(x, y, z, octaves, absolute):
    value, f = 0.0, 1.0
    while f <= octaves:
        n = noise3(x * f, y * f, z * f)
        value += (abs(n) if absolute else n) / f
        f *= 2.0
    return value


def _turbulence(x, y, z, octaves):
    return _octaves(x, y, z, octaves, True)


def _fractal_sum(x, y, z, octaves):
    return _octaves(x, y, z, octaves, False)


def _if(c, x, y):
    return x if c != 0 else y


def _pick(i, *items):
    """Element floor(i) of the list, counting from 0 and wrapping around it (a melody or a chord table)."""
    if not math.isfinite(i):
        raise FunctionError(f"pick: the index must be a finite number, not {i}")
    return items[int(math.floor(i)) % len(items)]


def _data(env, filename, line):
    return env.data(filename, line)


def _table() -> dict[str, Function]:
    rows: list[Function] = []

    def add(name, lo, hi, impl, doc, group, **kw):
        rows.append(Function(name, lo, hi, impl, doc, group, **kw))

    for name, impl, doc in [
        ("sin", math.sin, "sine of x (radians)"), ("cos", math.cos, "cosine of x (radians)"),
        ("tan", math.tan, "tangent of x (radians)"), ("arcsin", _asin, "inverse sine, in radians"),
        ("arccos", _acos, "inverse cosine, in radians"), ("arctan", math.atan, "inverse tangent, in radians"),
        ("log", _log10, "base-10 logarithm"), ("ln", _ln, "natural logarithm"),
        ("floor", lambda x: float(math.floor(x)), "largest integer not greater than x"),
        ("ceil", lambda x: float(math.ceil(x)), "smallest integer not less than x"),
        ("abs", abs, "absolute value"), ("sign", _sign, "1 if x > 0, 0 if x = 0, -1 if x < 0"),
        ("exp", lambda x: power(math.e, x), "e to the power x"),
        ("deg", math.degrees, "radians to degrees"), ("rad", math.radians, "degrees to radians"),
    ]:
        add(name, 1, 1, impl, doc, "maths")
    add("asin", 1, 1, _asin, "same as arcsin", "maths")
    add("acos", 1, 1, _acos, "same as arccos", "maths")
    add("atan", 1, 1, math.atan, "same as arctan", "maths")
    add("atan2", 2, 2, math.atan2, "angle of the point (x, y): atan2(y, x)", "maths")
    add("pow", 2, 2, power, "x to the power y (same as x ^ y)", "maths")
    add("sqrt", 1, 2, _sqrt, "n-th root of x, n defaulting to 2", "maths")
    add("min", 2, None, min, "smallest argument", "maths")
    add("max", 2, None, max, "largest argument", "maths")
    add("fmod", 2, 2, math.fmod, "remainder of x / y with the sign of x", "maths")
    add("if", 3, 3, _if, "x if c is not 0, else y: if(c, x, y)", "maths")
    add("pick", 2, None, _pick, "element floor(i) of the list, from 0, wrapping round: pick(i, a, b, c, ...)",
        "maths")
    add("step", 2, 2, _step, "0 if x < a, 1 if x >= a: step(a, x)", "interpolation")
    add("pulse", 3, 3, _pulse, "1 if min <= x <= max, else 0: pulse(min, max, x)", "interpolation")
    add("clamp", 3, 3, _clamp, "x limited to [min, max]: clamp(x, min, max)", "interpolation")
    add("linear", 3, 3, _linear, "min + x*(max - min): linear(min, max, x)", "interpolation")
    add("linearstep", 3, 3, _linearstep, "0 below min, 1 from max, linear between", "interpolation")
    add("smooth", 3, 3, _smooth, "Hermite ease-in/ease-out from min to max as x goes 0 to 1", "interpolation")
    add("smoothstep", 3, 3, _smoothstep, "0 below min, 1 from max, Hermite between", "interpolation")
    add("spline", 5, None, _spline, "Catmull-Rom spline at v through >= 4 equally spaced knots: "
        "spline(v, k0, k1, k2, k3, ...)", "interpolation")
    for kind, lo, doc in [("random", 2, "uniform real number in [min, max]"),
                          ("irandom", 2, "uniform integer in [min, max]"),
                          ("gaussian", 2, "normal distribution with mean mu and deviation sigma (Box-Muller)"),
                          ("poisson", 1, "Poisson distribution with mean mu")]:
        plain, by_number, by_point, by_module = _make_random(kind)
        add(kind, lo, lo, plain, doc, "random", uses_env=True)
        add(kind + "_k", lo + 1, lo + 1, by_number, doc + "; keyed to a number (first argument)", "random",
            uses_env=True)
        add(kind + "_p", lo + 3, lo + 3, by_point, doc + "; keyed to a point (first three arguments)", "random",
            uses_env=True)
        add(kind + "_s", lo, lo, by_module, doc + "; keyed to this module (symbol and parameters)", "random",
            uses_env=True, keyed_module=True)
    add("noise1D", 1, 1, _noise1, "Perlin noise of x, in [-1, 1]", "noise")
    add("noise2D", 2, 2, _noise2, "Perlin noise of (x, y), in [-1, 1]", "noise")
    add("noise3D", 3, 3, noise3, "Perlin noise of (x, y, z), in [-1, 1]", "noise")
    add("dnoise3D", 3, 4, _dnoise3, "component axis (0, 1, 2; default 0) of the gradient of noise3D", "noise")
    add("turbulence", 4, 4, _turbulence, "sum of |noise| over octaves: turbulence(x, y, z, octaves)", "noise")
    add("fractalSum", 4, 4, _fractal_sum, "sum of noise over octaves: fractalSum(x, y, z, octaves)", "noise")
    add("data", 2, 2, _data, "number on line `line` (1-based) of a text file in the program's folder: "
        "data(\"file.txt\", line)", "environment", uses_env=True)
    return {f.name: f for f in rows}


FUNCTIONS: dict[str, Function] = _table()

CONSTANTS: dict[str, float] = {
    "PI": math.pi, "E": math.e,
    # Appendix B duration constants, in beats (quarter note = 1).
    "WN": 4.0, "HN": 2.0, "QN": 1.0, "EN": 0.5, "SN": 0.25, "TN": 0.125, "XN": 0.0625,
}
