"""``markov learn``: learn a Markov model of melodies and write it as a stochastic ``.lsys`` program.

``lsys-studio markov learn INPUT... --order N [--part NAME] [--smooth P] [--durations] -o out.lsys``;
INPUT is a MIDI file, a MusicXML file or a music21 corpus name (``bach/bwv66.6``). It prints the
model's size and its transient/absorbing/recurrent report, then ``lsys-studio render out.lsys`` plays it.
"""

from __future__ import annotations

import sys
from pathlib import Path

from lsys_studio.cli import plural
from lsys_studio.errors import UsageError
from lsys_studio.export.atomic import check_paths

__all__ = ["register", "cmd_learn"]


def register(sub) -> None:
    p = sub.add_parser("markov", help="Markov models learned from music, written as stochastic L-systems")
    msub = p.add_subparsers(dest="markov_command", metavar="ACTION")
    q = msub.add_parser("learn", help="learn an N-th order model from MIDI, MusicXML or corpus pieces",
                        description="Learn an N-th order Markov model of melodies from MIDI, MusicXML or "
                                    "music21 corpus pieces and write it as a stochastic .lsys program.")
    q.add_argument("inputs", nargs="+", metavar="INPUT",
                   help="a .mid or MusicXML file, or a music21 corpus piece such as bach/bwv66.6")
    q.add_argument("--order", type=int, default=1, help="how many notes before the next one it looks at (default 1)")
    q.add_argument("--part", default=None, help="the part (name or number from 1) to learn; default the first")
    q.add_argument("--smooth", type=float, default=0.0,
                   help="probability given to each unseen transition (rows still sum to 1); default 0")
    q.add_argument("--durations", action="store_true", help="learn each note's duration with its pitch")
    q.add_argument("--seed", type=int, default=1, help="the program's random seed (default 1)")
    q.add_argument("--steps", type=int, default=None, help="derivation steps the program plays (default 4x the input)")
    q.add_argument("-o", "--output", required=True, metavar="OUT.lsys", help="the .lsys program to write")
    q.set_defaults(func=cmd_learn)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def cmd_learn(args) -> int:
    from lsys_studio.export.atomic import atomic_write
    from lsys_studio.lang.loader import load
    from lsys_studio.music.markov import _MIDI_EXT, _XML_EXT, learn  # the file kinds markov reads

    if args.order < 1:
        raise UsageError("--order must be 1 or more")
    check_paths([n for n in args.inputs if Path(n).exists()], [(args.output, ".lsys program")])
    for name in args.inputs:  # a corpus name (bach/bwv66.6) is no file; a .mid or MusicXML name must be one
        if Path(name).is_dir():
            raise UsageError(f"{name} is a folder, not a music file")
        if Path(name).suffix.lower() in (*_MIDI_EXT, *_XML_EXT) and not Path(name).exists():
            raise UsageError(f"{name} does not exist")
    model = learn(args.inputs, args.order, smooth=args.smooth, part=args.part, durations=args.durations)
    text = model.to_lsys(seed=args.seed, steps=args.steps)
    load(text)  # the program must parse: a failure here is a bug, reported as one
    with atomic_write(args.output, "w", encoding="utf-8") as f:
        f.write(text)
    contexts = len(model.contexts())
    print(f"learned an order-{model.order} model from {model.source}: {plural(model.notes, 'note')}, "
          f"{plural(model.phrases, 'phrase')}, {plural(len(model.alphabet), 'symbol')}, {plural(contexts, 'context')}")
    for line in model.report().lines():
        print(f"  {line}")
    print(f"wrote {args.output} (render it: lsys-studio render {args.output} -o out.mid)", file=sys.stdout)
    return 0
