"""The ``lsys-studio`` command line: one sub-command module per family, registered below.

Exit codes: 0 success, 1 a problem in a program (printed as ``file:line:col: error: ...``),
2 bad usage (unknown option, missing file).
"""

from __future__ import annotations

import argparse
import errno
import importlib
import os
import sys

from lsys_studio.errors import LSysError, SourceError, UsageError

__all__ = ["main", "COMMAND_MODULES", "plural"]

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


def plural(count: int, noun: str, many: str | None = None) -> str:
    """``1 note``, ``2 notes``: a count with its noun in the right number (``many`` for irregular plurals)."""
    return f"{count:,} {noun if count == 1 else (many or noun + 's')}"


class _Commands:
    """The sub-command registry handed to each module's ``register``: a sub-command's ``--help`` starts with
    its one-line description (its ``help``) unless it gives a longer one."""

    def __init__(self, action) -> None:
        self.action = action

    def add_parser(self, name: str, **kwargs):
        kwargs.setdefault("description", kwargs.get("help"))
        return self.action.add_parser(name, **kwargs)


def _deepest(parser: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.ArgumentParser:
    """The (sub-)sub-command parser that ``args`` were parsed by, so its usage goes with its errors."""
    while True:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        chosen = getattr(args, subs[0].dest, None) if subs else None
        if chosen is None or chosen not in subs[0].choices:
            return parser
        parser = subs[0].choices[chosen]


def build_parser() -> argparse.ArgumentParser:
    from lsys_studio import __version__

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
        module.register(_Commands(sub))
    return parser


def _silence_stdout() -> None:
    """Point standard output at /dev/null so that the interpreter's last flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # argparse would blame the top-level command; the sub-command's usage is the helpful one
        _deepest(parser, args).error(f"unrecognized arguments: {' '.join(extra)}")
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # inside the try: a closed pipe or a full disk is reported here, not at exit
        return code
    except BrokenPipeError:  # `lsys-studio derive ... | head`: the reader has all it wanted
        _silence_stdout()
        return 0
    except OSError as exc:
        if exc.errno not in (errno.ENOSPC, errno.EIO, errno.EDQUOT, errno.EFBIG):
            raise
        _silence_stdout()
        print(f"lsys-studio {args.command}: cannot write the output: {exc.strerror}", file=sys.stderr)
        return 1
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
