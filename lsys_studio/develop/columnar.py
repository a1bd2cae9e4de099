"""A parametric rewriting step on a columnar word: every production applied to all its modules at once.

The word is a code array, an arity array and float parameter columns (:class:`~lsys_studio.develop.word.Columns`).
For each rewritten symbol the step selects its modules, tries the productions in order on the modules not yet
claimed (arity, bracket-aware context through :func:`~lsys_studio.develop.vectorized.neighbours`, the condition
as one numpy expression from :mod:`lsys_studio.lang.vector_expr`), draws the stochastic choices in module order
from the same generator the generated Python step uses, and builds the next word with one gather of the old
columns (each module copied as many times as its successor is long) plus one assignment per successor module
and parameter that differs from that copy. Memory: the new columns, the repeat index and one array per
matched production's positions; parameter values are gathered again when written, never kept per member.
Results equal those of the generated step (``parametric_codegen``); any arithmetic trouble (a division by
zero, an overflow, a domain error) or the size limit raises :class:`Fallback` and the caller redoes the step
module by module, which gives the located error or Python's exact value.
"""

from __future__ import annotations

import random
import sys

import numpy as np

from lsys_studio.develop import vectorized as vec
from lsys_studio.develop.word import Columns
from lsys_studio.lang.expr import Var
from lsys_studio.lang.functions import FunctionError
from lsys_studio.lang.vector_expr import compile_vector, vectorizable

__all__ = ["ColumnarStep", "Fallback", "build_columnar", "MAX_WIDTH"]

MAX_WIDTH = 16  # more parameter slots than this and the columns cost more than tuples: keep the tuple path
_CHUNK = 1 << 18  # modules written at a time (bounds the temporaries of a 10-million-module step)
_TROUBLE = (FloatingPointError, ArithmeticError, ValueError, TypeError, FunctionError)


class Fallback(Exception):
    """The columnar step cannot give the generated step's exact result here; redo this step module by module."""


