"""A parametric rewriting step on a columnar word: every production applied to all its modules at once.

The word is a code array, an arity array and float parameter columns (:class:`~lsys_studio.develop.word.Columns`).
For each rewritten symbol the step selects its modules, tries the productions in order on the modules not yet
claimed (arity, bracket-aware context through :func:`~lsys_studio.develop.vectorized.neighbours`, the condition
as one numpy expression from :mod:`lsys_studio.lang.vector_expr`), draws the stochastic choices in module order
from the same generator the generated Python step uses, and builds the next word with one gather plus one
assignment per successor parameter. Results equal those of the generated step (``parametric_codegen``); any
arithmetic trouble (a division by zero, an overflow, a domain error) raises :class:`Fallback` and the caller
redoes the step module by module, which gives the located error or Python's exact value.
"""

from __future__ import annotations

import numpy as np

from lsys_studio.develop import vectorized as vec
from lsys_studio.develop.word import Columns
from lsys_studio.lang.functions import FunctionError
from lsys_studio.lang.vector_expr import compile_vector, vectorizable

__all__ = ["ColumnarStep", "Fallback", "build_columnar", "MAX_WIDTH"]

MAX_WIDTH = 16  # more parameter slots than this and the columns cost more than tuples: keep the tuple path
_TROUBLE = (FloatingPointError, ArithmeticError, ValueError, TypeError, FunctionError)


class Fallback(Exception):
    """The columnar step cannot give the generated step's exact result here; redo this step module by module."""


class _Slot:
    """One module of a successor: where it lands (offset in the successor), its arity and its expressions."""

    __slots__ = ("offset", "arity", "first")

    def __init__(self, offset: int, arity: int, first: int):
        self.offset, self.arity, self.first = offset, arity, first


class _CMember:
    __slots__ = ("entry", "slots", "fn", "keeps_arity")

    def __init__(self, entry: int, slots: list[_Slot], fn, keeps_arity: bool):
        self.entry, self.slots, self.fn = entry, slots, fn
        self.keeps_arity = keeps_arity  # one module of the predecessor's arity: in place, arity unchanged


