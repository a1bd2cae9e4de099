"""Cell-world speed (issue 5), beside references timed in the same run.

* Reaction-diffusion (Figure 9-4, ``grammars/cell_reaction_diffusion.cell``) on a 128 x 128 grid:
  ticks per second of the vectorised pool (the goal: at least 25, real time at the thesis's 40 ms
  interval; issue 13: at least 500), beside the numpy path as it was before issue 13 (no compiled kernels)
  timed in the same run, the largest difference of the two paths' states after 500 ticks on 32 x 32 and
  128 x 128, and cell-updates per second beside the engine's own cell-by-cell path and a plain
  pure-Python cell-by-cell Euler loop of the same equations (both on a smaller grid: they are slow).
* Music: the sonata, the chord progression and its arpeggios playing together for ten minutes (1200
  beats at 120 bpm) rendered to events through the Development protocol (the goal: under 2 s), with
  cell-updates per second beside a reference that updates every cell at every tick.

Run: ``python benchmarks/cells.py`` (``--quick`` for a smaller run). One core: nothing here is parallel.
Times are printed as CPU time of this process (what one core spends, the measure the goals are checked
against, since the machine may be shared) and wall-clock time.
"""

from __future__ import annotations

import argparse
import contextlib
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from lsys_studio.develop.cells import CellWorld, fused, ode  # noqa: E402
from lsys_studio.develop.cells.rates import Rates  # noqa: E402
from lsys_studio.interpret.cell_grid import grid_state  # noqa: E402
from lsys_studio.interpret.cell_music import cell_development
from lsys_studio.interpret.select import perform  # noqa: E402
from lsys_studio.lang.cell_parser import parse_cell  # noqa: E402

GRAMMARS = Path(__file__).resolve().parents[1] / "grammars"


GUARD = ("rate b = s * (a * b - b - beta)", "rate b = if(b >= 0, s * (a * b - b - beta), 0)")


def rd_program(size: int, guarded: bool = False):
    """The grammar's reaction-diffusion on a size x size grid; ``guarded``: b held at 0 once it reaches it
    (a guard of the kind the model's blow-up fix adds; the grid path must be as fast with it)."""
    text = (GRAMMARS / "cell_reaction_diffusion.cell").read_text()
    if guarded and GUARD[0] in text:
        text = text.replace(*GUARD)
    return parse_cell(text.replace("ReactionDiffusion(128, 128)", f"ReactionDiffusion({size}, {size})"),
                      "cell_reaction_diffusion.cell")


class Clock:
    """CPU and wall-clock seconds of a block."""

    def __enter__(self):
        self.c0, self.w0 = time.process_time(), time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.cpu, self.wall = time.process_time() - self.c0, time.perf_counter() - self.w0


@contextlib.contextmanager
def numpy_path():
    """Inside: grids run as numpy arrays as before issue 13 (no compiled kernels, no reused derivative)."""
    saved = fused.FUSED_CELLS, ode.FUSED_VALUES, Rates.reuse_derivative
    fused.FUSED_CELLS, ode.FUSED_VALUES, Rates.reuse_derivative = 1 << 60, 1 << 60, False
    try:
        yield
    finally:
        fused.FUSED_CELLS, ode.FUSED_VALUES, Rates.reuse_derivative = saved


def time_world(model, ticks: int, **options) -> tuple[Clock, Clock, int]:
    """(building, developing ``ticks`` ticks, cells in the grid)."""
    with Clock() as build:
        world = CellWorld(model, **options)
    with Clock() as run:
        world.develop(ticks + 0.5)
    assert world.now == ticks, world.now
    cells = len(next(c for c in world.systems() if c.name == "ReactionDiffusion").sub)
    run.evaluations = sum(v.calls for v in world._vectors)
    return build, run, cells


def plain_reaction_diffusion(size: int, ticks: int) -> float:
    """The straightforward implementation: lists of floats, one Euler step per tick, cell by cell."""
    rng = random.Random(1)
    a = [[4.0] * size for _ in range(size)]
    b = [[4.0] * size for _ in range(size)]
    beta = [[12 + rng.uniform(-0.1, 0.1) for _ in range(size)] for _ in range(size)]
    da, db, s = 0.125, 0.03125, 1 / 128
    t0 = time.process_time()
    for _ in range(ticks):
        na = [row[:] for row in a]
        nb = [row[:] for row in b]
        for y in range(size):
            up, down = (y - 1) % size, (y + 1) % size
            for x in range(size):
                left, right = (x - 1) % size, (x + 1) % size
                ai, bi = a[y][x], b[y][x]
                na[y][x] = ai + s * (16 - ai * bi) + da * (a[up][x] + a[down][x] + a[y][left] + a[y][right] - 4 * ai)
                nb[y][x] = bi + s * (ai * bi - bi - beta[y][x]) + db * (
                    b[up][x] + b[down][x] + b[y][left] + b[y][right] - 4 * bi)
        a, b = na, nb
    return time.process_time() - t0


