"""Incremental development of a timed L-system (thesis 8.5.2): forward prediction with an epsilon.

The developing word is held as numpy arrays in word order (symbol codes, a parameter matrix, birth
times, birth ages, deaths, keys), so sampling costs nothing between rewrites: ``advance(t)`` compares
``t`` with the predicted next change (the earliest death, 8.5.2.4) and returns at once when nothing is
due. When modules are due, all of them are rewritten together; conditions and successor parameters of
context-free productions are evaluated for all modules of a symbol at once (:mod:`lsys_studio.lang.
vector_expr`), and the new word is assembled with array operations. Since a module's fate depends only
on itself (keyed choices, birth = parent's death), this equals rewriting one instant at a time. With
temporal context ("what was played before") the order matters, so each instant is processed on its
own, earliest first: modules due within ``epsilon`` of each other are rewritten in parallel
(MIN_CHANGE_EPSILON, Figure 8-33), and the notes born at one instant form one onset.

Births come out in one total order, whatever the steps ``advance`` is called with: by time, then by
position in the word just after that instant. A pass may rewrite several instants at once, so one
instant's births can be made by several passes; their word positions are carried through later passes
until no module left can die at that instant (:meth:`TimedState._carry`).
"""

from __future__ import annotations

import math
import random
from bisect import bisect_left
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lsys_studio.develop.budget import WorkBudget
from lsys_studio.develop.context import sound_token
from lsys_studio.develop.discrete import _diag
from lsys_studio.develop.timed_word import TimedWord
from lsys_studio.errors import EvaluationError
from lsys_studio.lang.functions import RUNTIME_ERRORS
from lsys_studio.lang.vector_expr import compile_vector

if TYPE_CHECKING:
    from lsys_studio.develop.timed import TimedSystem

__all__ = ["TimedState", "Birth", "mix_keys"]

_U = np.uint64


def mix_keys(x: np.ndarray) -> np.ndarray:
    """:func:`~lsys_studio.develop.timed.mix_key` on an array of keys (uint64 arithmetic wraps)."""
    x = x + _U(0x9E3779B97F4A7C15)
    x = (x ^ (x >> _U(30))) * _U(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> _U(27))) * _U(0x94D049BB133111EB)
    return x ^ (x >> _U(31))


def _uniforms(keys: np.ndarray) -> np.ndarray:
    return (mix_keys(keys ^ _U(0x5DEECE66D)) >> _U(11)).astype(np.float64) * (1.0 / 9007199254740992.0)


@dataclass(frozen=True, slots=True)
class Birth:
    """A module born during ``advance``: when, which symbol, its parameters, and when it will die."""

    time: float
    order: int  # position among the modules born at this instant, in word order (whatever the sampling)
    name: str
    params: tuple[float, ...] | None
    death: float
    age0: float


