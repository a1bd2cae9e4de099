"""Developing and rendering children in parallel (thesis 10.3.4, 10.4): a pool of worker processes, one
child at a time each, with a time limit per child.

Each child develops independently, so a population renders on all cores. A child that passes its time
limit is told to stop between steps; one that does not answer within a grace period has its worker
killed (and replaced), so a runaway child never hangs the caller. A child whose words outgrow the size
limit stops with :class:`~lsys_studio.errors.GrowthLimitError`. Either way it comes back as a dropped
:class:`Phenotype` with the reason. The phenotype holds the child's music (a piano-roll-able
:class:`~lsys_studio.music.events.Performance`) and, when a turtle interpreter is available, its form.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from multiprocessing.connection import Connection, wait
from pathlib import Path

# numba before any child's time limit: a limit firing inside numba's own lazy import (a grid's first compiled
# pass) left it half-made for every later child ("module 'numba' has no attribute 'core'")
import numba  # noqa: F401
import numpy as np

from lsys_studio.develop.engines import compile_model
from lsys_studio.errors import EvaluationError, GrowthLimitError, LSysError, SourceError, UsageError
from lsys_studio.evolve.packing import ROLL_DTYPE, PackedPerformance, pack_performance, roll_of
from lsys_studio.interpret.cell_geom import cell_geometry
from lsys_studio.interpret.lsystem_music import LSystemComposition
from lsys_studio.interpret.select import development_for, perform
from lsys_studio.interpret.turtle import Turtle, TurtleError
from lsys_studio.lang.cell_model import CellProgram
from lsys_studio.lang.loader import parse_program
from lsys_studio.lang.lsystem_model import LSystem
from lsys_studio.music.events import Performance

__all__ = ["RenderOptions", "Phenotype", "RenderTask", "RenderPool", "develop_child", "render_all", "parse_task"]

_GRACE_SECONDS = 1.0  # after the time limit, how long a worker may take to stop by itself before it is killed
_WALL_FACTOR = 10  # the limit is CPU time; a worker is killed after this many times it in wall time (+ grace)
_WORD_TEXT_LIMIT = 2000  # characters of the final word kept for listings
_CHUNK_BEATS = 1.0  # the time limit is checked after every beat of music (and every derivation step)
_ROOT = str(Path(__file__).resolve().parents[2])  # where the worker imports lsys_studio from
_STARTUP_SECONDS = 60.0  # a worker that has not said it is ready by then has failed to start
_READY = "ready"  # what a worker sends once it can take children (see .worker)


@dataclass(frozen=True)
class RenderOptions:
    """How far to develop each child, and the limits that stop runaway children (10.3.4)."""

    steps: int | None = None  # derivation steps (None: the program's own 'set steps')
    beats: float | None = None  # cut the music here (None: the program's own length)
    seed: int | None = None  # development seed (None: the program's own)
    time_limit: float = 5.0  # CPU seconds of development per child (CPU, not wall: a busy machine drops no more)
    size_limit: int = 200_000  # modules in any word
    default_beats: float = 64.0  # how much to play of a development that would grow for ever
    alarm: bool = True  # in a worker, stop a child even inside one long step (SIGPROF); else between steps
    music: bool = True  # render the Performance
    form: bool = True  # render turtle geometry (when the turtle interpreter is present)

    def __post_init__(self):
        if not self.time_limit > 0:
            raise UsageError(f"the time limit must be more than 0 seconds, not {self.time_limit!r}")
        if self.size_limit < 1:
            raise UsageError(f"the size limit must be at least 1 module, not {self.size_limit!r}")
        if self.steps is not None and self.steps < 0:
            raise UsageError(f"the number of steps must be 0 or more, not {self.steps!r}")


@dataclass(frozen=True)
class RenderTask:
    """One child to develop: its program text, language ("lsys" or "cell") and file name (for messages)."""

    text: str
    kind: str = "lsys"
    name: str = "<child>"
    folder: str | None = None


@dataclass(frozen=True)
class Phenotype:
    """What a child grew into, or why it was dropped (``ok`` False and ``reason`` set).

    ``music`` is the child's Performance (packed into columns when it came from a worker process: read
    :attr:`performance` to get the events, :meth:`piano_roll` for a thumbnail's notes)."""

    ok: bool
    reason: str = ""
    seconds: float = 0.0
    steps: int = 0  # derivation steps developed
    word_length: int = 0  # modules in the last word
    word: str = ""  # the last word (cut at _WORD_TEXT_LIMIT characters)
    music: Performance | PackedPerformance | None = None
    form: object | None = None  # lsys_studio.geometry.Geometry of the last word
    notes: int = 0
    warnings: int = 0
    beats: float = 0.0  # how long the music lasts (the end of its last event)
    cells: int | None = None  # a cell program: living cells when the music ends (None: not a cell program)
    extra: dict = field(default_factory=dict)
    _unpacked: list = field(default_factory=list, compare=False, repr=False)

    @property
    def performance(self) -> Performance | None:
        """The child's music as a Performance (unpacked once, on first use)."""
        if not isinstance(self.music, PackedPerformance):
            return self.music
        if not self._unpacked:
            self._unpacked.append(self.music.unpack())
        return self._unpacked[0]

    def piano_roll(self) -> np.ndarray:
        """The notes as rows of (start, duration, pitch, velocity, channel): :data:`~.packing.ROLL_DTYPE`."""
        if self.music is None:
            return np.zeros(0, ROLL_DTYPE)
        if isinstance(self.music, PackedPerformance):
            return self.music.roll()
        return roll_of(self.music)

    def packed(self) -> Phenotype:
        """The same phenotype with its music packed for sending to another process."""
        if isinstance(self.music, Performance):
            return replace(self, music=pack_performance(self.music), _unpacked=[])
        return self

    @property
    def kind_of_drop(self) -> str:
        """"time", "size", "evaluation", "error" or "" (kept): the first word of the reason."""
        return self.reason.split(" ", 1)[0] if self.reason else ""