def _take(arr: np.ndarray, index: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``arr.take(index)`` in chunks: numpy converts a 32-bit index to a 64-bit copy first, which for a
    10-million-module word would be the largest array of the step."""
    if out is None:
        out = np.empty(len(index), dtype=arr.dtype)
    for first in range(0, len(index), _CHUNK):
        arr.take(index[first:first + _CHUNK], out=out[first:first + _CHUNK])
    return out


def _randoms(rng: random.Random, k: int) -> np.ndarray:
    """The next ``k`` values of ``rng.random()``, leaving ``rng`` where ``k`` calls would.

    ``random()`` turns two 32-bit Mersenne Twister outputs a, b into (a >> 5, b >> 6) / 2**53; ``getrandbits``
    of 64k bits returns 2k outputs as one integer, least significant word first (CPython), so the same
    doubles come out of one call. Generators other than ``random.Random`` itself are called k times."""
    if type(rng) is not random.Random or sys.byteorder != "little" or k == 0:
        return np.array([rng.random() for _ in range(k)], dtype=np.float64)
    words = np.frombuffer(rng.getrandbits(64 * k).to_bytes(8 * k, "little"), dtype="<u4")
    a = (words[0::2] >> 5).astype(np.float64)
    b = (words[1::2] >> 6).astype(np.float64)
    return (a * 67108864.0 + b) * (1.0 / 9007199254740992.0)


class _Slot:
    """One module of a successor: its offset in the successor, code, arity, where its expressions start,
    and what it shares with the predecessor it replaces (the copy already holds those)."""

    __slots__ = ("offset", "code", "arity", "first", "keep_code", "keep_arity", "keep_values")

    def __init__(self, offset, code, arity, first, keep_code, keep_arity, keep_values):
        self.offset, self.code, self.arity, self.first = offset, code, arity, first
        self.keep_code, self.keep_arity, self.keep_values = keep_code, keep_arity, keep_values


class _CMember:
    __slots__ = ("length", "slots", "fn")

    def __init__(self, length: int, slots: list[_Slot], fn):
        self.length, self.slots, self.fn = length, slots, fn


class _CUnit:
    __slots__ = ("arity", "sure", "left", "right", "cond", "members", "cumulative", "widths")

    def __init__(self, arity, sure, left, right, cond, members, cumulative, widths):
        self.arity, self.sure, self.left, self.right, self.cond = arity, sure, left, right, cond
        self.members, self.cumulative, self.widths = members, cumulative, widths

    def values(self, P: np.ndarray, rows: list[np.ndarray]) -> list[np.ndarray]:
        """The bound parameters, in formal order (left context, predecessor, right context)."""
        return [P[t].take(r) for r, w in zip(rows, self.widths, strict=True) for t in range(w)]


def _exprs_of(unit) -> list:
    prod = unit.production
    out = [prod.condition] if prod.condition is not None else []
    for m in unit.members:
        out.extend(a for t in m.production.successor for a in t.args or ())
    return out


def build_columnar(units_by_code: dict, alphabet_size: int, settings: dict[str, float], lb: str, rb: str,
                   ignore: frozenset[str], width: int, arities: dict[str, set[int]]) -> ColumnarStep | None:
    """The columnar step of these compiled units, or None when some expression cannot be vectorised
    (it draws random numbers, reads a file or the module's key) or the modules are too wide."""
    if width > MAX_WIDTH:
        return None
    if not all(vectorizable(e) for us in units_by_code.values() for u in us for e in _exprs_of(u)):
        return None
    return ColumnarStep(units_by_code, alphabet_size, settings, lb, rb, ignore, width, arities)


class ColumnarStep:
    """One parallel rewriting step ``Columns -> Columns`` (see the module docstring)."""

    def __init__(self, units_by_code: dict, alphabet_size: int, settings: dict[str, float], lb: str, rb: str,
                 ignore: frozenset[str], width: int, arities: dict[str, set[int]]):
        """``arities``: for each code, the arities (-1: no parentheses) its modules can have in this system's
        words; a unit whose symbol only ever has the unit's arity skips the arity test."""
        self.width = width
        self.lb, self.rb = ord(lb), ord(rb)
        self.ignore = sorted(ord(c) for c in ignore)
        self.units: list[tuple[int, list[_CUnit]]] = []
        self.has_context = False
        self.has_empty = False
        self.all_single = True
        n_units = 0
        for code, units in units_by_code.items():
            compiled = []
            seen = arities.get(code, set())
            for u in units:
                n_units += 1
                prod = u.production
                formals = prod.formal_names()
                index_of = {name: i for i, name in enumerate(formals)}
                strict_at = sum(q.arity for q in prod.left)
                if u.arity > 0:
                    known = u.arity  # the arity every matched module has
                else:
                    known = next(iter(seen)) if len(seen) == 1 else None
                cond = None
                if prod.condition is not None:
                    cond = compile_vector([prod.condition], formals, settings, f"cond{n_units}")
                members = []
                for m in u.members:
                    slots, exprs = [], []
                    for k, t in enumerate(m.production.successor):
                        arity = -1 if t.args is None else len(t.args)
                        keep = tuple(type(a) is Var and index_of.get(a.name) == strict_at + j
                                     for j, a in enumerate(t.args or ()))
                        slots.append(_Slot(k, ord(m.codes[k]), arity, len(exprs), m.codes[k] == code,
                                           known is not None and arity == known, keep))
                        exprs.extend(t.args or ())
                    fn = compile_vector(exprs, formals, settings, f"succ{n_units}") if exprs else None
                    members.append(_CMember(m.length, slots, fn))
                    self.has_empty = self.has_empty or m.length == 0
                    self.all_single = self.all_single and m.length == 1
                widths = [a for _, a in u.left] + [u.arity] + [a for _, a in u.right]
                sure = seen == {u.arity} or (u.arity == 0 and seen <= {-1, 0})
                compiled.append(_CUnit(u.arity, sure, tuple((ord(c), a) for c, a in u.left),
                                       tuple((ord(c), a) for c, a in u.right), cond, members,
                                       np.array(u.cumulative[:-1], dtype=np.float64), widths))
                self.has_context = self.has_context or bool(u.left or u.right)
            self.units.append((ord(code), compiled))
        slots = [s for _, us in self.units for u in us for m in u.members for s in m.slots]
        self.codes_fixed = self.all_single and all(s.keep_code for s in slots)
        self.arities_fixed = self.all_single and all(s.keep_arity for s in slots)
        self._neighbours: tuple | None = None  # (codes, left, right) of the last step's word

    def step(self, cols: Columns, rng: random.Random, limit: int) -> Columns:
        """The next word's columns; raises :class:`Fallback` where the generated step must decide."""
        with np.errstate(all="raise"):
            try:
                return self._step(cols, rng, limit)
            except _TROUBLE as exc:
                raise Fallback(str(exc)) from None

    def _step(self, cols: Columns, rng: random.Random, limit: int) -> Columns:
        C, A, P = cols
        n = len(C)
        idx = np.int32 if 2 * n < 2**31 - 1 else np.int64
        left_of = right_of = ext = ext_a = None
        if self.has_context:
            if self._neighbours is not None and self._neighbours[0] is C:  # the same codes as last step
                left_of, right_of = self._neighbours[1:]
            else:
                left_of, right_of = vec.neighbours(C, self.lb, self.rb, self.ignore)  # as the generated step
                self._neighbours = (C, left_of, right_of)
            ext = np.empty(n + 1, dtype=np.int32)
            ext[:n] = C
            ext[n] = -1
            ext_a = np.empty(n + 1, dtype=np.int8)
            ext_a[:n] = A
            ext_a[n] = -1
        chosen: list[tuple[_CUnit, _CMember, list[np.ndarray]]] = []  # rows: context..., predecessor, context...
        stochastic: list[tuple[_CUnit, list[np.ndarray]]] = []
        for code, units in self.units:
            rem = (C == code).nonzero()[0].astype(idx)
            for u in units:
                if not len(rem):
                    break
                ok = None  # which of rem this unit takes, as indices into rem (None: all of them)
                cand = rem
                if not u.sure:  # some modules of this symbol may have another arity
                    ar = A.take(rem)
                    hit = (ar == u.arity if u.arity else ar <= 0).nonzero()[0]
                    if not len(hit):
                        continue
                    if len(hit) < len(rem):
                        ok, cand = hit, rem.take(hit)
                rows = [cand]
                if u.left or u.right:
                    good = np.ones(len(cand), dtype=bool)
                    lefts = []
                    j = cand
                    for want, arity in reversed(u.left):
                        j = left_of.take(j)
                        a = ext_a.take(j)
                        good &= (ext.take(j) == want) & (a == arity if arity else a <= 0)
                        lefts.append(j)
                    lefts.reverse()
                    rights = []
                    j = cand
                    for want, arity in u.right:
                        j = right_of.take(j)
                        a = ext_a.take(j)
                        good &= (ext.take(j) == want) & (a == arity if arity else a <= 0)
                        rights.append(j)
                    keep = good.nonzero()[0]
                    if not len(keep):
                        continue
                    if len(keep) < len(cand):
                        ok, cand = (keep if ok is None else ok.take(keep)), cand.take(keep)
                        lefts = [j.take(keep) for j in lefts]
                        rights = [j.take(keep) for j in rights]
                    rows = [*lefts, cand, *rights]
                if u.cond is not None:
                    truth = np.asarray(u.cond(*u.values(P, rows))[0]) != 0
                    if truth.ndim == 0:
                        if not truth:
                            continue
                    elif not truth.all():
                        hit = truth.nonzero()[0]
                        if not len(hit):
                            continue
                        ok = hit if ok is None else ok.take(hit)
                        rows = [r.take(hit) for r in rows]
                    del truth
                if ok is None:
                    rem = rem[:0]
                else:
                    taken = np.ones(len(rem), dtype=bool)
                    taken[ok] = False
                    rem = rem[taken]
                if len(u.members) == 1:
                    chosen.append((u, u.members[0], rows))
                else:
                    stochastic.append((u, rows))
        if stochastic:
            self._choose(stochastic, chosen, rng)
        if self.all_single:  # every successor is one module: positions stay
            out_start = None  # (the generated step checks the limit only where a word grows)
            # arrays are never changed once made, so codes (and arities) no production changes are shared
            out_codes = C if self.codes_fixed else C.copy()
            out_a = A if self.arities_fixed else A.copy()
            out_p = P.copy()
        else:
            lens = np.ones(n, dtype=idx)
            for u, m, rows in chosen:
                if m.length != 1:
                    lens[rows[len(u.left)]] = m.length
            total = int(lens.sum(dtype=np.int64))
            if total > limit or (self.has_empty and n + int(np.cumsum(lens - 1).max(initial=0)) > limit):
                raise Fallback("size limit")  # the generated step raises it, at the production it names
            if total >= 2**31 - 1:
                lens = lens.astype(np.int64)
            src = np.repeat(np.arange(n, dtype=lens.dtype), lens)
            out_start = np.cumsum(lens, dtype=lens.dtype)
            out_start -= lens
            del lens
            out_codes, out_a = _take(C, src), _take(A, src)
            out_p = np.empty((P.shape[0], total), dtype=P.dtype)
            for t in range(P.shape[0]):
                _take(P[t], src, out_p[t])
            del src
        while chosen:
            u, m, all_rows = chosen.pop()
            for first in range(0, len(all_rows[0]), _CHUNK):  # in chunks: the temporaries stay small
                rows = [r[first:first + _CHUNK] for r in all_rows]
                self._write(u, m, rows, out_start, out_codes, out_a, out_p, P)
        return Columns(out_codes, out_a, out_p)

    @staticmethod
    def _write(u: _CUnit, m: _CMember, rows, out_start, out_codes, out_a, out_p, P) -> None:
        """Write member ``m``'s successors of the modules ``rows`` into the new columns."""
        sel = rows[len(u.left)]
        o = out_start.take(sel) if out_start is not None else sel
        res = None
        for s in m.slots:
            at = o + s.offset if s.offset else o
            if not s.keep_code:
                out_codes[at] = s.code
            if not s.keep_arity:
                out_a[at] = s.arity
            for t, kept in enumerate(s.keep_values):
                if kept:
                    continue  # the predecessor's own value, already copied
                if res is None:
                    res = m.fn(*u.values(P, rows))
                out_p[t][at] = res[s.first + t]

    @staticmethod
    def _choose(stochastic, chosen, rng) -> None:
        """Stochastic members: one draw per module, in module order, as the generated step draws."""
        strict = [rows[len(u.left)] for u, rows in stochastic]
        if len(strict) == 1:  # one choice point: its positions are in module order already
            draws = _randoms(rng, len(strict[0]))
        else:
            pos = np.concatenate(strict)
            order = np.argsort(pos, kind="stable")
            draws = np.empty(len(pos), dtype=np.float64)
            draws[order] = _randoms(rng, len(pos))
        at = 0
        for (u, rows), sel in zip(stochastic, strict, strict=True):
            r = draws[at:at + len(sel)]
            at += len(sel)
            which = np.searchsorted(u.cumulative, r, side="right")
            for k, m in enumerate(u.members):
                hit = (which == k).nonzero()[0]
                if len(hit):
                    chosen.append((u, m, [x.take(hit) for x in rows]))
