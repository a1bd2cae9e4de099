"""``check``, ``derive`` and ``demo``: the language-level commands."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from lsys_studio.cli.render import DEMO_PIECE, render_default
from lsys_studio.develop.budget import MAX_DERIVATION_WORK, STEP_COST
from lsys_studio.develop.engines import compile_model
from lsys_studio.develop.timed import timed_word_text
from lsys_studio.develop.word import DIGITS, MAX_DIGITS
from lsys_studio.errors import SourceError, UsageError
from lsys_studio.lang.loader import PROGRAM_SUFFIXES, load
from lsys_studio.lang.program import Program

__all__ = ["register"]

DEFAULT_COMPOSITION = Path(__file__).resolve().parents[2] / "grammars" / "default.lsys"


def register(sub) -> None:
    p = sub.add_parser("check", help="parse and validate programs; print problems or 'ok'",
                       description="Parse and validate each .lsys or .cell FILE; print its problems, or "
                                   "'FILE: ok'. Other files (README.md, notes) are skipped with a warning.")
    p.add_argument("files", nargs="+", metavar="FILE", help=".lsys or .cell programs")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("derive", help="print the word after N derivation steps",
                       description="Print an .lsys program's word after N derivation steps (or every word "
                                   "on the way, or a timed system's word at a time). For a .cell program "
                                   "use 'lsys-studio trace'.")
    p.add_argument("file", metavar="FILE", help="the .lsys program")
    p.add_argument("-n", "--steps", type=int, default=None, dest="n",
                   help="number of derivation steps (default: the program's 'set steps', else 1)")
    p.add_argument("--seed", type=int, default=None, help="random seed (overrides the program's 'seed')")
    p.add_argument("--all", action="store_true", help="print every word mu_0 ... mu_N, one per line")
    p.add_argument("--max-modules", type=int, default=None, metavar="N",
                   help="word size limit in modules (default 10,000,000)")
    p.add_argument("--max-work", type=int, default=None, metavar="N",
                   help=f"derivation budget: each step costs the modules of its word, at least {STEP_COST:,} "
                        f"(default {MAX_DERIVATION_WORK:,})")
    p.add_argument("--time", type=float, default=None, metavar="T",
                   help="timed L-systems: print the word at global time T with each module's age")
    p.add_argument("--digits", type=int, default=DIGITS, metavar="N",
                   help=f"significant digits of printed numbers, 1-{MAX_DIGITS} (default {DIGITS})")
    p.set_defaults(func=cmd_derive)

    p = sub.add_parser("demo", help="render the showcase sonata (and open it in the studio if a display exists)",
                       description="Render the showcase sonata (grammars/showcase/sonata.cell) as MIDI, "
                                   "MusicXML and (with FluidSynth) WAV, and open it in the studio if a "
                                   "display exists.")
    p.add_argument("-o", "--output", default="demo-output", metavar="DIR",
                   help="folder for the rendered files, created if needed (default: demo-output)")
    p.add_argument("--no-gui", action="store_true", help="only render, even where a display exists")
    p.set_defaults(func=cmd_demo)


def cmd_check(args) -> int:
    """Exit 0 when every program is ok, 1 when one has a problem, 2 when a file cannot be read at all.
    Files that are not programs are skipped with a warning, so ``check grammars/*`` checks the programs."""
    status, programs = 0, [n for n in args.files if Path(n).suffix in PROGRAM_SUFFIXES or Path(n).is_dir()]
    if not programs:
        raise UsageError(f"{args.files[0]}: not a program: expected .lsys or .cell")
    for name in args.files:
        if name not in programs:
            print(f"{name}: warning: skipped: not a program (expected .lsys or .cell)", file=sys.stderr)
            continue
        try:
            model = load(Path(name))
        except SourceError as exc:
            for d in exc.diagnostics:
                print(d.format(), file=sys.stderr)
            status = max(status, 1)
            continue
        except UsageError as exc:
            print(f"lsys-studio check: {exc}", file=sys.stderr)
            status = 2
            continue
        for w in model.warnings:
            print(w.format(), file=sys.stderr)
        print(f"{name}: ok")
    return status


def steps_of(model: Program, n: int | None) -> int:
    """The steps a command runs: ``n`` when given, else the program's own (:attr:`Program.steps`)."""
    if n is not None:
        if n < 0:
            raise UsageError("-n/--steps must be 0 or more")
        return n
    return model.steps


def cmd_derive(args) -> int:
    model = load(Path(args.file))
    if model.kind != "lsys":
        raise UsageError(f"{args.file}: derive reads .lsys programs; for a .cell program use "
                         f"'lsys-studio trace {args.file}' (its cells step by step) or 'lsys-studio render'")
    digits = args.digits
    if not 1 <= digits <= MAX_DIGITS:
        raise UsageError(f"--digits must be a whole number from 1 to {MAX_DIGITS}")
    if args.max_work is not None and args.max_work < STEP_COST:
        raise UsageError(f"--max-work must be at least {STEP_COST:,} (one step)")
    if args.time is not None:
        if args.time < 0:
            raise UsageError("--time must be 0 or more")
        if args.n is not None or args.all:
            raise UsageError("--time gives the word at a time; it does not combine with -n or --all")
        sys.stdout.write(timed_word_text(model, args.time, args.seed, args.max_modules, digits, args.max_work) + "\n")
        return 0
    n = steps_of(model, args.n)
    compiled = compile_model(model, args.max_modules, args.max_work)
    out = sys.stdout
    if args.all:
        for word in compiled.derivation(n, args.seed):
            out.write(word.text(digits) + "\n")
    else:
        out.write(compiled.derive(n, args.seed).text(digits) + "\n")
    return 0


def _shown(path: Path) -> str:
    """A path as a composer can find it: relative to the current folder when inside it, else absolute."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path.resolve())


def cmd_demo(args) -> int:
    """Render the showcase sonata (MIDI, MusicXML, WAV) and open it in the GUI if it can."""
    summary = render_default(args.output)
    print(f"demo: rendered the showcase sonata {_shown(DEMO_PIECE)} into "
          f"{Path(args.output).resolve()}{os.sep}")
    print(summary.text())
    if getattr(args, "no_gui", False) or not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        print("demo: no display, so the GUI was not opened (run 'lsys-studio gui FILE' on a desktop)")
        return 0
    try:  # lazy: the GUI (PySide6, a display) is optional; the other commands run headless
        from ui.app import run
    except ImportError as exc:
        print(f"demo: GUI unavailable ({exc})")
        return 0
    return int(run(str(DEMO_PIECE)) or 0)
