"""The worker process of :class:`~lsys_studio.evolve.offspring.RenderPool`: ``python -m lsys_studio.evolve.worker
IN_FD OUT_FD`` develops one child at a time, read from IN_FD and answered on OUT_FD, until EOF."""

from __future__ import annotations

import ctypes
import signal
import sys
from multiprocessing.connection import Connection

__all__ = ["serve", "main"]


def serve(inbox: Connection, outbox: Connection) -> None:
    """Receive (index, task, options), send back (index, phenotype), until EOF or ``None``."""
    # lazy on purpose: main() sets the parent-death signal before this import (the whole engine, numpy, lark),
    # so a parent that dies while its workers start up takes them with it
    from lsys_studio.evolve.offspring import _READY, Phenotype, RenderOptions, RenderTask, develop_child

    develop_child(RenderTask("axiom: C;\n"), RenderOptions())  # warm up: imports, parser tables
    outbox.send(_READY)
    while True:
        try:
            msg = inbox.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        index, task, options = msg
        try:
            result = develop_child(task, options, alarm=options.alarm).packed()
        except Exception as exc:  # a bug must not end the worker silently: report it as a drop
            result = Phenotype(False, f"error: internal {type(exc).__name__}: {exc}")
        outbox.send((index, result))


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    try:  # Linux: die with the parent even in the middle of a runaway child
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C goes to the parent, which stops us
    serve(Connection(int(args[0]), writable=False), Connection(int(args[1]), readable=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