class TimedState:
    """The developing word of a :class:`TimedSystem`; create with :meth:`TimedSystem.state`."""

    def __init__(self, system: TimedSystem, seed: int | None = None, record_births: bool = True):
        self.system = system
        self.seed = seed
        self.record_births = record_births
        arity = 0
        for t in system.model.axiom:
            arity = max(arity, len(t.args or ()))
        for p in system.model.productions:
            arity = max(arity, p.strict.arity, *(len(t.args or ()) for t in p.successor))
        self.width = arity
        self._dev_fns: dict[int, object] = {}
        self.reset()

    # ---- state
    def reset(self) -> None:
        s = self.system
        s.env.rng = random.Random(s.seed_of(self.seed))
        mods = s.axiom_modules(self.seed)
        n = len(mods)
        self.code = np.array([m[0] for m in mods], dtype=np.int32)
        self.npar = np.array([len(m[1]) if m[1] is not None else -1 for m in mods], dtype=np.int16)
        self.P = np.zeros((n, max(self.width, 1)))
        for i, m in enumerate(mods):
            if m[1]:
                self.P[i, :len(m[1])] = m[1]
        self.birth = np.zeros(n)
        self.age0 = np.array([m[3] for m in mods], dtype=np.float64)
        self.death = np.array([m[4] for m in mods], dtype=np.float64)
        self.key = np.array([m[5] for m in mods], dtype=np.uint64)
        self.flags = np.array([m[6] for m in mods], dtype=np.uint8)
        self.now = 0.0
        self.next_change = float(self.death.min()) if n else math.inf
        self.onset_times: list[float] = []
        self.onsets: list[tuple] = []
        self._clear_births()
        self._record(np.arange(n), 0.0)

    def _clear_births(self) -> None:
        self.births: list[Birth] = []  # births whose instant is complete, in time and word order
        # Births whose instant may still grow, in word order, as arrays: place (2 * row, or 2 * row - 1 for
        # the gap before a row once the module is rewritten), time, code, npar, parameters, death, age0.
        w = self.P.shape[1]
        self._open = (np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int32), np.zeros(0, np.int16),
                      np.zeros((0, w)), np.zeros(0), np.zeros(0))

    def snapshot(self):
        """A copy of the state, with the births not yet returned (after a reset: the axiom's)."""
        arrays = tuple(a.copy() for a in (self.code, self.npar, self.P, self.birth, self.age0, self.death, self.key,
                                          self.flags))
        births = list(self.births), self._open  # (open arrays are replaced, never changed in place)
        return arrays, self.now, self.next_change, list(self.onset_times), list(self.onsets), births

    def restore(self, snap) -> None:
        arrays, self.now, self.next_change, times, onsets, births = snap
        (self.code, self.npar, self.P, self.birth, self.age0, self.death, self.key, self.flags) = (
            a.copy() for a in arrays)
        self.onset_times, self.onsets = list(times), list(onsets)
        done, self._open = births
        self.births = list(done)

    def __len__(self) -> int:
        return len(self.code)

    # ---- development
    def advance(self, t: float, budget: WorkBudget | None = None) -> list[Birth]:
        """Develop to global time ``t`` (>= the current time); returns the modules born on the way.
        With ``budget`` the rewrites are spent from it (``derive --time``; playback bounds the piece)."""
        if not (math.isfinite(t) and t >= 0):
            raise ValueError(f"global time must be a finite number >= 0, not {t!r}")
        if t < self.now - self.system.epsilon:
            raise ValueError(f"already developed to time {self.now:g}; restart (reset) to go back to {t:g}")
        eps = self.system.epsilon
        limit = t - eps
        ordered = self.system.has_context
        with np.errstate(all="ignore"):  # arithmetic faults are looked for in the results (non-finite values)
            while self.next_change < limit:
                if ordered:
                    due = (self.death <= self.next_change + eps) & (self.death < limit)
                else:
                    due = self.death < limit
                rows = np.flatnonzero(due)
                if budget is not None:
                    budget.spend_rewrites(len(rows), self.next_change)
                self._pass(rows, self.next_change)
                self.next_change = float(self.death.min()) if len(self.death) else math.inf
                if len(self._open[1]) and self._open[1].min() < self.next_change:
                    self._close(self.next_change)
        self.now = max(self.now, t)
        self._close(math.inf)
        out, self.births = self.births, []
        return out

    def _pass(self, idx: np.ndarray, instant: float) -> None:
        s = self.system
        n = len(self.code)
        counts = np.ones(n, dtype=np.int64)
        counts[idx] = 0
        vector_jobs = []  # (rows, member, outputs)
        scalar_jobs = {}  # row -> children tuples
        keep_rows = []  # unmatched untimed rows (kept, one step later)
        arity_of = np.maximum(self.npar[idx], 0)
        group_key = self.code[idx].astype(np.int64) * 1024 + arity_of
        single = len(group_key) and group_key.min() == group_key.max()
        for gk in (group_key[:1] if single else np.unique(group_key)):
            rows = idx if single else idx[group_key == gk]
            code, arity = int(gk // 1024), int(gk % 1024)
            units = s.units.get((code, arity), ())
            if all(u.vectorised for u in units):
                rows = self._vector_units(units, rows, arity, counts, vector_jobs)
            else:
                kept = []
                for r in rows.tolist():
                    m = self._module(r)
                    children = s.rewrite(m, self._before(r) if s.has_context else None)
                    if len(children) == 1 and children[0][5] == m[5]:  # untimed, nothing applied: kept (its key), not born
                        kept.append(r)
                        continue
                    scalar_jobs[r] = children
                    counts[r] = len(children)
                rows = np.array(kept, dtype=rows.dtype)
            if len(rows):
                if (code, arity) in s._beta:
                    counts[rows] = 0  # a timed module nothing rewrites dies (Figure 8-32)
                else:
                    keep_rows.append(rows)
                    counts[rows] = 1
        self._assemble(idx, counts, vector_jobs, scalar_jobs, keep_rows, instant)

    def _vector_units(self, units, rows, arity, counts, jobs):
        params = self.P[rows, :arity]
        for u in units:
            if not len(rows):
                break
            if u.cond_vector is not None:
                try:
                    ok = np.asarray(u.cond_vector(*params.T)[0]) != 0
                except RUNTIME_ERRORS:
                    self._raise_scalar(rows)  # the module-by-module path names the production and module
                    raise
                if ok.shape != rows.shape:
                    ok = np.broadcast_to(ok, rows.shape)
                if ok.all():
                    matched, mparams, rows = rows, params, rows[:0]
                else:
                    matched, mparams, rows, params = rows[ok], params[ok], rows[~ok], params[~ok]
            else:
                matched, mparams, rows = rows, params, rows[:0]
            if not len(matched):
                continue
            pick = np.searchsorted(u.cumulative, _uniforms(self.key[matched]), side="right") \
                if len(u.members) > 1 else None
            for mi, m in enumerate(u.members):
                if pick is None:
                    mrows, mp = matched, mparams
                else:
                    sel = pick == mi
                    mrows, mp = matched[sel], mparams[sel]
                if not len(mrows):
                    continue
                try:
                    outs = m.vector(*mp.T)
                except RUNTIME_ERRORS:
                    self._raise_scalar(mrows)
                    raise
                if not all(np.isfinite(o).all() for o in outs if isinstance(o, np.ndarray)):
                    self._raise_scalar(mrows)
                jobs.append((mrows, m, outs))
                counts[mrows] = len(m.codes)
        return rows

    def _raise_scalar(self, rows) -> None:
        for r in rows.tolist():
            self.system.rewrite(self._module(r))  # raises the error naming the production and module

    def _module(self, r: int) -> tuple:
        k = int(self.npar[r])
        params = tuple(self.P[r, :k].tolist()) if k >= 0 else None
        return (int(self.code[r]), params, float(self.birth[r]), float(self.age0[r]), float(self.death[r]),
                int(self.key[r]), int(self.flags[r]))

    def _before(self, r: int) -> list[tuple]:
        b = float(self.birth[r])
        k = bisect_left(self.onset_times, b - self.system.epsilon)
        return self.onsets[:k]

    def _assemble(self, idx, counts, vector_jobs, scalar_jobs, keep_rows, instant: float) -> None:
        s = self.system
        total = int(counts.sum())
        if total > s.size_limit:
            raise s.limit_error(total, instant)
        if len(idx) and total == len(counts) and bool((counts[idx] == 1).all()):
            self._in_place(vector_jobs, scalar_jobs, keep_rows, instant)
            return
        starts = np.cumsum(counts) - counts
        code = np.empty(total, dtype=np.int32)
        npar = np.empty(total, dtype=np.int16)
        P = np.zeros((total, self.P.shape[1]))
        birth = np.empty(total)
        age0 = np.empty(total)
        death = np.empty(total)
        key = np.empty(total, dtype=np.uint64)
        flags = np.empty(total, dtype=np.uint8)
        due = np.zeros(len(counts), dtype=bool)
        due[idx] = True
        for rows in [np.flatnonzero(~due), *keep_rows]:  # copied as they are (kept untimed: one step later)
            pos = starts[rows]
            code[pos], npar[pos], P[pos] = self.code[rows], self.npar[rows], self.P[rows]
            birth[pos], age0[pos], key[pos], flags[pos] = self.birth[rows], self.age0[rows], self.key[rows], \
                self.flags[rows]
            death[pos] = self.death[rows]
        for rows in keep_rows:
            death[starts[rows]] += 1.0
        arrays = (code, npar, P, birth, age0, death, key, flags)
        born = self._fill(vector_jobs, scalar_jobs, starts, arrays)
        self.code, self.npar, self.P, self.birth, self.age0, self.death, self.key, self.flags = arrays
        if len(self._open[0]):
            gone = due
            for rows in keep_rows:
                gone[rows] = False
            self._carry(starts, gone, total)
        if born:
            self._record(np.sort(np.concatenate(born)), instant)

    def _in_place(self, vector_jobs, scalar_jobs, keep_rows, instant: float) -> None:
        """Every due module has exactly one successor: the word keeps its shape, update the rows."""
        for rows in keep_rows:
            self.death[rows] += 1.0
        arrays = (self.code, self.npar, self.P, self.birth, self.age0, self.death, self.key, self.flags)
        n = len(self.code)
        born = self._fill(vector_jobs, scalar_jobs, np.arange(n), arrays)
        if len(self._open[0]):
            gone = np.zeros(n, dtype=bool)
            for rows, _m, _o in vector_jobs:
                gone[rows] = True
            gone[list(scalar_jobs)] = True
            self._carry(np.arange(n), gone, n)
        if born:
            self._record(np.sort(np.concatenate(born)), instant)

    def _carry(self, starts: np.ndarray, gone: np.ndarray, total: int) -> None:
        """Move the open births' places through a pass: row r went to ``starts[r]`` (``gone``: replaced by
        its successors, so its place is the gap before them); the order among the open births never changes."""
        k, *rest = self._open
        row = (k + 1) >> 1  # 2r -> r; 2g - 1 (the gap before row g) -> g
        ext_starts = np.append(starts, total)
        ext_gone = np.append(gone, True)
        self._open = (2 * ext_starts[row] - ext_gone[row], *rest)

    def _close(self, before: float) -> None:
        """Births before ``before`` are final (no module left dies earlier): out in time, then word, order."""
        times = self._open[1]
        done = times < before
        if not done.any():
            return
        closing = np.flatnonzero(done)
        closing = closing[np.argsort(times[closing], kind="stable")]
        _k, time, code, npar, P, death, age0 = (a[closing].tolist() for a in self._open)
        names = self.system.alphabet.names
        births, last, order = self.births, None, 0
        for b, c, k, p, d, a in zip(time, code, npar, P, death, age0, strict=True):
            order = order + 1 if b == last else 0
            last = b
            births.append(Birth(b, order, names[c], tuple(p[:k]) if k >= 0 else None, d, a))
        keep = np.flatnonzero(~done)
        self._open = tuple(a[keep] for a in self._open)

    def _fill(self, vector_jobs, scalar_jobs, starts, arrays) -> list:
        code, npar, P, birth, age0, death, key, flags = arrays
        born = [starts[rows] + j for rows, m, _o in vector_jobs for j in range(len(m.codes))]
        for rows, m, outs in vector_jobs:
            self._fill_vector(rows, m, outs, starts, arrays)
        for r, children in scalar_jobs.items():
            for j, (c, p, b, a, d, k, f) in enumerate(children):
                pos = starts[r] + j
                code[pos], birth[pos], age0[pos], death[pos], key[pos], flags[pos] = c, b, a, d, k, f
                npar[pos] = len(p) if p is not None else -1
                if p:
                    P[pos, :len(p)] = p
                born.append(np.array([pos]))
        return born

    def _fill_vector(self, rows, m, outs, starts, arrays) -> None:
        s = self.system
        code, npar, P, birth, age0, death, key, flags = arrays
        parent_death = self.death[rows]
        parent_key = self.key[rows]
        parent = (int(self.code[rows[0]]), int(self.npar[rows[0]]), int(self.flags[rows[0]]))
        by_step = (parent[0], max(parent[1], 0)) not in s._beta  # the parent is untimed
        in_place = code is self.code
        col = 0
        ages = outs[sum(max(a, 0) for a in m.arities):]
        base = starts[rows]
        for j, (c, ar) in enumerate(zip(m.codes, m.arities, strict=True)):
            pos = base + j if j else base
            arity = max(ar, 0)
            shown = s.shown(c, arity, m.production.successor[j].age is not None)
            if not (in_place and (c, ar, shown) == parent):  # a module becoming itself keeps these
                code[pos] = c
                npar[pos] = ar
                flags[pos] = shown
            for k in range(arity):
                P[pos, k] = outs[col]
                col += 1
            a = ages[j]
            birth[pos] = parent_death
            age0[pos] = a
            beta = s._beta.get((c, arity))
            if beta is not None:
                life = beta - np.asarray(a, dtype=float)
                if np.any(life <= s.epsilon):
                    bad = np.broadcast_to(life <= s.epsilon, rows.shape)
                    s.death(c, arity, 0.0, float(np.broadcast_to(a, rows.shape)[int(np.argmax(bad))]), False,
                            (m.production.successor[j].line, m.production.successor[j].column))
                death[pos] = parent_death + life
            elif (c, arity) in s.units:
                death[pos] = parent_death + 1.0 if by_step else np.ceil(parent_death - s.epsilon)
            else:
                death[pos] = math.inf
            key[pos] = mix_keys(parent_key ^ _U(j + 1))

    def _record(self, positions: np.ndarray, instant: float) -> None:
        """Note the births (for events) and, with temporal context, the onset they make."""
        if not len(positions):
            return
        s = self.system
        names = s.alphabet.names
        if s.has_context:
            toks = [sound_token(names[int(c)], s.equivalents) for c in self.code[positions]]
            toks = [t for t in toks if t is not None]
            notes = [t for t in toks if t[0] != "rest"]
            if toks:
                self.onset_times.append(instant)
                self.onsets.append(tuple(notes) if notes else toks[:1])
        if not self.record_births:
            return
        new = (2 * positions.astype(np.int64), *(a[positions] for a in (self.birth, self.code, self.npar, self.P,
                                                                          self.death, self.age0)))
        if not len(self._open[0]):
            self._open = new
            return
        both = [np.concatenate([a, b]) for a, b in zip(self._open, new, strict=True)]
        merged = np.argsort(both[0], kind="stable")  # the open births keep their order among themselves
        self._open = tuple(a[merged] for a in both)

    # ---- sampling
    def ages(self) -> np.ndarray:
        """Every module's age at the current time (one array operation)."""
        return self.age0 + (self.now - self.birth)

    def word(self) -> TimedWord:
        """The word at the current time (as :meth:`TimedSystem.word_at` gives it from the axiom)."""
        mods = [self._module(r) for r in range(len(self.code))]
        return TimedWord(self.system, mods, self.now)

    def developed(self) -> np.ndarray:
        """The parameters interpretation sees (8.2.1, eq. 8.4): each module's lambda scaled by its g_s."""
        out = self.P.copy()
        if not self.system.development:
            return out
        ages = self.ages()
        uniform = len(self.code) and self.code.min() == self.code.max()
        for code, g in self.system.development.items():
            if uniform:  # one symbol throughout: whole columns, no indexing
                rows = slice(None) if int(self.code[0]) == code else np.arange(0)
            else:
                rows = np.flatnonzero(self.code == code)
            n = len(self.code) if isinstance(rows, slice) else len(rows)
            if not n:
                continue
            fn = self._dev_fns.get(code)
            if fn is None:
                fn = compile_vector([g.expr], (*g.params, g.age, g.terminal), self.system.settings_now(), "_g")
                if self.system.env.live is None:  # live inputs: the bound names' values now, compiled afresh
                    self._dev_fns[code] = fn
            arity = len(g.params)
            beta = self.system.terminal_age(code, arity)
            try:
                with np.errstate(all="ignore"):
                    scale = np.asarray(fn(*self.P[rows, :arity].T, ages[rows], beta)[0], dtype=float)
            except RUNTIME_ERRORS as exc:
                raise EvaluationError(_diag(self.system.model, f"{exc} in g_{g.symbol}", g.line, g.column)) from None
            out[rows, :arity] *= np.broadcast_to(scale, (n,))[:, None]
        return out

