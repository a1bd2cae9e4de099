"""When a predicate that depends on the clock (``age``, ``time``) changes value (thesis 9.6.1.2): its
comparisons' roots, exactly for straight lines in time, else located by sampling. A part of
:class:`~.world.CellWorld`."""

from __future__ import annotations

import heapq
import math

from lsys_studio.develop.cells.cell import Cell
from lsys_studio.develop.cells.compile import ETA, evaluation_error
from lsys_studio.develop.cells.ode import locate
from lsys_studio.lang.functions import RUNTIME_ERRORS

__all__ = ["ClockEvents"]

_HORIZON = 4.0  # how far ahead a non-linear clock predicate is searched before looking again


class ClockEvents:
    """The queue of instants at which cells must be updated; mixed into the world."""

    def _schedule(self, c: Cell, t0: float) -> None:
        """Push the next instant where one of the cell's clock predicates may change value. For a cell
        that is only updated at such instants an extra update changes nothing, so a comparison's
        root is enough; a cell that also acts at ticks gets the instant its predicate really flips."""
        v = self._versions.get(c.uid, 0) + 1
        self._versions[c.uid] = v
        best = math.inf
        exact = c.master.needs_ticks
        s, E, K, dt, birth = c.s, c.E, c.K, self.timestep, c.birth
        seen = set()
        for r in c.master.rules:
            if r.kind != "clock":
                continue
            C = ()
            if r.context is not None:
                C = c.pool.match(c, r.context) if c.pool is not None else None
                if C is None:
                    continue
            if exact or not all(cmp.affine for cmp in r.comparisons):
                ok, _C = self._holds(c, r, t0)
                when = self._flip(c, r, C, ok, t0)
            else:
                when = math.inf
                try:
                    for cmp in r.comparisons:
                        key = (id(cmp.g), id(C))
                        if key in seen:
                            continue
                        seen.add(key)
                        g0 = cmp.g(s, 0.0, birth, dt, E, C, None, K)
                        slope = cmp.g(s, 1.0, birth + 1.0, dt, E, C, None, K) - g0
                        if slope != 0 and math.isfinite(slope) and math.isfinite(g0):
                            root = birth - g0 / slope
                            if t0 < root < when:
                                when = root
                except RUNTIME_ERRORS as exc:
                    raise evaluation_error(self.program, f"a rule of '{c.master.display}'", r.line, r.column, exc,
                                           t0) from None
            if when < best:
                best = when
        if best < math.inf:
            self._seq += 1
            heapq.heappush(self._heap, (best, self._seq, c.uid, v, c))

    def _flip(self, c: Cell, r, C, base: bool, t0: float) -> float:
        """The first instant after t0 at which rule ``r``'s predicate differs from ``base``."""
        s, E, K, dt, birth = c.s, c.E, c.K, self.timestep, c.birth

        def truth(t: float) -> bool:
            return bool(r.pred(s, t - birth + ETA, t + ETA, dt, E, C, None, K))

        try:
            if all(cmp.affine for cmp in r.comparisons):
                roots = []
                for cmp in r.comparisons:
                    g0 = cmp.g(s, 0.0, birth, dt, E, C, None, K)
                    slope = cmp.g(s, 1.0, birth + 1.0, dt, E, C, None, K) - g0
                    if slope != 0 and math.isfinite(slope) and math.isfinite(g0):
                        when = birth - g0 / slope
                        if when > t0:
                            roots.append(when)
                for when in sorted(roots):
                    if truth(when) != base:
                        return when
                return math.inf
            found = locate(truth, t0, t0 + _HORIZON, self.resolution, base=base)
        except RUNTIME_ERRORS as exc:
            raise evaluation_error(self.program, f"a rule of '{c.master.display}'", r.line, r.column, exc,
                                   t0) from None
        return found if found is not None else t0 + _HORIZON

    def _next_clock(self) -> float:
        h = self._heap
        while h:
            t, _seq, uid, v, _c = h[0]
            if self._versions.get(uid) == v:
                return t
            heapq.heappop(h)
        return math.inf
