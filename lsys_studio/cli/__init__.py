"""The ``lsys-studio`` command line: one sub-command module per family, registered below.

Exit codes: 0 success, 1 a problem in a program (printed as ``file:line:col: error: ...``),
2 bad usage (unknown option, missing file).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ..errors import LSysError, SourceError, UsageError

__all__ = ["main", "COMMAND_MODULES"]

# Each module defines ``register(subparsers)``; add a line here to add a family of commands.
COMMAND_MODULES = [
    "lsys_studio.cli.core",
    "lsys_studio.cli.cells",
    "lsys_studio.cli.render",
    "lsys_studio.cli.play",
    "lsys_studio.cli.gui",
    "lsys_studio.cli.evolve",
    "lsys_studio.cli.turtle",
    "lsys_studio.cli.markov",
]


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    parser = argparse.ArgumentParser(
        prog="lsys-studio",
        description="Grow music and form from L-systems and developmental cell programs.")
    parser.add_argument("--version", action="version", version=f"lsys-studio {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ImportError as exc:  # a family whose optional parts are missing must not break the rest
            print(f"lsys-studio: commands in {name} unavailable: {exc}", file=sys.stderr)
            continue
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except SourceError as exc:
        for d in exc.diagnostics:
            print(d.format(), file=sys.stderr)
        return 1
    except UsageError as exc:
        print(f"lsys-studio {args.command}: {exc}", file=sys.stderr)
        return 2
    except LSysError as exc:
        print(f"lsys-studio {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
