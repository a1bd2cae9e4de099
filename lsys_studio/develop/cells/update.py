"""The update algorithm of Figure 9-15 (thesis 9.6.1.3): rules in order, state calculations going on,
the first action ending the cell's turn, and the pool changes of one update applied together.
A part of :class:`~.world.CellWorld`."""

from __future__ import annotations

from lsys_studio.develop.cells.cell import Cell, Status
from lsys_studio.develop.cells.compile import ETA, evaluation_error
from lsys_studio.develop.cells.pools import ME, GridPool, Pool, PoolError
from lsys_studio.errors import Diagnostic, EvaluationError
from lsys_studio.lang.functions import RUNTIME_ERRORS

__all__ = ["Updates"]


class Updates:
    """Figure 9-15 for each cell due, and the buffered pool changes; mixed into the world."""

    def _dry_run(self, c: Cell, t: float) -> bool:
        """At birth: which ``rate`` rules hold (so integration starts at birth), and whether some rule
        already holds (then the cell's first update is the next tick)."""
        m = c.master
        rates, fires = [], False
        for r in m.rules:
            if r.kind == "false":
                continue
            ok, C = self._holds(c, r, t)
            if not ok:
                continue
            rates.extend((e, C) for e in r.rates)
            if r.assigns or r.successor is not None:
                fires = True
            if r.successor is not None:
                break
        self._set_rates(c, rates)
        return fires

    def _holds(self, c: Cell, r, t: float, s=None) -> tuple[bool, tuple | None]:
        """Whether rule ``r`` holds for ``c`` at ``t`` (clock and rate predicates in their right limit),
        and the matched context (None when the context does not hold)."""
        C = ()
        if r.context is not None:
            if c.pool is None:
                return False, None
            try:
                C = c.pool.match(c, r.context)
            except PoolError as exc:
                raise EvaluationError(Diagnostic(str(exc), self.program.name, max(1, r.line), max(1, r.column))) \
                    from None
            if C is None:
                return False, None
        s = c.s if s is None else s
        age = t - c.birth
        try:
            if r.kind in ("clock", "ode"):
                ok = r.pred(s, age + ETA, t + ETA, self.timestep, c.E, C, None, c.K)
            else:
                ok = r.pred(s, age, t, self.timestep, c.E, C, None, c.K)
        except RUNTIME_ERRORS as exc:
            raise evaluation_error(self.program, f"a rule of '{c.master.display}'", r.line, r.column, exc,
                                   t) from None
        return bool(ok), C

    def _set_rates(self, c: Cell, rates: list) -> None:
        if rates or c.rates:
            if [(id(e), C) for e, C in rates] != [(id(e), C) for e, C in c.rates]:
                self._ode_dirty = True
        c.rates = rates

    def _run(self, c: Cell, t: float):
        """Figure 9-15 for one cell: rules in order; state calculations go on; the first action ends
        the turn. Returns (new state or None, the action (rule, context, state) or None)."""
        m = c.master
        s = own = c.s
        age = t - c.birth
        dt, E, K = self.timestep, c.E, c.K
        rates, action = [], None
        self.updates += 1
        for r in m.rules:
            if r.kind == "false":
                continue
            ok, C = self._holds(c, r, t, own)
            if not ok:
                continue
            if r.assigns:
                if own is s:
                    own = list(s)
                try:
                    for slots, fn, vec in r.assigns:
                        v = fn(own, age, t, dt, E, C, None, K)
                        if vec:
                            own[slots[0]], own[slots[1]], own[slots[2]] = v
                        else:
                            own[slots[0]] = v
                except RUNTIME_ERRORS as exc:
                    raise evaluation_error(self.program, f"a state calculation of '{m.display}'", r.line,
                                           r.column, exc, t) from None
            rates.extend((e, C) for e in r.rates)
            if r.successor is not None:
                action = (r, C, own)
                break
        self._set_rates(c, rates)
        return (own if own is not s else None), action

    def _expand(self, c: Cell, action, t: float, born: list[Cell]) -> list:
        r, C, own = action
        grid = isinstance(c.pool, GridPool)
        out = []
        for succ in r.successor:
            if succ.kind == "me":
                out.append((ME, succ.dx, succ.dy) if grid else ME)
                continue
            if grid and succ.master.is_command and succ.master.name in "[]()":
                continue
            args = self._args(succ, c, own, t - c.birth, t, C, "an action of")
            new = self._new_cell(succ.master, args, c.parent, t, born)
            if new.master.is_system:
                self._check_cycle(new, c, r)
            out.append((new, succ.dx, succ.dy) if grid else new)
        return out

    def _check_cycle(self, new: Cell, actor: Cell, r) -> None:
        p = actor.parent
        while p is not None:
            if p.master is new.master:
                raise EvaluationError(Diagnostic(
                    f"'{actor.master.display}' would put system '{new.master.display}' inside itself (the cell "
                    f"hierarchy is a tree, thesis 9.2.1)", self.program.name, max(1, r.line), max(1, r.column)))
            p = p.parent

    def _update(self, cells: list[Cell], t: float) -> None:
        """One parallel update at ``t`` of ``cells`` (sorted by age of creation): buffered changes."""
        states, changes = [], {}
        born: list[Cell] = []
        touched: dict[int, Pool] = {}
        for c in cells:
            if c.status != Status.ALIVE or c.pool is None or c.pool.frozen:
                continue
            new, action = self._run(c, t)
            if new is not None:
                states.append((c, new))
                touched[id(c.pool)] = c.pool
            if action is not None:
                exp = self._expand(c, action, t, born)
                changes.setdefault(id(c.pool), (c.pool, {}))[1][c] = exp
                if not (len(exp) == 1 and (exp[0] is ME or (isinstance(exp[0], tuple) and exp[0][0] is ME))):
                    touched[id(c.pool)] = c.pool
        for c, new in states:
            c.s[:] = new
        died: list[Cell] = []
        for pool, ch in changes.values():
            size = pool.size_after(ch)
            if size > pool.limit or self._ncells > self.max_cells:
                self._over_limit(pool, size, t, world=size <= pool.limit)
                for exp in ch.values():
                    for x in exp:
                        cell = x[0] if isinstance(x, tuple) else x
                        if cell is not ME:
                            cell.set_status(Status.DEAD)
                            self._ncells -= 1
                            self._census[id(cell.master)] -= 1
                continue
            new_cells, gone = pool.apply(ch)
            for b in new_cells:
                b.pool = pool
            for g in gone:
                self._kill(g, t, died)
        accepted = [b for b in born if b.status == Status.ALIVE]
        self._arrived(accepted, t)
        for d in died:
            for it in self.interpreters:
                it.died(d, t)
        if self.observers:
            for b in accepted:
                self._notify("born", b)
            for d in died:
                self._notify("died", d)
        for pool in touched.values():
            for c in pool:
                if c.master.has_context and c.status == Status.ALIVE:
                    self._due[c.uid] = c
        for c in cells:
            if c.status == Status.ALIVE:
                self._schedule(c, t)

    def _over_limit(self, pool: Pool, size: int, t: float, world: bool = False) -> None:
        """Stop a pool that would outgrow its limit (or the world's, ``world``), with one warning."""
        pool.frozen = True
        owner = pool.owner.master
        which = f"the world's {self.max_cells} cells" if world else f"its limit of {pool.limit} cells"
        self.warn(("limit", owner.path),
                  f"the pool of system '{owner.display}' would grow to {size} cells, over {which}, at "
                  f"{t:.6g} beats: its development stops there (set 'pool limit(N);' to change the limit)",
                  owner.defn.line, owner.defn.column, len(owner.name))
        for c in pool:
            self._ticking.pop(c.uid, None)
            self._due.pop(c.uid, None)
            self._versions.pop(c.uid, None)
            if c.rates:
                c.rates = []
                self._ode_dirty = True
