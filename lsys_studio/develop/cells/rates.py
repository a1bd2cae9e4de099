"""The ``rate`` equations of the whole world solved together (thesis 9.2.3.3, 9.6.1.2), the instants
where a predicate on their solution flips, and readings between updates. A part of
:class:`~.world.CellWorld`."""

from __future__ import annotations

import math
from contextlib import contextmanager

import numpy as np

from lsys_studio.develop.cells.cell import Cell
from lsys_studio.develop.cells.compile import ETA, evaluation_error
from lsys_studio.develop.cells.ode import OdeError, Segment, integrate, locate
from lsys_studio.lang.functions import RUNTIME_ERRORS

__all__ = ["Rates"]

_SEGMENT = 1.0  # the rate equations are solved in pieces of at most this many beats (on a fixed grid)


class Rates:
    """Assembling, solving and reading the world's rate equations; mixed into the world."""

    #: a segment that starts where the last one ended, with nothing changed between, takes its f(t0, y0)
    #: from that segment's last stage (the same numbers; off: evaluated again, for comparisons)
    reuse_derivative = True

    def _ode_system(self):
        if not self._ode_dirty:
            return self._ode
        self._ode_dirty = False
        self._segment = None
        groups, layout = [], []
        cells = sorted((c for c in self._walk_cells() if c.rates and c.alive), key=lambda c: c.uid)
        for c in cells:
            last: dict = {}
            for e, C in c.rates:
                for slot in e[0]:
                    last[slot] = (e, C)
            entries = []
            seen = set()
            for e, C in last.values():
                if id(e) in seen:
                    continue
                seen.add(id(e))
                entries.append((e, C))
            entries.sort(key=lambda ec: ec[0][3])  # rates that read other rates come last
            index = {}
            for e, _C in entries:
                for slot in e[0]:
                    if slot not in index:
                        index[slot] = len(layout)
                        layout.append((c.s, slot))
                    if e[1] == 2:
                        d = c.master.order2[slot]
                        if d not in index:
                            index[d] = len(layout)
                            layout.append((c.s, d))
            groups.append((c, entries, index))
        watch = [c for c in self._walk_cells() if c.alive and c.pool is not None and not c.pool.frozen
                 and any(r.kind == "ode" for r in c.master.rules)]
        self._vectors = [v for v in self._vectors if v.pool.owner.alive]
        vectors = [v for v in self._vectors if not v.pool.frozen]
        self._ode = (groups, layout, watch, vectors) if layout or watch or vectors else None
        return self._ode

    def _y0(self) -> np.ndarray:
        groups, layout, _watch, vectors = self._ode
        if not layout and len(vectors) == 1:
            return vectors[0].y()  # a fresh array already
        parts = [np.array([lst[i] for lst, i in layout], dtype=float)]
        parts.extend(v.y() for v in vectors)
        return np.concatenate(parts)

    def _put(self, y: np.ndarray) -> None:
        """Write a solution vector back into the cells' state (and the arrays of vectorised pools)."""
        _groups, layout, _watch, vectors = self._ode
        n = len(layout)
        for (lst, i), v in zip(layout, y[:n].tolist(), strict=True):
            lst[i] = v
        for vec in vectors:
            vec.set_y(y[n:n + vec.size])
            n += vec.size

    def _rhs(self, groups, layout, vectors):
        dt = self.timestep
        n = len(layout)

        def f(t: float, y: np.ndarray) -> np.ndarray:
            if vectors:
                parts, k = [], n
                for vec in vectors:
                    parts.append(vec.rhs(t, y[k:k + vec.size], dt))
                    k += vec.size
                if not n:
                    return parts[0] if len(parts) == 1 else np.concatenate(parts)
            for (lst, i), v in zip(layout, y[:n].tolist(), strict=True):
                lst[i] = v
            out = np.zeros(n)
            for c, entries, index in groups:
                s, E, K = c.s, c.E, c.K
                age = t - c.birth
                D = [0.0] * len(s)
                for (slots, order, fn, _uses_d, vec), C in entries:
                    v = fn(s, age, t, dt, E, C, D, K)
                    vals = v if vec else (v,)
                    for slot, val in zip(slots, vals, strict=True):
                        if order == 1:
                            out[index[slot]] = val
                            D[slot] = val
                        else:
                            d = c.master.order2[slot]
                            out[index[slot]] = s[d]
                            out[index[d]] = val
                            D[slot] = s[d]
            return np.concatenate([out, *parts]) if vectors else out

        if vectors and not n and len(vectors) == 1:  # one grid: its derivatives written where they go
            vector = vectors[0]

            def into(t: float, y: np.ndarray, out: np.ndarray) -> None:
                vector.rhs(t, y, dt, out)

            f.into = into
        return f

    def _solve(self, t0: float, t1: float):
        ode = self._ode_system()
        if ode is None:
            return None
        groups, layout, watch, vectors = ode
        seg = self._segment
        if seg is None or seg.t0 != t0 or seg.t1 != t1:
            y0 = self._y0()
            f0 = None
            last = self._fsal  # (t1, y1, f(t1, y1), the system, updates) of the segment before
            if self.reuse_derivative and last is not None and last[0] == t0 and last[3] is ode and last[4] == self.updates and \
                    np.array_equal(last[1], y0):
                f0 = last[2]  # nothing changed since: f(t0, y0) is the one computed at its end
            try:
                seg = integrate(self._rhs(groups, layout, vectors), t0, y0, t1, rtol=self.rtol, atol=self.atol,
                                h=self._h, f0=f0)
            except (OdeError, *RUNTIME_ERRORS) as exc:
                m = groups[0][0].master if groups else (vectors[0].master if vectors else None)
                line, col = (m.defn.line, m.defn.column) if m is not None else (1, 1)
                what = f"the rate equations of '{m.display}'" if m is not None else "the rate equations"
                raise evaluation_error(self.program, what, line, col, exc, t0) from None
            self._segment = seg
        return seg

    def _ode_event(self, seg: Segment, t0: float, t1: float) -> tuple[float, list[Cell]] | None:
        watch = self._ode[2]
        if not watch:
            return None
        base = {}
        self._put(seg(t0))
        for c in watch:
            for r in c.master.rules:
                if r.kind == "ode":
                    ok, C = self._holds(c, r, t0)
                    base[(c.uid, r.index)] = ok

        def changed(t: float) -> list[Cell]:
            self._put(seg(t))
            out = []
            for c in watch:
                for r in c.master.rules:
                    if r.kind == "ode":
                        ok, _C = self._holds(c, r, t - ETA)
                        if ok != base[(c.uid, r.index)]:
                            out.append(c)
                            break
            return out

        when = locate(lambda t: bool(changed(t)), t0, t1, self.resolution, base=False)
        if when is None:
            self._put(seg(t0))
            return None
        cells = changed(when)
        return when, cells

    def _controls(self, t0: float, t1: float) -> None:
        """Controller samples strictly between two updates, on the fixed ``control`` grid."""
        if not self.interpreters:
            return
        masters = self.compiled.masters.values()
        if not any(m.continuous_geom and m.music_geom and self._census.get(id(m)) for m in masters):
            return
        step = self.program.setting("control")
        k = math.floor(t0 / step) + 1
        seg = self._segment if self._ode is not None else None
        while k * step < t1:
            t = k * step
            if seg is not None and seg.t0 <= t <= seg.t1:
                self._put(seg(t))
            for it in self.interpreters:
                it.frame(self, t, False)
            k += 1
        if seg is not None:
            self._put(seg(t0))

    @contextmanager
    def observe(self, t: float):
        """Inside this block the cells' ``rate`` variables hold their values at ``t`` (developing up to
        ``t`` first), not at the last update; afterwards they are put back."""
        self.develop(t)
        seg = self._segment if self._ode is not None else None
        if seg is None or not seg.t0 <= t <= seg.t1:
            yield self
            return
        self._put(seg(t))
        try:
            yield self
        finally:
            self._put(seg(seg.t0))