class _TimeUp(BaseException):
    """Raised at the time limit (a BaseException, so no ``except Exception`` on the way can swallow it)."""


def _ring(_signum, _frame):
    raise _TimeUp


class _Alarm:
    """SIGPROF when the process has used the time limit's CPU time, so a child stops even inside one long step
    (main thread of a worker only)."""

    def __init__(self, seconds: float, on: bool):
        self.seconds = seconds
        self.on = on and threading.current_thread() is threading.main_thread()

    def __enter__(self):
        if self.on:
            self.old = signal.signal(signal.SIGPROF, _ring)
            signal.setitimer(signal.ITIMER_PROF, self.seconds)
        return self

    def __exit__(self, *exc):
        if self.on:
            signal.setitimer(signal.ITIMER_PROF, 0)
            signal.signal(signal.SIGPROF, self.old)


def parse_task(task: RenderTask) -> LSystem | CellProgram:
    """The model of a task's program text (its language chosen by ``task.kind``)."""
    return parse_program(task.text, task.kind, task.name, Path(task.folder) if task.folder else None)


def develop_child(task: RenderTask, options: RenderOptions, *, alarm: bool = False) -> Phenotype:
    """Parse, develop and render one child in this process, stopping at the time and size limits (checked
    between steps; with ``alarm``, in a worker's main thread, also in the middle of a step)."""
    try:
        with _Alarm(options.time_limit, alarm):
            return _develop(task, options)
    except _TimeUp:
        return Phenotype(False, f"time limit: still developing after {options.time_limit:g} s", options.time_limit)


