"""``check``, ``derive`` and ``demo``: the language-level commands."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import SourceError
from ..loader import load

__all__ = ["register"]

DEFAULT_COMPOSITION = Path(__file__).resolve().parents[2] / "grammars" / "default.lsys"


def register(sub) -> None:
    p = sub.add_parser("check", help="parse and validate programs; print problems or 'ok'")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("derive", help="print the word after N derivation steps")
    p.add_argument("file", metavar="FILE")
    p.add_argument("-n", "--steps", type=int, default=None, dest="n",
                   help="number of derivation steps (default: the program's 'set steps', else 1)")
    p.add_argument("--seed", type=int, default=None, help="random seed (overrides the program's 'seed')")
    p.add_argument("--all", action="store_true", help="print every word mu_0 ... mu_N, one per line")
    p.add_argument("--max-modules", type=int, default=None, help="word size limit (default 10,000,000)")
    p.add_argument("--time", type=float, default=None, metavar="T",
                   help="timed L-systems: print the word at global time T with each module's age")
    p.set_defaults(func=cmd_derive)

    p = sub.add_parser("demo", help="render the bundled default composition (and open the GUI if a display exists)")
    p.add_argument("-o", "--output", default="demo-output", help="folder for the rendered files")
    p.add_argument("--no-gui", action="store_true", help="only render, even where a display exists")
    p.set_defaults(func=cmd_demo)


def cmd_check(args) -> int:
    status = 0
    for name in args.files:
        try:
            model = load(Path(name))
        except SourceError as exc:
            for d in exc.diagnostics:
                print(d.format(), file=sys.stderr)
            status = 1
            continue
        for w in getattr(model, "warnings", ()):
            print(w.format(), file=sys.stderr)
        print(f"{name}: ok")
    return status


def steps_of(model, n: int | None) -> int:
    if n is not None:
        if n < 0:
            from ..errors import UsageError

            raise UsageError("-n must be 0 or more")
        return n
    return int(dict(getattr(model, "settings", ())).get("steps", 1))


def cmd_derive(args) -> int:
    model = load(Path(args.file))
    if args.time is not None:
        from ..develop.timed import timed_word_text
        from ..errors import UsageError

        if args.time < 0:
            raise UsageError("--time must be 0 or more")
        if args.n is not None or args.all:
            raise UsageError("--time gives the word at a time; it does not combine with -n or --all")
        sys.stdout.write(timed_word_text(model, args.time, args.seed, args.max_modules) + "\n")
        return 0
    n = steps_of(model, args.n)
    compiled = model.compiled(args.max_modules)
    out = sys.stdout
    if args.all:
        for word in compiled.derivation(n, args.seed):
            out.write(str(word) + "\n")
    else:
        out.write(str(compiled.derive(n, args.seed)) + "\n")
    return 0


def cmd_demo(args) -> int:
    """Render the bundled default composition (MIDI, MusicXML, WAV) and open it in the GUI if it can."""
    import os

    from .render import render_default

    summary = render_default(args.output)
    print(f"demo: rendered the bundled default composition {DEFAULT_COMPOSITION.name}")
    print(summary.text())
    if getattr(args, "no_gui", False) or not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        print("demo: no display, so the GUI was not opened (run 'lsys-studio gui FILE' on a desktop)")
        return 0
    try:
        from ui.app import run  # the GUI is optional for the engine
    except ImportError as exc:
        print(f"demo: GUI unavailable ({exc})")
        return 0
    return int(run(str(DEFAULT_COMPOSITION)) or 0)