def concert_program():
    """The sonata and the chord progression with arpeggios, side by side in one world."""
    sonata = (GRAMMARS / "cell_sonata.cell").read_text()
    chords = (GRAMMARS / "cell_chord_progression.cell").read_text()
    text = f"{sonata}\n{chords}\nsystem concert() {{ }} [ sonata() ] [ chan(2) harmony() ];\n"
    return parse_cell(text, "concert.cell")


def render(model, beats: float, every_tick: bool = False):
    world = cell_development(model, beats=beats)
    if every_tick:  # the reference: every cell re-read at every tick, as a plain loop would
        for m in world.compiled.masters.values():
            m.needs_ticks = m.needs_ticks or bool(m.rules)
        world.reset()
    with Clock() as clock:
        perf = perform(world)
    return clock, world.updates, perf


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer ticks, shorter music")
    args = ap.parse_args()
    ticks = 50 if args.quick else 250
    ref_size, ref_ticks = (16, 10) if args.quick else (32, 20)

    print("reaction-diffusion (Figure 9-4), rate equations solved by DOPRI5, 1 tick = 1 beat")
    build, run, n = time_world(rd_program(128), ticks)
    rate = ticks / run.cpu
    fast = n * ticks / run.cpu
    print(f"  vectorised 128x128: built in {build.cpu:.2f} s; {ticks} ticks in {run.cpu:.2f} s CPU "
          f"({run.wall:.2f} s wall) = {rate:.0f} ticks/s (goal >= 500, issue 13: "
          f"{'ok' if rate >= 500 else 'MISSED'}); {fast:,.0f} cell-updates/s")
    with numpy_path():
        _rb, ref_run, _rn = time_world(rd_program(128), ticks)
    print(f"  reference, the numpy path as before issue 13 (an array a operator, every segment evaluating f(t0, "
          f"y0)), same run: {ticks / ref_run.cpu:.0f} ticks/s; compiled / numpy: {ref_run.cpu / run.cpu:.1f}x "
          f"({run.evaluations / ticks:.2f} against {ref_run.evaluations / ticks:.2f} evaluations a tick)")
    agree = 100 if args.quick else 500
    for size in (32, 128):
        final = {}
        for label in ("compiled", "numpy"):
            with numpy_path() if label == "numpy" else contextlib.nullcontext():
                world = CellWorld(rd_program(size))
                world.develop(agree + 0.5)
                final[label] = grid_state(world, "ReactionDiffusion", ("a", "b"))
        diff = max(float(np.abs(final["compiled"][k] - final["numpy"][k]).max()) for k in ("a", "b"))
        print(f"  states after {agree} ticks, {size}x{size}, compiled against numpy: largest difference {diff:.3g} "
              f"(bound 1e-12 relative; 0 is bit-identical)")
    _b, grun, _n = time_world(rd_program(128, guarded=True), ticks)
    print(f"  the same with a b >= 0 guard: {ticks / grun.cpu:.0f} ticks/s CPU ({grun.evaluations / ticks:.1f} "
          f"evaluations a tick)")
    _b, slow, m = time_world(rd_program(ref_size), ref_ticks, vectorise=False)
    per_cell = m * ref_ticks / slow.cpu
    print(f"  cell by cell (the engine's own path, same equations, same integrator) {ref_size}x{ref_size}: "
          f"{per_cell:,.0f} cell-updates/s")
    plain = m * ref_ticks / plain_reaction_diffusion(ref_size, ref_ticks)
    print(f"  plain Python loop, one Euler step per tick, {ref_size}x{ref_size}: {plain:,.0f} cell-updates/s")
    evals = n * run.evaluations / run.cpu
    print(f"  vectorised / cell by cell: {fast / per_cell:.0f}x; vectorised / plain Euler loop: {fast / plain:.1f}x "
          f"per tick, {evals / plain:.1f}x per evaluation of the equations ({run.evaluations / ticks:.1f} "
          f"evaluations a tick: DOPRI5 with error control, against Euler's one)")

    beats = 240.0 if args.quick else 1200.0
    model = concert_program()
    clock, updates, perf = render(model, beats)
    minutes = beats / 120
    goal = 2 * minutes / 10
    print(f"music: sonata + chord progression + arpeggios, {minutes:g} minutes ({beats:g} beats at 120 bpm)")
    print(f"  rendered in {clock.cpu:.2f} s CPU ({clock.wall:.2f} s wall; goal < {goal:g} s: "
          f"{'ok' if clock.cpu < goal else 'MISSED'}); {len(perf.notes())} notes, {len(perf)} events; "
          f"{updates / clock.cpu:,.0f} cell-updates/s ({updates} updates)")
    ref_beats = beats / 5
    ref, ref_updates, _p = render(model, ref_beats, every_tick=True)
    print(f"  reference, every cell read at every tick, {ref_beats:g} beats: {ref.cpu:.2f} s CPU, so "
          f"{ref.cpu * 5:.2f} s for the same length ({ref_updates / ref.cpu:,.0f} cell-updates/s); "
          f"event-driven is {ref.cpu * 5 / clock.cpu:.1f}x faster")


if __name__ == "__main__":
    main()
