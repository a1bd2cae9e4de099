"""Birth and death of cells (thesis 9.2.2): state at birth, systems filling their pools from their
axioms, death taking a system's contents with it. A part of :class:`~.world.CellWorld`."""

from __future__ import annotations

import math

from lsys_studio.develop.cells.cell import Cell, Status
from lsys_studio.develop.cells.compile import Master, evaluation_error
from lsys_studio.develop.cells.pools import GridPool, PoolError, make_pool
from lsys_studio.develop.cells.vector import VectorGrid, vectorisable
from lsys_studio.errors import Diagnostic, EvaluationError, GrowthLimitError
from lsys_studio.lang.functions import RUNTIME_ERRORS

__all__ = ["Lifecycle"]


class Lifecycle:
    """How cells are born (state, pools, axioms) and die; mixed into the world."""

    def _new_cell(self, master, args, parent: Cell | None, t: float, born: list[Cell]) -> Cell:
        c = Cell(master, self._next_uid(), parent)
        if self.history:
            c.history = [Status.DORMANT]
        c.set_status(Status.BIRTH)
        c.birth = t
        if master.is_command:
            c.s = list(args or ())
        else:
            self._init_state(c, master, args or (), parent, t)
        c.set_status(Status.ALIVE)
        self._ncells += 1
        self._census[id(master)] = self._census.get(id(master), 0) + 1
        born.append(c)
        return c

    def _init_state(self, c: Cell, m: Master, args: tuple, parent: Cell | None, t: float) -> None:
        s = list(m.blank)
        fp = m.flat_params
        n = min(len(args), len(fp))
        for k in range(n):
            slot, integer = fp[k]
            v = args[k]
            s[slot] = float(int(v)) if integer else v
        flat = args[:n]
        c.s = s
        if m.is_system:
            chain = dict(parent.chain) if parent is not None else {}
            chain[m.path] = s
            c.chain = chain
        else:
            chain = parent.chain
        try:
            c.E = tuple(chain[p] for p in m.outer)
        except KeyError:
            missing = next(p for p in m.outer if p not in chain)
            raise EvaluationError(Diagnostic(
                f"'{m.display}' cannot live in '{parent.master.display}': it reads the state of system "
                f"'{'::'.join(missing[1:])}', which does not contain it", self.program.name,
                max(1, m.defn.line), max(1, m.defn.column))) from None
        c.K = (m.key, *(float(v) for v in flat if not isinstance(v, str)))
        try:
            m.init(s, 0.0, t, self.timestep, c.E, (), None, c.K)
        except RUNTIME_ERRORS as exc:
            raise evaluation_error(self.program, f"the birth of '{m.display}'", m.defn.line, m.defn.column, exc,
                                   t) from None
        if m.is_system:
            self._make_pool(c, m, parent, t, [])

    def _make_pool(self, c: Cell, m: Master, parent: Cell | None, t: float, _born) -> None:
        spec = m.pool
        dt = self.timestep
        try:
            if m.limit_fn is not None:
                limit = int(m.limit_fn(c.s, 0.0, t, dt, c.E, (), None, c.K))
            else:
                limit = parent.sub.limit if parent is not None and parent.sub is not None else self.pool_limit
            args = tuple(f(c.s, 0.0, t, dt, c.E, (), None, c.K) for f in m.pool_fns)
        except RUNTIME_ERRORS as exc:
            raise evaluation_error(self.program, f"the pool of '{m.display}'", m.defn.line, m.defn.column, exc,
                                   t) from None
        if limit < 0:
            raise EvaluationError(self._pool_diag(m, f"the pool limit of system '{m.display}' must be 0 cells or "
                                                     f"more, not {limit}"))
        if spec is not None and spec.kind == "grid":
            self._check_grid(m, args, limit)
        try:
            if spec is None:
                pool = make_pool("list", c, limit)
            else:
                pool = make_pool(spec.kind, c, limit, args, spec.wrap, spec.neighbourhood)
        except (PoolError, ValueError, OverflowError) as exc:
            raise EvaluationError(self._pool_diag(m, f"{exc} (pool of system '{m.display}')")) from None
        c.sub = pool

    def _pool_diag(self, m: Master, message: str) -> Diagnostic:
        """A problem with system ``m``'s pool, placed at its ``pool`` statement (or the system)."""
        spec = m.pool
        line, column = (spec.line, spec.column) if spec is not None else (m.defn.line, m.defn.column)
        lines = self.program.source_text.splitlines()
        return Diagnostic(message, self.program.name, max(1, line), max(1, column),
                          lines[line - 1] if 0 < line <= len(lines) else "")

    def _check_grid(self, m: Master, args: tuple, limit: int) -> None:
        """A grid may have no more sites than its pool, or the world, may hold cells (its axiom fills every
        site), so a huge grid is a growth-limit error before anything is allocated."""
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in args):
            return  # make_pool says what is wrong with the size
        w, h = (int(v) for v in args)
        if w < 1 or h < 1 or w * h <= min(limit, self.max_cells):
            return
        which = f"its limit of {limit} cells" if limit <= self.max_cells else f"the world's {self.max_cells} cells"
        raise GrowthLimitError(self._pool_diag(
            m, f"the grid pool of system '{m.display}' would have {w} x {h} = {w * h:,} sites, more than {which} "
               f"(set 'pool limit(N);' to change the limit)"))

    def _fill_axiom(self, c: Cell, t: float, born: list[Cell]) -> None:
        """Instantiate a system's axiom into its pool (a grid repeats the axiom until it is full)."""
        m, pool = c.master, c.sub
        items = list(m.axiom)
        if isinstance(pool, GridPool):
            items = [s for s in items if s.master is None or not s.master.is_command or s.master.name not in "[]()"]
            want = pool.width * pool.height
            if items and len(items) < want:
                items = [items[k % len(items)] for k in range(want)]
        room = self.max_cells - self._ncells
        if len(items) > pool.limit or len(items) > room:
            self._over_limit(pool, len(items), t, world=len(items) <= pool.limit)
            items = items[:max(0, min(pool.limit, room))]
        cells = []
        for s in items:
            args = self._args(s, c, c.s, 0.0, t, (), "the axiom of")
            master = s.master
            if master.is_system:
                p = c
                while p is not None:
                    if p.master is master:
                        raise EvaluationError(Diagnostic(
                            f"the axiom of '{m.display}' puts system '{master.display}' inside itself (the cell "
                            f"hierarchy is a tree, thesis 9.2.1)", self.program.name, max(1, s.line),
                            max(1, s.column)))
                    p = p.parent
            cells.append(self._new_cell(master, args, c, t, born))
        pool.fill(cells)
        for cell in cells:
            cell.pool = pool

    def _args(self, succ, owner: Cell, s, age, t, C, what: str):
        if succ.args is None:
            return None
        try:
            return succ.args(s, age, t, self.timestep, owner.E, C, None, owner.K)
        except RUNTIME_ERRORS as exc:
            raise evaluation_error(self.program, f"{what} '{owner.master.display}'", succ.line, succ.column,
                                   exc, t) from None

    def _kill(self, c: Cell, t: float, died: list[Cell]) -> None:
        if c.status == Status.DEAD:
            return
        if c.sub is not None:
            for child in list(c.sub):
                self._kill(child, t, died)
        c.set_status(Status.DEAD)
        c.death = t
        self._ncells -= 1
        self._census[id(c.master)] -= 1
        self._ticking.pop(c.uid, None)
        self._due.pop(c.uid, None)
        self._versions.pop(c.uid, None)
        if c.rates:
            self._ode_dirty = True
        died.append(c)

    def _arrived(self, born: list[Cell], t: float) -> None:
        """New cells: fill systems' pools, register rates, schedule their events, tell interpreters."""
        k = 0
        while k < len(born):  # systems fill their pools; their axioms may hold systems too
            c = born[k]
            if c.sub is not None and len(c.sub) == 0 and c.master.axiom:
                self._fill_axiom(c, t, born)
            k += 1
        for c in born:
            m = c.master
            for it in self.interpreters:
                it.born(c, t)
            if m.is_command or m.is_system:
                continue
            if m.needs_ticks:
                self._ticking[c.uid] = c
            if self._dry_run(c, t):
                self._due[c.uid] = c
            self._schedule(c, t)
        if self.vectorise:
            for c in born:
                if isinstance(c.sub, GridPool) and c.sub.count:
                    self._try_vector(c.sub)

    def _try_vector(self, pool: GridPool) -> None:
        """Run a grid pool as arrays when all its sites hold cells of one qualifying module."""
        first = pool.sites[0]
        if first is None or first.master.is_command or pool.count != len(pool.sites):
            return
        m = first.master
        if any(c.master is not m for c in pool.sites) or not vectorisable(m):
            return
        outer = {}
        for k, path in enumerate(m.outer):
            om = self.compiled.masters[path]
            for name, i in om.slots.items():
                outer[name] = f"E[{k}][{i}]"
        for c in pool.sites:
            c.rates = []
            self._due.pop(c.uid, None)
            self._versions.pop(c.uid, None)
        pool.vector = VectorGrid(pool, m, outer)
        self._vectors.append(pool.vector)
        self._ode_dirty = True
