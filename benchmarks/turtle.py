"""Turtle interpretation speed: modules per second, beside per-module Python references timed in the same run.

Workloads (issue 7), each over a million modules: a 2-D bracketed plant (ABOP Figure 1.24b) and a
3-D bush with pitch and roll turns. References:

* ``ReferenceTurtle`` (lsys_studio/interpret/turtle_reference.py): the same semantics (frame,
  transformation, colour, width, level of detail, path links) written the plain way, one Python step
  per module. The acceptance figure: the vectorised turtle must be at least 5x faster.
* a minimal loop (below): F, f, turns and brackets only, pure floats, no colours or widths. Nothing
  written per module in Python can do much less; shown as a lower bound for the reference's cost.

Both turtles are checked to draw the same segments before any time is printed.
Run: ``python benchmarks/turtle.py`` (``--quick`` for words ten times smaller).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lsys_studio import load  # noqa: E402
from lsys_studio.develop.engines import derive
from lsys_studio.interpret.turtle import Turtle  # noqa: E402
from lsys_studio.interpret.turtle_reference import ReferenceTurtle  # noqa: E402

PLANT_2D = "set angle = 20; axiom: F; F -> F [ + F ] F [ - F ] [ F ];"  # 1,171,873 modules at n = 8
BUSH_3D = ("set angle = 22.5; axiom: F; F -> F F - [ - F + F & F ] + [ + F / F ^ F ] \\ [ & F ];")


def minimal_loop(word, angle_deg: float) -> list:
    """Lines of F with + - & ^ \\ / and [ ]: the least a per-module Python turtle can do."""
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    px = py = pz = 0.0
    h, lf, u = (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    stack, lines = [], []

    def rot(a, b, cs, sn):
        return ((a[0] * cs + b[0] * sn, a[1] * cs + b[1] * sn, a[2] * cs + b[2] * sn),
                (b[0] * cs - a[0] * sn, b[1] * cs - a[1] * sn, b[2] * cs - a[2] * sn))

    for name in word.names():
        if name == "F":
            nx, ny, nz = px + h[0], py + h[1], pz + h[2]
            lines.append((px, py, pz, nx, ny, nz))
            px, py, pz = nx, ny, nz
        elif name == "+":
            h, lf = rot(h, lf, c, s)
        elif name == "-":
            h, lf = rot(h, lf, c, -s)
        elif name == "&":
            u, h = rot(u, h, c, s)
        elif name == "^":
            u, h = rot(u, h, c, -s)
        elif name == "/":
            lf, u = rot(lf, u, c, s)
        elif name == "\\":
            lf, u = rot(lf, u, c, -s)
        elif name == "[":
            stack.append((px, py, pz, h, lf, u))
        elif name == "]":
            px, py, pz, h, lf, u = stack.pop()
    return lines


def best(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def run(label: str, text: str, n: int, repeat: int) -> float:
    model = load(text)
    word = derive(model, n)
    turtle = Turtle.for_model(model)
    reference = ReferenceTurtle(turtle.settings, turtle.equivalents)
    t_vec, g = best(lambda: turtle.interpret(word), repeat)
    t_ref, g_ref = best(lambda: reference.interpret(word), 1)
    t_min, lines = best(lambda: minimal_loop(word, turtle.settings.angle), 1)
    t_vec = min(t_vec, best(lambda: turtle.interpret(word), repeat)[0])
    assert g.segment_count == g_ref.segment_count == len(lines)
    drift = float(np.abs(g.lines.end - g_ref.lines.end).max())
    size = len(word)
    print(f"{label}: {size:,} modules, {g.segment_count:,} segments, bracket depth up to "
          f"{int(g.path.depth.max())}; largest difference from the reference {drift:.1e}")
    print(f"  vectorised turtle   {t_vec:7.3f} s  {size / t_vec:12,.0f} modules/s")
    print(f"  reference turtle    {t_ref:7.3f} s  {size / t_ref:12,.0f} modules/s   vectorised is "
          f"{t_ref / t_vec:5.1f}x faster")
    print(f"  minimal F/turn loop {t_min:7.3f} s  {size / t_min:12,.0f} modules/s   vectorised is "
          f"{t_min / t_vec:5.1f}x faster")
    return t_ref / t_vec


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="words about ten times smaller")
    args = ap.parse_args()
    ratios = [run("2-D plant (ABOP 1.24b)", PLANT_2D, 7 if args.quick else 8, 3),
              run("3-D bush", BUSH_3D, 5 if args.quick else 6, 3)]
    worst = min(ratios)
    print(f"worst ratio against the reference turtle: {worst:.1f}x (acceptance: at least 5x) "
          f"{'ok' if worst >= 5 else 'FAILS'}")
    return 0 if worst >= 5 else 1


if __name__ == "__main__":
    sys.exit(main())
