"""Figure 9-4 for the long run (issue 18): ``grammars/cell_reaction_diffusion.cell`` on its own 128 x 128
grid for 20 000 beats, with the Turing pattern it forms, and the picture in docs/.

Printed: beats reached, CPU seconds, right-hand-side evaluations; the pattern's spot count (4-connected
regions of high activator on the torus) and dominant wavelength (FFT); beside them a reference measured
in the same run: Turk's own discrete scheme (one Euler step per beat, b clamped at 0 after each step) in
plain numpy on the same grid and constants, its time and its pattern. The spots should agree in size
(wavelength) and roughly in number; the random betas differ, so the spots' places do.

Run: ``python benchmarks/reaction_diffusion.py`` (``--beats``, ``--size`` to change the run; ``--png FILE``
to draw the cells' geom colours, e.g. docs/images/reaction_diffusion.png).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lsys_studio.develop.cells import CellWorld  # noqa: E402
from lsys_studio.export.png import write_png  # noqa: E402
from lsys_studio.interpret.cell_grid import (  # noqa: E402
    dominant_wavelength,
    grid_colours,
    grid_state,
    torus_regions,
)
from lsys_studio.lang.cell_parser import parse_cell  # noqa: E402

PROGRAM = Path(__file__).resolve().parents[1] / "grammars" / "cell_reaction_diffusion.cell"


def turk_reference(size: int, beats: int, seed: int = 1) -> np.ndarray:
    """Turk's scheme for (9.3) with the listing's constants: Euler steps of one beat, b clamped at 0."""
    rng = np.random.default_rng(seed)
    a, b = np.full((size, size), 4.0), np.full((size, size), 4.0)
    beta = 12 + rng.uniform(-0.2, 0.2, (size, size))

    def lap(x):
        return np.roll(x, 1, 0) + np.roll(x, -1, 0) + np.roll(x, 1, 1) + np.roll(x, -1, 1) - 4 * x

    for _ in range(beats):
        da = 0.02 * (16 - a * b) + 0.125 * lap(a)
        db = 0.02 * (a * b - b - beta) + 0.0325 * lap(b)
        a, b = a + da, np.maximum(b + db, 0.0)
    return a


def pattern(a: np.ndarray) -> str:
    return f"spots {torus_regions(a > a.mean())}, wavelength {dominant_wavelength(a):.2f} cells, " \
           f"a in [{a.min():.2f}, {a.max():.2f}]"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--beats", type=int, default=20_000)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--every", type=int, default=2_000, help="print progress every N beats")
    ap.add_argument("--png", default=None, help="draw the final pattern (geom colours) into this PNG")
    args = ap.parse_args()
    text = PROGRAM.read_text().replace("ReactionDiffusion(128, 128)", f"ReactionDiffusion({args.size}, {args.size})")
    world = CellWorld(parse_cell(text, PROGRAM.name))
    c0, w0 = time.process_time(), time.perf_counter()
    t = 0
    while t < args.beats:
        t = min(args.beats, t + args.every)
        world.develop(t + 0.5)
        a = grid_state(world, "ReactionDiffusion", ("a",))["a"]
        print(f"beat {world.now:g}: cpu {time.process_time() - c0:.1f} s, "
              f"{sum(v.calls for v in world._vectors)} evaluations; {pattern(a)}", flush=True)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    state = grid_state(world, "ReactionDiffusion", ("a", "b"))
    print(f"cell program: {args.size} x {args.size}, reached {world.now:g} of {args.beats} beats in {cpu:.1f} s "
          f"CPU ({wall:.1f} s wall); min b {state['b'].min():.3g}; {pattern(state['a'])}")
    c1 = time.process_time()
    ref = turk_reference(args.size, args.beats)
    rcpu = time.process_time() - c1
    print(f"reference (numpy Euler, Turk's clamp): {rcpu:.1f} s CPU; {pattern(ref)}")
    print(f"ratio: the cell program takes {cpu / rcpu:.1f} x the reference's CPU time")
    if args.png:
        write_png(args.png, grid_colours(world, "ReactionDiffusion"), scale=4)
        print(f"drew {args.png}")


if __name__ == "__main__":
    main()
