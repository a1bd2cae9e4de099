"""The studio's one helper for work off the GUI thread: a worker thread whose results come back as a signal.

``Worker.submit(name, fn, *args)`` runs ``fn(*args)`` in the worker's thread (jobs run one at a time, in
order; ``threads=N`` lets N run at once, for checks that must not wait behind a slow one) and emits ``done(name, result)`` queued onto the GUI thread; a job that raises hands back its
exception as the result (an unexpected one is printed first), so the GUI reports it and never crashes. A
worker made with ``shared=`` uses one thread per name for the whole process (the library of programs).
"""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

from PySide6.QtCore import QObject, Signal

from lsys_studio.errors import LSysError

__all__ = ["Worker"]

_SHARED: dict[str, ThreadPoolExecutor] = {}
_SHARED_LOCK = threading.Lock()


class Worker(QObject):
    """One background thread named ``name``; ``done(job name, result or exception)`` on the GUI thread."""

    done = Signal(str, object)

    def __init__(self, name: str, parent: QObject | None = None, *, shared: bool = False,
                 threads: int = 1) -> None:
        super().__init__(parent)
        if shared:
            with _SHARED_LOCK:
                pool = _SHARED.get(name)
                if pool is None:
                    pool = _SHARED[name] = ThreadPoolExecutor(1, thread_name_prefix=name)
        else:
            pool = ThreadPoolExecutor(threads, thread_name_prefix=name)
        self._pool, self._shared = pool, shared
        self.jobs = 0  # submitted and not yet reported (counted down before other slots of ``done`` run)
        self._last: Future | None = None
        self.done.connect(self._count)

    def submit(self, name: str, fn: Callable[..., Any], *args: Any) -> Future | None:
        """Run ``fn(*args)`` in the thread; ``done(name, result)`` follows (None once shut down)."""
        self.jobs += 1

        def run() -> None:
            try:
                result = fn(*args)
            except LSysError as exc:  # the engine's own, located errors: reported as they are
                result = exc
            except Exception as exc:  # noqa: BLE001 - reported in the GUI, never a crash
                traceback.print_exc()
                result = exc
            try:
                self.done.emit(name, result)
            except RuntimeError:  # the window that asked was closed meanwhile
                pass

        try:
            self._last = self._pool.submit(run)
        except RuntimeError:  # shut down: the window is closing
            self.jobs -= 1
            return None
        return self._last

    def _count(self, _name: str, _result: object) -> None:
        self.jobs = max(0, self.jobs - 1)

    def wait(self, timeout: float | None = None) -> None:
        """Block until the jobs submitted so far have run (tests, exit)."""
        last = self._last
        if last is not None:
            try:
                last.result(timeout)
            except Exception:  # noqa: BLE001, S110 - the job's own failure was reported through ``done``
                pass

    def shutdown(self, wait: bool = False) -> None:
        """No more jobs; ``wait`` for the running one (a shared thread stays for the other users)."""
        if not self._shared:
            self._pool.shutdown(wait=wait, cancel_futures=True)
