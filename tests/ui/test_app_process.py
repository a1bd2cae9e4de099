"""The real application in its own process: ``lsys-studio gui FILE`` shows its window within 3 s, and
after a SIGKILL in the middle of an edit the next start offers the unsaved edit back.

The tests drive the process as a user would, through the X server: xdotool finds windows and types.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

LSYS_STUDIO = Path(sys.executable).with_name("lsys-studio")


def xdotool(*args: str, timeout: float = 10) -> str:
    exe = shutil.which("xdotool")
    if exe is None:
        pytest.fail("`xdotool` not found: run `make test` (scripts/install-system-deps.sh installs it)",
                    pytrace=False)
    return subprocess.run([exe, *args], capture_output=True, text=True, timeout=timeout).stdout.strip()


def wait_window(name: str, proc: subprocess.Popen, timeout: float = 15) -> tuple[str, float]:
    """(X window id, seconds waited) of the first visible window whose title matches ``name``."""
    start = time.monotonic()
    while time.monotonic() - start < timeout:
        found = xdotool("search", "--onlyvisible", "--name", name)
        if found:
            return found.split()[0], time.monotonic() - start
        if proc.poll() is not None:
            out = proc.stdout.read() if proc.stdout else ""
            pytest.fail(f"lsys-studio exited with {proc.returncode} before showing {name!r}:\n{out}")
        time.sleep(0.02)
    pytest.fail(f"no window {name!r} within {timeout} s")


def wait_for(condition, timeout: float = 15, what: str = "") -> None:
    start = time.monotonic()
    while time.monotonic() - start < timeout:
        if condition():
            return
        time.sleep(0.05)
    pytest.fail(f"timed out waiting for {what}")


@pytest.fixture
def studio(xvfb_display, jack_server, tmp_path):
    """``start(path)`` runs ``lsys-studio gui path`` with a settings file of its own."""
    from ui.settings import Settings

    config = tmp_path / "config"
    settings = Settings(config / "settings.ini")
    settings.autosave_seconds = 0.3
    settings.sync()
    procs: list[subprocess.Popen] = []
    env = dict(os.environ, QT_QPA_PLATFORM="xcb")

    def start(path: Path) -> subprocess.Popen:
        proc = subprocess.Popen([str(LSYS_STUDIO), "gui", str(path), "--settings", str(config / "settings.ini")],
                                env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True)
        procs.append(proc)
        return proc

    start.config = config
    yield start
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
        proc.wait(10)


def test_the_window_appears_within_3_seconds_of_lsys_studio_gui(studio, gui, tmp_path, run_queue_wait):
    example = gui.example_piece()
    path = tmp_path / example.name
    shutil.copy(example, path)
    times, waits = [], []
    for _ in range(2):  # the first start also warms the disk cache; both must be in time
        proc = studio(path)
        _wid, seconds = wait_window(path.name, proc)
        times.append(seconds)
        waits.append(run_queue_wait(proc.pid))  # time the kernel kept it off the CPU for other work
        proc.kill()
        proc.wait(10)
    print(f"\nwindow shown after {', '.join(f'{t:.2f}' for t in times)} s "
          f"(of which waiting for a CPU: {', '.join(f'{w:.2f}' for w in waits)} s)")
    assert max(t - w for t, w in zip(times, waits, strict=True)) < 3.0


def test_killing_the_app_mid_edit_and_restarting_offers_the_edit_back(studio, gui, tmp_path):
    path = tmp_path / "tune.lsys"
    shutil.copy(gui.grammars / "default.lsys", path)
    original = path.read_text()
    proc = studio(path)
    wid, _ = wait_window("tune.lsys", proc)
    time.sleep(0.5)  # let the first text check settle
    xdotool("windowfocus", "--sync", wid)
    xdotool("type", "--delay", "20", "// kept edit")
    xdotool("key", "Return")
    recovery = studio.config / "recovery"

    def autosaved() -> bool:
        return any("// kept edit" in f.read_text() for f in recovery.glob("*.json")) if recovery.is_dir() else False

    wait_for(autosaved, what="the autosave of the unsaved edit")
    assert path.read_text() == original  # never saved
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(10)

    proc = studio(path)
    box, _ = wait_window("recover unsaved work", proc)
    xdotool("windowfocus", "--sync", box)
    xdotool("key", "Return")  # Restore is the default button
    main, _ = wait_window(r"tune\.lsys\*", proc)  # the window now holds unsaved (restored) work
    xdotool("windowfocus", "--sync", main)
    xdotool("key", "ctrl+s")
    wait_for(lambda: "// kept edit" in path.read_text(), what="the restored edit to be saved")
    assert path.read_text().replace("// kept edit\n", "", 1) == original
    wait_for(lambda: not list(recovery.glob("*.json")), what="the recovery file to be cleared after saving")
