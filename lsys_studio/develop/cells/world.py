"""The world (thesis 9.2.1, 9.6.1): a root system whose age is the development time, and the update
algorithm of Figure 9-15 run at ticks and at located events.

Updates happen at ticks (every ``timestep`` beats, for cells whose rules must be re-read each step:
state calculations ``x = ...``, cells that create beside themselves, predicates with ``==`` on a
changing value) and at the instants where a predicate that changes with the clock or with the
``rate`` equations changes value (computed exactly, or located on the solution), so that what
happens does not depend on the tick size. At an update every cell reads the state and pool as they
were before it (the changes are buffered and applied together, 9.6.1.3). A pool that would outgrow
its limit (9.6.1.7) stops developing with one warning.
"""

from __future__ import annotations

import copy
import heapq
import math
import random
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from ...errors import Diagnostic, EvaluationError, UsageError
from ...lang.cell_model import CellProgram
from ...lang.functions import Env, FunctionError
from .cell import Cell, Status
from .compile import ETA, CompiledProgram, Master, compile_program, evaluation_error
from .ode import OdeError, Segment, integrate, locate
from .pools import ME, GridPool, Pool, PoolError, make_pool
from .vector import VectorGrid, vectorisable

__all__ = ["CellWorld", "DEFAULT_POOL_LIMIT", "DEFAULT_MAX_CELLS", "Interpreter"]

DEFAULT_POOL_LIMIT = 100_000
DEFAULT_MAX_CELLS = 400_000
_SEGMENT = 1.0  # the rate equations are solved in pieces of at most this many beats (on a fixed grid)
_HORIZON = 4.0  # how far ahead a non-linear clock predicate is searched before looking again
_ERRORS = (ArithmeticError, ValueError, FunctionError, TypeError, IndexError)


class Interpreter:
    """What the world tells an interpreter (the music player, the turtle): override what you need."""

    def start(self, world: CellWorld) -> None: ...

    def born(self, cell: Cell, t: float) -> None: ...

    def died(self, cell: Cell, t: float) -> None: ...

    def frame(self, world: CellWorld, t: float, full: bool) -> None:
        """The cells' interpretation at ``t`` (``full``: after an update; else a controller sample)."""

    def take(self, t: float) -> list:
        """Finished events that start before ``t``."""
        return []

    def finish(self, t: float) -> None: ...

    def has_open(self, t: float) -> bool:
        """Whether something started before ``t`` is still open (a note waiting for its cell's death)."""
        return False

    def split(self, t: float) -> None:
        """End what is open at ``t`` and go on with it from ``t`` (a note longer than development looks
        ahead becomes two, the second starting where the first ends)."""

    def snapshot(self): return None

    def restore(self, snap) -> None: ...


