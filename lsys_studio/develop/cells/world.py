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

import heapq
import math
import random
from collections.abc import Iterator

from lsys_studio.develop.cells.cell import Cell
from lsys_studio.develop.cells.clock import ClockEvents
from lsys_studio.develop.cells.compile import CompiledProgram, compile_program, evaluation_error
from lsys_studio.develop.cells.lifecycle import Lifecycle
from lsys_studio.develop.cells.playback import Playback
from lsys_studio.develop.cells.pools import GridPool
from lsys_studio.develop.cells.rates import _SEGMENT, Rates
from lsys_studio.develop.cells.update import Updates
from lsys_studio.develop.cells.vector import VectorGrid
from lsys_studio.errors import Diagnostic, EvaluationError, UsageError
from lsys_studio.lang.cell_model import DEFAULT_MAX_CELLS, DEFAULT_POOL_LIMIT, MIN_SPACING, CellProgram
from lsys_studio.lang.functions import RUNTIME_ERRORS, Env
from lsys_studio.music.live import LiveInputs

__all__ = ["CellWorld", "DEFAULT_POOL_LIMIT", "DEFAULT_MAX_CELLS", "Interpreter"]

_INSTANT = 1e-9  # updates closer than this count as happening at the same instant
_MAX_BURST = 1_000  # ... and this many of them in a row stop development with an error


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


class CellWorld(Lifecycle, Updates, ClockEvents, Rates, Playback):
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
                 resolution: float | None = None, history: bool = False, live: LiveInputs | None = None):
        self.program = program
        self.timestep = float(timestep if timestep is not None else program.setting("timestep"))
        if not (math.isfinite(self.timestep) and self.timestep >= MIN_SPACING):
            raise UsageError(f"the time step must be at least 1/1024 beat, not {self.timestep:g}")
        self.resolution = float(resolution if resolution is not None else program.setting("resolution"))
        if not (math.isfinite(self.resolution) and self.resolution >= MIN_SPACING):
            raise UsageError(f"the resolution must be at least 1/1024 beat, not {self.resolution:g}")
        self.seed = int(seed if seed is not None else program.setting("seed"))
        self.pool_limit, self.max_cells = int(pool_limit), int(max_cells)
        self.rtol, self.atol = rtol, atol
        self.vectorise = vectorise
        self.history = history  # cells remember their statuses (for the tree editor and tests)
        limit = beats if beats is not None else (program.setting("beats") or None)
        if limit is not None and not (math.isfinite(limit) and limit > 0):
            raise UsageError(f"the length must be a positive number of beats, not {limit}")
        self.limit_beats = limit
        self.env = Env(rng=random.Random(self.seed), folder=program.folder, seed=self.seed,
                       live_defaults=program.live_defaults)
        #: the live inputs the program's 'live' names read (at each update's time); None: their defaults
        self.live = live if live is not None and live.bindings else None
        self.env.live = self.live
        self.compiled: CompiledProgram = compile_program(program, self.env)
        self.interpreters = list(interpreters)
        self.observers: list = []
        self._probe: float | None | bool = False
        self.reset()

    @classmethod
    def from_model(cls, model: CellProgram, *, seed: int | None = None, **options) -> CellWorld:
        """A world for ``model`` taking the options every Development takes (``size_limit`` is the pool
        limit; ``steps`` and ``interpret`` mean nothing here). Development only: the music interpreter is
        attached by :func:`lsys_studio.interpret.cell_music.cell_development`."""
        options.pop("steps", None)
        options.pop("interpret", None)
        size_limit = options.pop("size_limit", None)
        if size_limit is not None:
            options["pool_limit"] = size_limit
        return cls(model, seed=seed, **options)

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
        self._segment = None  # the rate equations' solution from the last update on (a Segment)
        self._h: float | None = None
        self._fsal: tuple | None = None  # the last segment's end and its derivative (Rates._solve)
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
        self._notify("warning", self.warnings[-1])

    def _notify(self, kind: str, payload) -> None:
        """Tell the observers (a front end: "born", "died", "time", "warning"); see develop.protocol."""
        for o in self.observers:
            o.notify(kind, payload)

    # ------------------------------------------------------------------ time
    def develop(self, t_beats: float) -> None:
        """Develop up to (not including) ``t_beats``: every update before it is done."""
        dt = self.timestep
        live = self.live
        while True:
            t0 = self.now
            if live is not None:
                live.at(t0)  # what develops from t0 reads the inputs that arrived before it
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
                self._fsal = (t1, seg.y1, seg.f1, ode, self.updates) if seg.f1 is not None else None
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
                if live is not None:
                    live.at(t1)
                self._last = [due[k] for k in sorted(due)]
                self._update(self._last, t1)
                self._frame(t1)
                if self.observers:
                    self._notify("time", t1)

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

    # ------------------------------------------------------------------ looking at the world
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

    def walk(self, t: float, music: bool = False, arrays: bool = True) -> Iterator[tuple[Cell, int, list]]:
        """The interpretation at ``t``: (cell, depth, [(name, args or None, line, column), ...]) in pool
        order, a system's own geom before its pool's cells; ``depth`` 0 is the root. ``music``: only
        cells whose geom says something to the player (and every command cell). ``arrays=False``: the
        cells of grid pools that run as arrays are left out (a view reads those as arrays)."""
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
                except RUNTIME_ERRORS as exc:
                    raise evaluation_error(self.program, f"the geom list of '{m.display}'", line, col, exc,
                                           t) from None
            yield c, depth, cmds
            if c.sub is not None and (arrays or not (isinstance(c.sub, GridPool) and c.sub.vector is not None)):
                stack.extend((child, depth + 1) for child in reversed(list(c.sub)))

    def systems(self) -> list[Cell]:
        return [c for c in self._walk_cells() if c.alive and c.sub is not None]

    @property
    def inert(self) -> bool:
        """Nothing will ever change again (no ticks, no pending events, no rates)."""
        return self._inert

