"""``trace``: print a cell program's development step by step, in the compact form of thesis 9.3.3.

Importing this module also makes ``.cell`` programs playable by ``render`` (it registers the cell
world as their Development).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from lsys_studio.errors import UsageError
from lsys_studio.lang.loader import read_program

__all__ = ["register", "cmd_trace", "trace_lines"]


def register(sub) -> None:
    from lsys_studio.interpret import cell_music  # noqa: F401  (registers the cell world for 'render')

    p = sub.add_parser("trace", help="print a .cell program's pools step by step (thesis 9.3.3)")
    p.add_argument("file", metavar="FILE", help="the .cell program")
    p.add_argument("-n", "--steps", type=int, default=5, help="how many steps to print (default 5)")
    p.add_argument("--every", type=float, default=None, metavar="T",
                   help="beats between printed steps (default: the time step)")
    p.add_argument("--timestep", type=float, default=None, metavar="T",
                   help="beats per tick (default: the program's 'set timestep', else 1/16)")
    p.add_argument("--system", default=None, help="the top-level system to run (default: the last one)")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: the program's)")
    p.add_argument("--pools", action="store_true",
                   help="print each system's own pool on its own line instead of one nested line")
    p.add_argument("--times", action="store_true", help="start each step with its time in beats")
    p.set_defaults(func=cmd_trace)


def trace_lines(world, steps: int, every: float, *, pools: bool = False, times: bool = False) -> list[str]:
    """The printed trace: ``steps`` states, ``every`` beats apart, from time 0; each shows the values
    of ``rate`` variables at its own time (what the controller stream sends then)."""
    from lsys_studio.develop.cells.trace import compact
    from lsys_studio.develop.cells.trace import pools as pool_lines

    out = []
    for k in range(steps):
        t = k * every
        world.develop(t + 1e-9)  # every update at t itself is done
        prefix = f"{t:g}\t" if times else ""
        with world.observe(t):  # rate-driven values as they are at t, not at the segment's start
            if pools:
                out.extend(f"{prefix}{name}: {cells}" for name, cells in pool_lines(world))
            else:
                top = world.root.sub.cells()[0] if len(world.root.sub) else None
                out.append(prefix + (compact(top) if top is not None else ""))
    return out


def cmd_trace(args) -> int:
    from lsys_studio.develop.cells import CellWorld
    from lsys_studio.lang.cell_parser import parse_cell

    if args.steps < 0:
        raise UsageError("-n/--steps must be 0 or more")
    for name, value in (("--every", args.every), ("--timestep", args.timestep)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise UsageError(f"{name} must be a positive number of beats")
    text, name, folder = read_program(Path(args.file))
    if not name.endswith(".cell"):
        raise UsageError(f"{name}: trace reads .cell programs; for an .lsys program use "
                         f"'lsys-studio derive {name} --all' (its word at each step)")
    model = parse_cell(text, name, folder, system=args.system)
    for w in model.warnings:
        print(w.format(), file=sys.stderr)
    world = CellWorld(model, seed=args.seed, timestep=args.timestep)
    every = args.every if args.every is not None else world.timestep
    for line in trace_lines(world, args.steps, every, pools=args.pools, times=args.times):
        print(line)
    for w in world.warnings[len(model.warnings):]:
        print(w.format(), file=sys.stderr)
    return 0