def _develop(task: RenderTask, options: RenderOptions) -> Phenotype:
    start = time.process_time()
    deadline = start + options.time_limit

    def check(*_):
        if time.process_time() > deadline:
            raise _TimeUp

    def dropped(reason: str) -> Phenotype:
        return Phenotype(False, reason, time.process_time() - start)

    try:
        model = parse_task(task)
        steps = options.steps if options.steps is not None else model.steps
        word, performance, warnings = None, None, 0
        compiled = compile_model(model, options.size_limit) if model.kind == "lsys" else None
        if compiled is not None and (options.form or not options.music):
            for w in compiled.derivation(steps, options.seed):
                word = w
                check()
        note, dev = "", None
        if options.music:
            try:
                performance, warnings, dev = _music(model, steps, options, check)
            except UsageError as exc:
                if compiled is not None or "no development is registered" not in str(exc):
                    raise
                note = f"not developed: {exc}"  # a kind of program this build cannot play
        form, form_error = None, ""
        if options.form and word is not None:
            form, form_error = _form(model, word)
        elif options.form and compiled is None and dev is not None:
            form, form_error = _cell_form(dev)
        check()
    except _TimeUp:
        return dropped(f"time limit: still developing after {options.time_limit:g} s")
    except GrowthLimitError as exc:
        return dropped(f"size limit: {exc.message}")
    except EvaluationError as exc:
        return dropped(f"evaluation error: {exc.message}")
    except SourceError as exc:
        return dropped(f"error: {exc.message}")
    except (ZeroDivisionError, OverflowError, FloatingPointError) as exc:  # arithmetic a development left unwrapped
        return dropped(f"evaluation error: {exc} (reported without its place in the program)")
    except MemoryError:
        return dropped("size limit: the child needs more memory than there is")
    except RecursionError:
        return dropped("size limit: the child nests (systems in systems, or expressions) too deeply")
    except LSysError as exc:
        return dropped(f"error: {type(exc).__name__}: {exc}")
    text = str(word) if word is not None else ""
    return Phenotype(True, "", time.process_time() - start, steps=steps,
                     word_length=len(word) if word is not None else 0,
                     word=text if len(text) <= _WORD_TEXT_LIMIT else text[:_WORD_TEXT_LIMIT] + " ...",
                     music=performance, form=form,
                     notes=len(performance.notes()) if performance is not None else 0, warnings=warnings,
                     beats=float(performance.end_beats) if performance is not None else 0.0,
                     cells=len(dev.cells()) if compiled is None and hasattr(dev, "cells") else None,
                     extra={k: v for k, v in (("form_error", form_error), ("note", note)) if v})


def _music(model, steps: int, options: RenderOptions, check):
    dev = development_for(model, steps=steps, beats=options.beats, seed=options.seed,
                          size_limit=options.size_limit)
    if isinstance(dev, LSystemComposition):
        dev.on_step = check  # told before each derivation step is played
    try:
        performance = perform(dev, progress=check, chunk_beats=_CHUNK_BEATS)
    except UsageError:
        if options.beats is not None or dev.end_beats is not None:
            raise
        performance = perform(dev, beats=options.default_beats, progress=check, chunk_beats=_CHUNK_BEATS)
    return performance, len(dev.warnings), dev


def _cell_form(world):
    """What a cell world's turtle commands draw at the end of the music, or the reason it draws nothing."""
    try:
        return cell_geometry(world), ""
    except TurtleError as exc:
        return None, str(exc)


def _form(model, word):
    """Turtle geometry of the last word (:class:`~lsys_studio.geometry.Geometry`), or the reason it has none."""
    try:
        return Turtle.for_model(model).interpret(word), ""
    except TurtleError as exc:
        return None, str(exc)


# ---------------------------------------------------------------- the worker pool

@dataclass
class _Worker:
    process: subprocess.Popen
    send: Connection
    recv: Connection
    spawned: float = 0.0
    ready: bool = False  # it has imported everything and said so: only then does a child's clock start
    job: int | None = None
    started: float = 0.0