class _CUnit:
    __slots__ = ("arity", "sure", "left", "right", "cond", "members", "cumulative", "widths")

    def __init__(self, arity, sure, left, right, cond, members, cumulative, widths):
        self.arity, self.sure, self.left, self.right, self.cond = arity, sure, left, right, cond
        self.members, self.cumulative, self.widths = members, cumulative, widths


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
        self.alphabet_size = alphabet_size
        self.code_dtype = np.uint8 if alphabet_size <= 256 else np.int32
        self.lb, self.rb = ord(lb), ord(rb)
        self.ignore = sorted(ord(c) for c in ignore)
        pieces = [np.arange(alphabet_size, dtype=np.int64)]
        lengths = [1] * alphabet_size
        starts = list(range(alphabet_size))
        offset = alphabet_size
        self.units: list[tuple[int, list[_CUnit]]] = []
        self.has_context = False
        self.has_empty = False
        n_units = 0
        for code, units in units_by_code.items():
            compiled = []
            for u in units:
                n_units += 1
                prod = u.production
                formals = prod.formal_names()
                cond = None
                if prod.condition is not None:
                    cond = compile_vector([prod.condition], formals, settings, f"cond{n_units}")
                members = []
                for m in u.members:
                    slots, exprs = [], []
                    for k, t in enumerate(m.production.successor):
                        if t.args is None:
                            slots.append(_Slot(k, -1, 0))
                        else:
                            slots.append(_Slot(k, len(t.args), len(exprs)))
                            exprs.extend(t.args)
                    fn = compile_vector(exprs, formals, settings, f"succ{n_units}") if exprs else None
                    keeps = len(slots) == 1 and u.arity > 0 and slots[0].arity == u.arity
                    members.append(_CMember(len(starts), slots, fn, keeps))
                    pieces.append(np.array([ord(ch) for ch in m.codes], dtype=np.int64))
                    starts.append(offset)
                    lengths.append(m.length)
                    offset += m.length
                    self.has_empty = self.has_empty or m.length == 0
                widths = [a for _, a in u.left] + [u.arity] + [a for _, a in u.right]
                seen = arities.get(code, set())
                sure = seen == {u.arity} or (u.arity == 0 and seen <= {-1, 0})
                compiled.append(_CUnit(u.arity, sure, tuple((ord(c), a) for c, a in u.left),
                                       tuple((ord(c), a) for c, a in u.right), cond, members,
                                       np.array(u.cumulative[:-1], dtype=np.float64), widths))
                self.has_context = self.has_context or bool(u.left or u.right)
            self.units.append((ord(code), compiled))
        self.flat = np.concatenate(pieces).astype(self.code_dtype)
        self.starts = np.array(starts, dtype=np.int64)
        self.lengths = np.array(lengths, dtype=np.int64)
        self.all_single = all(k == 1 for k in lengths)
        self.single = self.flat.take(np.minimum(self.starts, len(self.flat) - 1))  # entry -> code, length-1 entries

    def step(self, cols: Columns, rnd, limit: int) -> Columns:
        """The next word's columns; raises :class:`Fallback` where the generated step must decide."""
        with np.errstate(all="raise"):
            try:
                return self._step(cols, rnd, limit)
            except _TROUBLE as exc:
                raise Fallback(str(exc)) from None

    def _step(self, cols: Columns, rnd, limit: int) -> Columns:
        C, A, P = cols
        n = len(C)
        entry = C.astype(np.int64)
        left_of = right_of = ext = ext_a = None
        if self.has_context:
            left_of, right_of = vec.neighbours(C, self.lb, self.rb, self.ignore)  # as the generated step has them
            ext = np.empty(n + 1, dtype=np.int32)
            ext[:n] = C
            ext[n] = -1
            ext_a = np.empty(n + 1, dtype=np.int8)
            ext_a[:n] = A
            ext_a[n] = -1
        chosen: list[tuple[_CMember, np.ndarray, list]] = []
        stochastic: list[tuple[_CUnit, np.ndarray, list]] = []
        for code, units in self.units:
            rem = (C == code).nonzero()[0]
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
                    keep = np.flatnonzero(good)
                    if not len(keep):
                        continue
                    if len(keep) < len(cand):
                        ok, cand = (keep if ok is None else ok.take(keep)), cand.take(keep)
                        lefts = [j.take(keep) for j in lefts]
                        rights = [j.take(keep) for j in rights]
                    rows = [*lefts, cand, *rights]
                vals = [P[t].take(r) for r, w in zip(rows, u.widths, strict=True) for t in range(w)]
                if u.cond is not None:
                    truth = np.asarray(u.cond(*vals)[0]) != 0
                    if truth.ndim == 0:
                        if not truth:
                            continue
                    elif not truth.all():
                        hit = truth.nonzero()[0]
                        if not len(hit):
                            continue
                        ok, cand = (hit if ok is None else ok.take(hit)), cand.take(hit)
                        vals = [v.take(hit) for v in vals]
                if ok is None:
                    rem = rem[:0]
                else:
                    taken = np.ones(len(rem), dtype=bool)
                    taken[ok] = False
                    rem = rem[taken]
                if len(u.members) == 1:
                    m = u.members[0]
                    entry[cand] = m.entry
                    chosen.append((m, cand, vals))
                else:
                    stochastic.append((u, cand, vals))
        if stochastic:
            self._choose(stochastic, chosen, entry, rnd)
        if self.all_single:  # every successor is one module: positions stay
            lens, total = None, n  # (the generated step checks the limit only where a word grows)
        else:
            lens = self.lengths.take(entry)
            total = int(lens.sum())
            if total > limit or (self.has_empty and n + int(np.cumsum(lens - 1).max(initial=0)) > limit):
                raise Fallback("size limit")  # the generated step raises it, at the production it names
        if total == n and not self.has_empty:  # every successor is one module: positions stay
            out_codes = self.single.take(entry)
            out_a = A.copy()
            out_p = P.copy()
            out_start = None
        else:
            idx = np.int32 if total < 2**31 - 1 else np.int64
            lens = lens.astype(idx)
            ends = np.cumsum(lens, dtype=idx)
            out_start = ends - lens
            src = np.cumsum(np.bincount(ends[:-1], minlength=total + 1)[:total], dtype=idx)  # np.repeat(arange)
            del ends, lens
            base = (self.starts.take(entry) - out_start).astype(idx).take(src)
            base += np.arange(total, dtype=idx)
            out_codes = self.flat.take(base)
            del base
            out_a = A.take(src)
            out_p = P.take(src, axis=1)
            del src
        for m, sel, vals in chosen:
            o = out_start.take(sel) if out_start is not None else sel
            res = m.fn(*vals) if m.fn is not None else ()
            for s in m.slots:
                at = o + s.offset if s.offset else o
                if out_start is not None or not m.keeps_arity:
                    out_a[at] = s.arity
                for t in range(max(s.arity, 0)):
                    out_p[t][at] = res[s.first + t]
        return Columns(out_codes, out_a, out_p)

    @staticmethod
    def _choose(stochastic, chosen, entry, rnd) -> None:
        """Stochastic members: one draw per module, in module order, as the generated step draws."""
        pos = np.concatenate([sel for _, sel, _ in stochastic])
        order = np.argsort(pos, kind="stable")
        draws = np.empty(len(pos), dtype=np.float64)
        draws[order] = [rnd() for _ in range(len(pos))]
        at = 0
        for u, sel, vals in stochastic:
            r = draws[at:at + len(sel)]
            at += len(sel)
            which = np.searchsorted(u.cumulative, r, side="right")
            for k, m in enumerate(u.members):
                hit = np.flatnonzero(which == k)
                if not len(hit):
                    continue
                s = sel[hit]
                entry[s] = m.entry
                chosen.append((m, s, [v[hit] if isinstance(v, np.ndarray) else v for v in vals]))
