"""A render stopped by a signal leaves no hidden temporary file (issue 20, part 2): SIGTERM ends it cleanly
(exit 143, a message, no partial or temporary file, an older output untouched); after SIGKILL, which no
program can handle, the next render of the same files removes the stale temporaries."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
# long enough to be caught while writing: about 1,600 notes of MusicXML
PROGRAM = "set steps = 13;\naxiom: C;\nC -> C D;\nD -> C;\n"


def hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def start_render(folder: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen([sys.executable, "-m", "lsys_studio.cli", "render", "big.lsys", "-o", "big.mid",
                             "--musicxml", "big.musicxml"], cwd=folder, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def while_writing(proc: subprocess.Popen, folder: Path, timeout: float = 120.0) -> list[str]:
    """Wait until the render has a temporary file open (it is writing), return their names."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        names = hidden(folder)
        if names:
            return names
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.002)
    raise AssertionError("the render never started writing")


def test_sigterm_while_writing_exits_cleanly_and_leaves_nothing(tmp_path):
    (tmp_path / "big.lsys").write_text(PROGRAM)
    (tmp_path / "big.mid").write_bytes(b"old")
    proc = start_render(tmp_path)
    assert while_writing(proc, tmp_path)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, (proc.returncode, err)
    assert "terminated by SIGTERM" in err and "Traceback" not in err
    assert hidden(tmp_path) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.lsys", "big.mid"]
    assert (tmp_path / "big.mid").read_bytes() == b"old"


def test_after_sigkill_the_next_render_removes_the_stale_temporaries(tmp_path):
    (tmp_path / "big.lsys").write_text(PROGRAM)
    proc = start_render(tmp_path)
    while_writing(proc, tmp_path)
    proc.kill()
    proc.communicate(timeout=60)
    left = hidden(tmp_path)
    assert left  # SIGKILL cannot be handled: the killed writer's temporaries are there
    (tmp_path / "big.lsys").write_text("set steps = 2;\naxiom: C;\nC -> C D;\nD -> C;\n")
    done = subprocess.run([sys.executable, "-m", "lsys_studio.cli", "render", "big.lsys", "-o", "big.mid",
                           "--musicxml", "big.musicxml"], cwd=tmp_path, env=dict(os.environ, PYTHONPATH=str(REPO)),
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert hidden(tmp_path) == [], left