class RenderPool:
    """Worker processes that develop children with a time limit each (``workers``: default all cores).

    ``workers=0`` develops in the calling process (no hard kill; the cooperative time check still stops a
    child between steps). A worker still busy ``wall_factor`` times the (CPU) time limit plus ``grace_seconds``
    of wall time after it began is killed. Use as a
    context manager, or call :meth:`close`."""

    def __init__(self, workers: int | None = None, *, grace_seconds: float = _GRACE_SECONDS,
                 wall_factor: float = _WALL_FACTOR):
        self.workers = (os.cpu_count() or 1) if workers is None else workers
        self.grace_seconds, self.wall_factor = grace_seconds, wall_factor
        if self.workers < 0:
            raise UsageError("the number of workers must be 0 or more")
        self._pool: list[_Worker] = []
        self.killed = 0  # workers killed at the hard time limit, over the pool's life

    def __enter__(self) -> RenderPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _spawn(self) -> _Worker:
        """A fresh interpreter running :mod:`.worker` (not a fork: safe beside GUI and MIDI threads)."""
        from_parent, to_child = os.pipe()  # (read end, write end)
        from_child, to_parent = os.pipe()
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (_ROOT, env.get("PYTHONPATH")) if p)
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            env.setdefault(var, "1")  # one process per core already: numpy's own threads would oversubscribe
        proc = subprocess.Popen([sys.executable, "-m", "lsys_studio.evolve.worker", str(from_parent), str(to_parent)],
                                pass_fds=(from_parent, to_parent), stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, env=env)
        os.close(from_parent)
        os.close(to_parent)
        return _Worker(proc, Connection(to_child, readable=False), Connection(from_child, writable=False),
                       time.perf_counter())

    def _kill(self, w: _Worker) -> None:
        w.process.kill()
        w.process.wait(5)
        w.send.close()
        w.recv.close()
        self._pool.remove(w)

    def map(self, tasks: Sequence[RenderTask], options: RenderOptions) -> list[Phenotype]:
        """Develop every task; results in task order."""
        if self.workers == 0:
            return [develop_child(t, options) for t in tasks]
        results: list[Phenotype | None] = [None] * len(tasks)
        queue = list(range(len(tasks)))
        queue.reverse()
        hard = options.time_limit * self.wall_factor + self.grace_seconds
        while len(self._pool) < min(self.workers, len(tasks)):
            self._pool.append(self._spawn())
        while queue or any(w.job is not None for w in self._pool):
            for w in self._pool:
                if w.ready and w.job is None and queue:
                    w.job = queue.pop()
                    w.started = time.perf_counter()
                    try:
                        w.send.send((w.job, tasks[w.job], options))
                    except OSError:
                        self._died(w, results, queue)
                        break
            waiting = [w for w in self._pool if w.job is not None or not w.ready]
            if not waiting:
                continue
            now = time.perf_counter()
            due = min(w.started + hard if w.ready else w.spawned + _STARTUP_SECONDS for w in waiting)
            answered = set(wait([w.recv for w in waiting], max(0.0, due - now)))
            for w in waiting:
                if w.recv in answered:
                    try:
                        msg = w.recv.recv()
                    except (EOFError, OSError):
                        if not w.ready:
                            self._kill(w)
                            raise LSysError("a render worker process could not start (its error is on stderr)") from None
                        self._died(w, results, queue)
                        continue
                    if msg == _READY:
                        w.ready = True
                        continue
                    index, result = msg
                    results[index] = result
                    w.job = None
                elif w.ready and time.perf_counter() - w.started > hard:
                    results[w.job] = Phenotype(False, f"time limit: stopped after {options.time_limit:g} s "
                                                      f"(the worker was killed)", time.perf_counter() - w.started)
                    self.killed += 1
                    self._kill(w)
                    if queue:
                        self._pool.append(self._spawn())
                elif not w.ready and time.perf_counter() - w.spawned > _STARTUP_SECONDS:
                    self._kill(w)
                    raise LSysError(f"a render worker process did not start within {_STARTUP_SECONDS:g} s")
        return [r for r in results if r is not None]

    def _died(self, w: _Worker, results: list, queue: list) -> None:
        results[w.job] = Phenotype(False, "error: the worker process died while developing this child "
                                          "(out of memory?)", time.perf_counter() - w.started)
        self._kill(w)
        if queue:
            self._pool.append(self._spawn())

    def close(self) -> None:
        """Stop the workers (each finishes nothing: they are idle between maps)."""
        for w in self._pool:
            try:
                w.send.send(None)
            except OSError:
                pass
            w.send.close()
        for w in self._pool:
            try:
                w.process.wait(2)
            except subprocess.TimeoutExpired:
                w.process.kill()
                w.process.wait(2)
            w.recv.close()
        self._pool.clear()


def render_all(tasks: Sequence[RenderTask], options: RenderOptions | None = None,
               workers: int | None = None) -> list[Phenotype]:
    """Develop and render ``tasks`` on a fresh pool (``workers``: default all cores)."""
    with RenderPool(workers) as pool:
        return pool.map(tasks, options or RenderOptions())