class CellWorld:
    """A running ``.cell`` program: develop it with :meth:`develop` (or, as a Development, :meth:`advance`).

    ``seed`` (default: the program's), ``timestep`` beats per tick (default: the program's ``set
    timestep``, else 1/16), ``pool_limit`` (the root's pool-size limit, inherited by systems that set
    none), ``max_cells`` (the whole world's), ``vectorise`` (run homogeneous grid pools with numpy),
    ``interpreters`` (see :class:`Interpreter`), ``beats`` (where the piece ends), ``history`` (each
    cell keeps the list of its statuses).
    """

    def __init__(self, program: CellProgram, *, seed: int | None = None, timestep: float | None = None,
                 pool_limit: int = DEFAULT_POOL_LIMIT, max_cells: int = DEFAULT_MAX_CELLS, rtol: float = 1e-9,
                 atol: float = 1e-12, vectorise: bool = True, interpreters=(), beats: float | None = None,
                 resolution: float | None = None, history: bool = False):
        self.program = program
        self.timestep = float(timestep if timestep is not None else program.setting("timestep"))
        if not (math.isfinite(self.timestep) and self.timestep > 0):
            raise UsageError(f"the time step must be a positive number of beats, not {timestep}")
        self.resolution = float(resolution if resolution is not None else program.setting("resolution"))
        self.seed = int(seed if seed is not None else program.setting("seed"))
        self.pool_limit, self.max_cells = int(pool_limit), int(max_cells)
        self.rtol, self.atol = rtol, atol
        self.vectorise = vectorise
        self.history = history  # cells remember their statuses (for the tree editor and tests)
        limit = beats if beats is not None else (program.setting("beats") or None)
        if limit is not None and not (math.isfinite(limit) and limit > 0):
            raise UsageError(f"the length must be a positive number of beats, not {limit}")
        self.limit_beats = limit
        self.env = Env(rng=random.Random(self.seed), folder=program.folder, seed=self.seed)
        self.compiled: CompiledProgram = compile_program(program, self.env)
        self.interpreters = list(interpreters)
        self.observers: list = []
        self._probe: float | None | bool = False
        self.reset()

    @classmethod
    def from_model(cls, model: CellProgram, *, seed: int | None = None, music: bool = True, **options) -> CellWorld:
        """A world for ``model`` with the music interpreter attached (``music=False``: development only)."""
        options.pop("steps", None)
        options.pop("interpret", None)
        size_limit = options.pop("size_limit", None)
        if size_limit is not None:
            options["pool_limit"] = size_limit
        world = cls(model, seed=seed, **options)
        if music:
            from ...interpret.cell_music import CellMusic

            world.interpreters.append(CellMusic(model))
            world.reset()
        return world

    # ------------------------------------------------------------------ lifecycle
    def reset(self) -> None:
        """Back to time 0: the root system is born with the top system as its axiom."""
        self.env.rng.seed(self.seed)
        self.now = 0.0
        self._asked = 0.0
        self._tick = 0
        self._uid = 0
        self._heap: list = []
        self._seq = 0
        self._versions: dict[int, int] = {}
        self._ticking: dict[int, Cell] = {}
        self._due: dict[int, Cell] = {}
        self._ncells = 0
        self.warnings: list[Diagnostic] = list(self.program.warnings)
        self._warned: dict[tuple, int] = {}
        self._ode_dirty = True
        self._ode = None
        self._segment: Segment | None = None
        self._h: float | None = None
        self._inert = False
        self._finished = False
        self._burst = 0
        self._last: list[Cell] = []
        self._vectors: list[VectorGrid] = []
        self._census: dict[int, int] = {}  # id(master) -> living cells (for quick questions)
        self.updates = 0  # cell updates performed (for benchmarks)
        for it in self.interpreters:
            it.start(self)
        born: list[Cell] = []
        c = self.compiled
        self.root = self._new_cell(c.root, (), None, 0.0, born)
        top = self._new_cell(c.top, (), self.root, 0.0, born)
        self.root.sub.fill([top])
        top.pool = self.root.sub
        self._arrived(born, 0.0)
        self._frame(0.0)

    def _next_uid(self) -> int:
        self._uid += 1
        return self._uid

    def warn(self, key: tuple, message: str, line: int = 0, column: int = 0, length: int = 1) -> None:
        """One warning per ``key`` (repeats are counted, not repeated)."""
        if key in self._warned:
            self._warned[key] += 1
            return
        self._warned[key] = 1
        lines = self.program.source_text.splitlines()
        src = lines[line - 1] if 0 < line <= len(lines) else ""
        self.warnings.append(Diagnostic(message, self.program.name, max(1, line), max(1, column), src, length,
                                        "warning"))
        for o in self.observers:
            o.notify("warning", self.warnings[-1])

    # ------------------------------------------------------------------ birth and death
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
        except _ERRORS as exc:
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
        except _ERRORS as exc:
            raise evaluation_error(self.program, f"the pool of '{m.display}'", m.defn.line, m.defn.column, exc,
                                   t) from None
        try:
            if spec is None:
                pool = make_pool("list", c, limit)
            else:
                pool = make_pool(spec.kind, c, limit, args, spec.wrap, spec.neighbourhood)
        except (PoolError, ValueError, OverflowError) as exc:
            raise EvaluationError(Diagnostic(f"{exc} (pool of system '{m.display}')", self.program.name,
                                             max(1, spec.line), max(1, spec.column))) from None
        c.sub = pool

    def _fill_axiom(self, c: Cell, t: float, born: list[Cell]) -> None:
        """Instantiate a system's axiom into its pool (a grid repeats the axiom until it is full)."""
        m, pool = c.master, c.sub
        items = list(m.axiom)
        if isinstance(pool, GridPool):
            items = [s for s in items if s.master is None or not s.master.is_command or s.master.name not in "[]()"]
            want = pool.width * pool.height
            if items and len(items) < want:
                items = [items[k % len(items)] for k in range(want)]
        if len(items) > pool.limit:
            self._over_limit(pool, len(items), t)
            items = items[:pool.limit]
        cells = []
        for s in items:
            args = self._args(s, c, c.s, 0.0, t, (), "the axiom of")
            master = s.master
            cells.append(self._new_cell(master, args, c, t, born))
        pool.fill(cells)
        for cell in cells:
            cell.pool = pool

    def _args(self, succ, owner: Cell, s, age, t, C, what: str):
        if succ.args is None:
            return None
        try:
            return succ.args(s, age, t, self.timestep, owner.E, C, None, owner.K)
        except _ERRORS as exc:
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

    # ------------------------------------------------------------------ rules (Figure 9-15)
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
        except _ERRORS as exc:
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
                except _ERRORS as exc:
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
                self._over_limit(pool, size, t)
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
        for pool in touched.values():
            for c in pool:
                if c.master.has_context and c.status == Status.ALIVE:
                    self._due[c.uid] = c
        for c in cells:
            if c.status == Status.ALIVE:
                self._schedule(c, t)

    def _over_limit(self, pool: Pool, size: int, t: float) -> None:
        pool.frozen = True
        owner = pool.owner.master
        which = f"the world's {self.max_cells} cells" if self._ncells > self.max_cells else \
            f"its limit of {pool.limit} cells"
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

    # ------------------------------------------------------------------ events of the clock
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
                except _ERRORS as exc:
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
        except _ERRORS as exc:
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

    # ------------------------------------------------------------------ rate equations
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
                    return np.concatenate(parts)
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

        return f

    def _solve(self, t0: float, t1: float):
        ode = self._ode_system()
        if ode is None:
            return None
        groups, layout, watch, vectors = ode
        seg = self._segment
        if seg is None or seg.t0 != t0 or seg.t1 != t1:
            y0 = self._y0()
            try:
                seg = integrate(self._rhs(groups, layout, vectors), t0, y0, t1, rtol=self.rtol, atol=self.atol,
                                h=self._h)
            except (OdeError, *_ERRORS) as exc:
                c = groups[0][0] if groups else None
                line, col = (c.master.defn.line, c.master.defn.column) if c is not None else (1, 1)
                raise evaluation_error(self.program, "the rate equations", line, col, exc, t0) from None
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

    # ------------------------------------------------------------------ time
    def develop(self, t_beats: float) -> None:
        """Develop up to (not including) ``t_beats``: every update before it is done."""
        dt = self.timestep
        while True:
            t0 = self.now
            next_tick = (self._tick + 1) * dt if (self._ticking or self._due) else math.inf
            t1 = min(next_tick, self._next_clock())
            ode = self._ode_system()
            if ode is not None:
                t1 = min(t1, (math.floor(t0 / _SEGMENT) + 1) * _SEGMENT)
            if t1 == math.inf:
                self._inert = True
                self._controls(t0, t_beats)
                return
            self._inert = False
            event_cells: list[Cell] = []
            seg = None
            if ode is not None:
                seg = self._solve(t0, t1)
                found = self._ode_event(seg, t0, t1)
                if found is not None and found[0] < t1:
                    t1, event_cells = found
                elif found is not None:
                    event_cells = found[1]
            if t1 >= t_beats:
                self._controls(t0, t_beats)
                if seg is not None:
                    self._put(seg(t0))
                return
            self._controls(t0, t1)
            if seg is not None:
                self._put(seg(t1))
                self._h = seg.last_h
                self._segment = None
            self._burst = self._burst + 1 if t1 - t0 < _INSTANT else 0
            if self._burst > _MAX_BURST:
                self._zero_time(t1)
            self.now = t1
            due: dict[int, Cell] = {}
            if t1 == next_tick:
                self._tick += 1
                due.update(self._ticking)
                due.update(self._due)
                self._due = {}
            while self._heap and self._heap[0][0] == t1:
                _t, _s, uid, v, c = heapq.heappop(self._heap)
                if self._versions.get(uid) == v:
                    due[uid] = c
            for c in event_cells:
                due[c.uid] = c
            if due:
                self._last = [due[k] for k in sorted(due)]
                self._update(self._last, t1)
                self._frame(t1)

    def _zero_time(self, t: float) -> None:
        """Updates that follow each other without time passing: a rule switching back and forth."""
        c = self._last[0] if self._last else None
        line, col, what = 1, 1, "the rules"
        if c is not None:
            line, col, what = c.master.defn.line, c.master.defn.column, f"the rules of '{c.master.display}'"
        raise EvaluationError(Diagnostic(
            f"{what} change back and forth without time passing (more than {_MAX_BURST} updates within "
            f"{_INSTANT:g} beats at {t:.6g} beats)", self.program.name, max(1, line), max(1, col)))

    def _frame(self, t: float) -> None:
        for it in self.interpreters:
            it.frame(self, t, True)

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

    # ------------------------------------------------------------------ looking at the world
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

    def _walk_cells(self) -> Iterator[Cell]:
        stack = [self.root]
        while stack:
            c = stack.pop()
            yield c
            if c.sub is not None:
                stack.extend(reversed(list(c.sub)))

    def cells(self) -> list[Cell]:
        """Every living cell, depth first in pool order (the root first)."""
        return [c for c in self._walk_cells() if c.alive]

    def walk(self, t: float, music: bool = False) -> Iterator[tuple[Cell, int, list]]:
        """The interpretation at ``t``: (cell, depth, [(name, args or None, line, column), ...]) in pool
        order, a system's own geom before its pool's cells; ``depth`` 0 is the root. ``music``: only
        cells whose geom says something to the player (and every command cell)."""
        dt = self.timestep
        stack = [(self.root, 0)]
        while stack:
            c, depth = stack.pop()
            m = c.master
            if m.is_command:
                yield c, depth, [(m.name, tuple(c.s) if c.s else None, 0, 0)]
                continue
            if music and not m.music_geom:
                if c.sub is not None and not (isinstance(c.sub, GridPool) and c.sub.vector is not None):
                    stack.extend((child, depth + 1) for child in reversed(list(c.sub)))
                continue
            cmds = []
            age = t - c.birth
            for name, fn, line, col in m.geom:
                if fn is None:
                    cmds.append((name, None, line, col))
                    continue
                try:
                    cmds.append((name, fn(c.s, age, t, dt, c.E, (), None, c.K), line, col))
                except _ERRORS as exc:
                    raise evaluation_error(self.program, f"the geom list of '{m.display}'", line, col, exc,
                                           t) from None
            yield c, depth, cmds
            if c.sub is not None:
                stack.extend((child, depth + 1) for child in reversed(list(c.sub)))

    def systems(self) -> list[Cell]:
        return [c for c in self._walk_cells() if c.alive and c.sub is not None]

    @property
    def inert(self) -> bool:
        """Nothing will ever change again (no ticks, no pending events, no rates)."""
        return self._inert

    # ------------------------------------------------------------------ the Development protocol
    def advance(self, t_beats: float) -> list:
        """Develop up to ``t_beats``; the interpreters' events starting in [previous, t_beats). A note
        that started before ``t_beats`` is handed out whole, so development may run ahead of it to its
        cell's death (at most to the end of the piece, or ``_LOOKAHEAD`` beats)."""
        end = self.limit_beats
        cap = end if end is not None else math.inf
        target = min(t_beats, cap)
        self.develop(target)
        if t_beats >= cap and not self._finished:
            for it in self.interpreters:
                it.finish(cap)
            self._finished = True
        ahead = max(target, self.now)
        while not self._finished and any(it.has_open(target) for it in self.interpreters):
            if ahead >= cap:
                for it in self.interpreters:
                    it.finish(cap)
                self._finished = True
                break
            if ahead - target >= _LOOKAHEAD or self._inert:
                cut = min(max(ahead, target + _LOOKAHEAD), cap)
                for it in self.interpreters:
                    it.split(cut)
                break
            ahead = min(ahead + 4.0, cap)
            self.develop(ahead)
        self._asked = max(self._asked, t_beats)
        out = []
        for it in self.interpreters:
            out.extend(it.take(target))
        out.sort(key=lambda e: e.start_beats)
        return out

    @property
    def now_beats(self) -> float:
        return self._asked

    @property
    def end_beats(self) -> float | None:
        if self.limit_beats is not None:
            return self.limit_beats
        if self._probe is False:
            self._probe = self._probe_end()
        return self._probe

    def _probe_end(self) -> float | None:
        snap = self.snapshot()
        t = self.now
        last = t
        while t < _PROBE:
            t += 16.0
            self.develop(t)
            if self._inert:
                last = self.now
                break
        else:
            last = None
        self.restore(snap)
        if last is None:
            return None
        return max(last, 1e-9)

    def players(self):
        out = []
        for it in self.interpreters:
            out.extend(getattr(it, "players", lambda: ())())
        return tuple(out)

    _STATE = ("root", "now", "_asked", "_tick", "_uid", "_heap", "_seq", "_versions", "_ticking", "_due",
              "_ncells", "warnings", "_warned", "_h", "_inert", "_finished", "updates", "_vectors", "_census")

    def snapshot(self):
        state = {k: getattr(self, k) for k in self._STATE}
        snap = copy.deepcopy(state)
        snap["rng"] = self.env.rng.getstate()
        snap["interpreters"] = [it.snapshot() for it in self.interpreters]
        return snap

    def restore(self, snap) -> None:
        state = copy.deepcopy({k: snap[k] for k in self._STATE})
        for k, v in state.items():
            setattr(self, k, v)
        self.env.rng.setstate(snap["rng"])
        for it, s in zip(self.interpreters, snap["interpreters"], strict=True):
            it.restore(s)
        self._ode_dirty = True
        self._ode = None
        self._segment = None


_INSTANT = 1e-9  # updates closer than this count as happening at the same instant
_MAX_BURST = 1_000  # ... and this many of them in a row stop development with an error
_LOOKAHEAD = 256.0  # a note still sounding this far past the time asked for is cut there
_PROBE = 1024.0  # how far end_beats looks for the moment a piece stops changing

