"""Shared fixtures for the whole test suite: real services, started for real.

* ``jack_server`` (session): a JACK server on the dummy driver (no sound card needed), private to this test
  run. ``JACK_DEFAULT_SERVER`` points at it, so python-rtmidi (``rtmidi.API_UNIX_JACK``), mido and JACK-Client
  find it without being told its name. Yields a :class:`JackServer` (``.name``, ``.sample_rate``, ``.period``).
* ``xvfb_display`` (session): a virtual X screen (1600x1000x24) with ``DISPLAY``, ``QT_QPA_PLATFORM=xcb`` and
  ``LIBGL_ALWAYS_SOFTWARE=1`` set. Yields the display string, e.g. ``":3"``. pytest-qt's ``qapp``/``qtbot``
  start it automatically (``qapp_args`` below depends on it), so GUI tests just use ``qtbot``.
* ``artifacts_dir``: ``<repo>/artifacts/`` (gitignored) for screenshots, rendered audio, MusicXML, ...

A missing program is a test *failure*, never a skip: the message says to run ``make test``, which installs
the system packages (``scripts/install-system-deps.sh``) when run as root.
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pytest
from support.paths import REPO

#: Shared fixtures of the test packages (tests/support; pytest's ``pythonpath`` puts tests/ on the path).
pytest_plugins = ["support.cells", "support.timed", "support.turtle", "support.render", "support.jack_fixtures", "support.live"]

REPO_ROOT = REPO
_INSTALL_HINT = "run `make test` (as root it installs system packages via scripts/install-system-deps.sh)"


def _require(program: str) -> str:
    path = shutil.which(program)
    if path is None:
        pytest.fail(f"`{program}` not found on PATH: {_INSTALL_HINT}", pytrace=False)
    return path


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """Ask the kernel to SIGTERM the child if pytest dies (timeout, Ctrl-C), so no server is left behind."""
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # 1 == PR_SET_PDEATHSIG


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _tail(path: Path, lines: int = 20) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return "(no log)"


@dataclass(frozen=True)
class JackServer:
    name: str  # JACK server name (also in os.environ["JACK_DEFAULT_SERVER"])
    sample_rate: int  # frames per second
    period: int  # frames per period: MIDI leaves at period boundaries, so jitter >= period / sample_rate
    log: Path  # jackd's stdout+stderr

    @property
    def period_seconds(self) -> float:
        return self.period / self.sample_rate

    def xruns(self) -> int:
        """JACK cycles that went wrong so far: a client that did not finish its cycle, or the (dummy)
        driver itself waking a period or more late ("Process XRun = N usec"; a few microseconds of timer
        jitter are routine and harmless). Either can lose that cycle's MIDI whatever the code under
        test does."""
        text = self.log.read_text(errors="replace")
        late = [int(m) for m in re.findall(r"Process XRun = (\d+) usec", text)]
        return text.count("was not finished") + sum(us >= self.period_seconds * 1e6 for us in late)


def _clear_stale_jack_registry() -> None:
    """jackd2 keeps at most 8 server slots in /dev/shm and frees a dead server's slot only when a server
    of the same name starts again; runs that were killed leave theirs behind ("Too many servers already
    active"). When no jackd is running at all, every entry there is stale and is removed."""
    for comm in Path("/proc").glob("[0-9]*/comm"):
        try:
            if comm.read_text().strip() == "jackd":
                return
        except OSError:
            continue
    for entry in Path("/dev/shm").glob("jack*"):
        try:
            entry.unlink()
        except (IsADirectoryError, PermissionError):
            pass
        except FileNotFoundError:
            pass


@contextmanager
def _jackd(log: Path, name: str, rate: int, period: int, *server_options: str) -> Iterator[JackServer]:
    """A private ``jackd -d dummy`` named ``name`` (with ``server_options``, e.g. ``-S``), once it takes clients."""
    jackd = _require("jackd")
    jack_lsp = _require("jack_lsp")
    with log.open("wb") as out:
        proc = subprocess.Popen(
            [jackd, "-n", name, *server_options, "-d", "dummy", "-r", str(rate), "-p", str(period)],
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
            preexec_fn=_die_with_parent,
        )
    try:
        deadline = time.monotonic() + 15
        while True:
            if proc.poll() is not None:
                pytest.fail(f"jackd exited with {proc.returncode}:\n{_tail(log)}", pytrace=False)
            probe = subprocess.run([jack_lsp, "-s", name], capture_output=True, timeout=10)
            if probe.returncode == 0:
                break
            if time.monotonic() > deadline:
                pytest.fail(f"jackd '{name}' accepted no client within 15 s:\n{_tail(log)}", pytrace=False)
            time.sleep(0.1)
        yield JackServer(name=name, sample_rate=rate, period=period, log=log)
    finally:
        _stop(proc)
        for sem in Path("/dev/shm").glob(f"jack_sem.*_{name}_*"):  # jackd2 leaves its clients' semaphores
            sem.unlink(missing_ok=True)


@pytest.fixture(scope="session")
def jack_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[JackServer]:
    name, rate, period = f"lsys-test-{os.getpid()}", 48000, 64
    _clear_stale_jack_registry()
    log = tmp_path_factory.mktemp("jack") / "jackd.log"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("JACK_DEFAULT_SERVER", name)
        mp.setenv("JACK_NO_AUDIO_RESERVATION", "1")
        mp.setenv("JACK_NO_START_SERVER", "1")  # a client must never spawn a stray server of its own
        with _jackd(log, name, rate, period) as server:
            yield server


@pytest.fixture
def jack_sync_server(jack_server: JackServer, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[JackServer]:
    """A second dummy server in synchronous mode (``jackd -S``: it waits for every client before the next
    cycle, so a late client makes a cycle late instead of losing its MIDI), the default server for this test."""
    name = f"lsys-sync-{os.getpid()}"
    with _jackd(tmp_path / "jackd-sync.log", name, jack_server.sample_rate, jack_server.period, "-S") as server:
        monkeypatch.setenv("JACK_DEFAULT_SERVER", name)
        yield server


@pytest.fixture(scope="session")
def xvfb_display(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    xvfb = _require("Xvfb")
    log = tmp_path_factory.mktemp("xvfb") / "xvfb.log"
    # -displayfd: Xvfb picks the first free display number itself and writes it to the pipe, so parallel
    # test runs on one machine never race for a number.
    read_fd, write_fd = os.pipe()
    with log.open("wb") as out:
        proc = subprocess.Popen(
            [xvfb, "-displayfd", str(write_fd), "-screen", "0", "1600x1000x24", "-nolisten", "tcp"],
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
            pass_fds=(write_fd,),
            preexec_fn=_die_with_parent,
        )
    os.close(write_fd)
    try:
        with os.fdopen(read_fd, "rb") as pipe:
            number = pipe.readline().strip().decode()  # EOF (b"") if Xvfb dies first
        if not number.isdigit():
            pytest.fail(f"Xvfb did not start:\n{_tail(log)}", pytrace=False)
        display = f":{number}"
        runtime_dir = tmp_path_factory.mktemp("xdg-runtime")
        runtime_dir.chmod(0o700)
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("DISPLAY", display)
            mp.setenv("QT_QPA_PLATFORM", "xcb")
            mp.setenv("LIBGL_ALWAYS_SOFTWARE", "1")
            mp.setenv("XDG_RUNTIME_DIR", str(runtime_dir))  # silences Qt's "XDG_RUNTIME_DIR not set"
            yield display
    finally:
        _stop(proc)


@pytest.fixture(scope="session")
def qapp_args(xvfb_display: str, pytestconfig: pytest.Config) -> list[str]:
    """Override of pytest-qt's fixture: any test using ``qapp``/``qtbot`` gets the Xvfb screen first."""
    return [pytestconfig.getini("qt_qapp_name")]


@pytest.fixture
def artifacts_dir() -> Path:
    path = REPO_ROOT / "artifacts"
    path.mkdir(exist_ok=True)
    return path


@pytest.hookimpl(trylast=True)
def pytest_runtest_teardown(item: pytest.Item) -> None:
    """Qt fixes its platform once per process: a test that makes the QApplication without the Xvfb
    screen (e.g. offscreen) would silently turn every later GUI test into an offscreen one."""
    widgets = sys.modules.get("PySide6.QtWidgets")
    app = widgets.QApplication.instance() if widgets else None
    if app is not None and app.platformName() != "xcb":
        pytest.fail(f"{item.nodeid} created the QApplication on the {app.platformName()!r} platform; "
                    "GUI tests need the Xvfb screen (use the qapp/qtbot fixtures, or a child process)",
                    pytrace=False)



def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """A test process that has not exited two minutes after its session ended is stuck in some thread's or
    library's teardown (seen once after a 3D-view test): print every thread's stack, so the hang is found,
    and exit with the session's own status instead of holding CI until its time limit."""
    import faulthandler
    import threading

    if hasattr(session.config, "workerinput"):
        return  # an xdist worker waits for its controller after its session: only the controller is watched

    def stuck() -> None:
        time.sleep(120)
        print("\npytest: the process did not exit 120 s after the session ended; its threads:", file=sys.stderr,
              flush=True)
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        os._exit(int(exitstatus))

    threading.Thread(target=stuck, name="exit-watchdog", daemon=True).start()
