"""Temporary files of atomic writes (issue 20, part 2): a killed writer's are removed by the next write of
the same file, a live writer's never; an output group commits all its files or none."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from lsys_studio.export.atomic import atomic_write, output_group, remove_stale_temporaries

REPO = Path(__file__).resolve().parents[2]
WRITER = """
import os, signal, sys, time
from lsys_studio.export.atomic import atomic_write
with atomic_write(sys.argv[1]) as f:
    f.write(b"half")
    f.flush()
    print("writing", flush=True)
    if sys.argv[2] == "kill":
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(60)
"""


def writer(target: Path, how: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(target), how], stdout=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONPATH=str(REPO)))
    assert proc.stdout.readline().strip() == "writing"
    return proc


def hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_a_killed_writers_temporary_is_removed_by_the_next_write(tmp_path):
    target = tmp_path / "out.mid"
    writer(target, "kill").wait(30)
    assert len(hidden(tmp_path)) == 1
    with atomic_write(target) as f:
        f.write(b"new")
    assert hidden(tmp_path) == [] and target.read_bytes() == b"new"


def test_a_live_writers_temporary_is_left_alone(tmp_path):
    target = tmp_path / "out.mid"
    proc = writer(target, "sleep")
    try:
        live = hidden(tmp_path)
        assert remove_stale_temporaries(target) == 0
        with atomic_write(target) as f:
            f.write(b"mine")
        assert hidden(tmp_path) == live and (tmp_path / live[0]).read_bytes() == b"half"
    finally:
        proc.kill()
        proc.wait(30)
    assert remove_stale_temporaries(target) == 1 and hidden(tmp_path) == []


def test_an_output_group_commits_all_or_nothing(tmp_path):
    a, b = tmp_path / "a.mid", tmp_path / "b.musicxml"
    a.write_bytes(b"old")
    with pytest.raises(RuntimeError), output_group():
        with atomic_write(a) as f:
            f.write(b"new a")
        assert a.read_bytes() == b"old"  # not yet: the group has not ended
        raise RuntimeError("the second file failed")
    assert a.read_bytes() == b"old" and not b.exists() and hidden(tmp_path) == []
    with output_group():
        for path in (a, b):
            with atomic_write(path) as f:
                f.write(b"new")
    assert a.read_bytes() == b.read_bytes() == b"new" and hidden(tmp_path) == []
