"""``geometry`` and ``sonify``: the turtle's commands (thesis chapter 6 and 11.4.2).

``lsys-studio geometry FILE -n N -o out.obj`` writes the turtle geometry of derivation N as Wavefront
OBJ; ``lsys-studio sonify FILE -n N [--map height|angles] [--key C] [--range C3:C6] -o out.mid
[--musicxml out.musicxml]`` hears the turtle's path. Both print what they wrote; ``--time T``
takes the word of a timed system at global time T instead of derivation N.
"""

from __future__ import annotations

import sys
from pathlib import Path

from lsys_studio.cli import plural
from lsys_studio.cli.core import steps_of
from lsys_studio.develop.budget import MAX_DERIVATION_WORK, STEP_COST
from lsys_studio.develop.engines import derive
from lsys_studio.errors import UsageError
from lsys_studio.export.atomic import check_paths, output_group
from lsys_studio.export.midifile import write_midi
from lsys_studio.export.musicxml import write_musicxml
from lsys_studio.export.obj import write_obj
from lsys_studio.interpret.sonify import parse_key, parse_range, sonify_performance
from lsys_studio.interpret.turtle import Turtle, check_program
from lsys_studio.interpret.turtle_time import TurtleAnimation
from lsys_studio.lang.loader import load
from lsys_studio.music.events import MAX_BPM, MIN_BPM
from lsys_studio.timing.tempo import DEFAULT_BPM

__all__ = ["register", "turtle_geometry"]


def _common(p) -> None:
    p.add_argument("file", metavar="FILE", help="the .lsys program")
    p.add_argument("-n", "--steps", type=int, default=None, dest="n",
                   help="derivation steps (default: the program's 'set steps', else 1)")
    p.add_argument("--time", type=float, default=None, metavar="T",
                   help="a timed system's word at global time T (development functions applied)")
    p.add_argument("--seed", type=int, default=None, help="random seed (overrides the program's 'seed')")
    p.add_argument("--max-work", type=int, default=None, metavar="N",
                   help=f"derivation budget: each step costs the modules of its word, at least {STEP_COST:,} "
                        f"(default {MAX_DERIVATION_WORK:,})")
    p.add_argument("--angle", type=float, default=None, help="override the program's turning angle (degrees)")
    p.add_argument("--length", type=float, default=None, help="override the program's step length")
    p.add_argument("-o", "--output", required=True, metavar="PATH", help="the file to write")


def register(sub) -> None:
    p = sub.add_parser("geometry", help="write the turtle geometry of a derivation as a Wavefront OBJ file")
    _common(p)
    p.set_defaults(func=cmd_geometry)

    p = sub.add_parser("sonify", help="hear the turtle's path: heights or branching angles become a melody")
    _common(p)
    p.add_argument("--map", choices=("height", "angles"), default="height",
                   help="height: horizontal lines are notes, height the pitch (Figure 11-2); angles: turns "
                        "between strokes are pitch steps, stroke lengths durations (Soddell)")
    p.add_argument("--key", default="C", help="key the pitches are quantised to (C, F#, E&, Am; default C)")
    p.add_argument("--range", default="C3:C6", dest="pitch_range", help="register range LOW:HIGH (default C3:C6)")
    p.add_argument("--beats-per-step", type=float, default=1.0,
                   help="beats one step length lasts (default 1, a quarter note)")
    p.add_argument("--tempo", type=float, default=float(DEFAULT_BPM), help=f"beats per minute (default {DEFAULT_BPM})")
    p.add_argument("--program", type=int, default=0, help="General MIDI program 0-127 (default 0, piano)")
    p.add_argument("--musicxml", metavar="PATH", default=None, help="also write MusicXML")
    p.set_defaults(func=cmd_sonify)


def turtle_geometry(args, links: bool = False):
    """(model, geometry, what was interpreted) for the command-line arguments."""
    model = load(Path(args.file))
    if model.kind != "lsys":
        raise UsageError(f"{args.file}: the turtle commands read .lsys programs")
    for w in (*model.warnings, *check_program(model)):
        print(w.format(), file=sys.stderr)
    turtle = Turtle.for_model(model, angle=args.angle, length=args.length)
    if args.time is not None:
        if args.time < 0:
            raise UsageError("--time must be 0 or more")
        anim = TurtleAnimation(model, turtle, seed=args.seed)
        return model, anim.frame(args.time, links=links), f"time {args.time:g}"
    n = steps_of(model, args.n)
    if args.max_work is not None and args.max_work < STEP_COST:
        raise UsageError(f"--max-work must be at least {STEP_COST:,} (one step)")
    word = derive(model, n, args.seed, work_limit=args.max_work)
    return model, turtle.interpret(word, links=links), f"derivation {n} ({plural(len(word), 'module')})"


def cmd_geometry(args) -> int:
    check_paths([args.file], [(args.output, "OBJ file")])
    _model, geometry, what = turtle_geometry(args)
    counts = write_obj(geometry, args.output)
    lo, hi = geometry.bounds()
    box = " to ".join("(" + ", ".join(f"{v:.4g}" for v in c) + ")" for c in (lo, hi))
    print(f"wrote {args.output} (OBJ): {plural(counts.vertices, 'vertex', 'vertices')}, "
          f"{plural(counts.faces, 'face')}, {plural(counts.lines, 'line')}")
    print(f"{what}: {plural(len(geometry.lines), 'line')}, {plural(len(geometry.cylinders), 'cylinder')}, "
          f"{plural(len(geometry.primitives), 'primitive')}; bounds {box}")
    if not (len(geometry.lines) or len(geometry.cylinders) or len(geometry.primitives)):
        # an empty OBJ with a zero exit status looked like success: say why it is empty
        print(f"lsys-studio geometry: warning: {args.file} draws nothing at {what.split(' (')[0]}: its word has no "
              "turtle commands (F f + - & ^ \\ / | and so on; docs/turtle.md)", file=sys.stderr)
    return 0


def cmd_sonify(args) -> int:
    if not 0 <= args.program <= 127:
        raise UsageError("--program must be 0-127")

    if not MIN_BPM <= args.tempo <= MAX_BPM:
        raise UsageError(f"--tempo must be {MIN_BPM:g}-{MAX_BPM:g} beats per minute")
    key, pitch_range = parse_key(args.key), parse_range(args.pitch_range)
    check_paths([args.file], [(args.output, "MIDI file"), (args.musicxml, "MusicXML file")])
    _model, geometry, what = turtle_geometry(args, links=True)
    perf = sonify_performance(geometry, title=Path(args.file).stem, bpm=args.tempo, program=args.program,
                              key=key, mapping=args.map, pitch_range=pitch_range,
                              beats_per_step=args.beats_per_step)
    with output_group():  # both files, or neither
        written = [write_midi(perf, args.output)]
        if args.musicxml:
            written.append(write_musicxml(perf, args.musicxml))
    for path in written:
        print(f"wrote {path}")
    print(f"{what}: {plural(len(geometry.path), 'move')} -> {plural(len(perf.notes()), 'note')} ({args.map} map, "
          f"{key.tonic_name} {key.mode}, {args.pitch_range}), {perf.end_beats:g} beats")
    return 0

