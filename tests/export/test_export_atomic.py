"""Atomic replacement: the old output survives any failure; the new one appears only when complete."""

from __future__ import annotations

import os
import stat

import pytest

from lsys_studio.export.atomic import atomic_path, atomic_write
from lsys_studio.export.midifile import write_midi
from lsys_studio.music.events import Note, Performance


def test_new_file_is_written_and_no_temporary_is_left(tmp_path):
    with atomic_write(tmp_path / "a.txt", "w", encoding="utf-8") as f:
        f.write("hello")
    assert (tmp_path / "a.txt").read_text() == "hello"
    assert os.listdir(tmp_path) == ["a.txt"]


def test_failure_while_writing_keeps_the_old_file(tmp_path):
    target = tmp_path / "out.mid"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError), atomic_write(target) as f:
        f.write(b"half of a new fi")
        raise RuntimeError("disk full")
    assert target.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["out.mid"]


def test_old_file_is_untouched_until_the_new_one_is_complete(tmp_path):
    target = tmp_path / "score.musicxml"
    target.write_text("old")
    with atomic_path(target) as tmp:
        assert tmp.endswith(".musicxml") and os.path.dirname(tmp) == str(tmp_path)
        with open(tmp, "w") as f:
            f.write("new")
        assert target.read_text() == "old"
    assert target.read_text() == "new"


def test_a_tool_that_writes_nothing_is_an_error(tmp_path):
    target = tmp_path / "out.wav"
    target.write_bytes(b"old")
    with pytest.raises(OSError, match="produced no data"), atomic_path(target):
        pass
    assert target.read_bytes() == b"old"


def test_permissions_of_a_replaced_file_are_kept(tmp_path):
    target = tmp_path / "p.mid"
    target.write_bytes(b"x")
    target.chmod(0o640)
    write_midi(Performance((Note(0, 1, 60),)), target)
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    fresh = tmp_path / "fresh.mid"
    write_midi(Performance((Note(0, 1, 60),)), fresh)
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(fresh.stat().st_mode) == 0o666 & ~umask


def test_bad_mode_is_refused(tmp_path):
    with pytest.raises(ValueError), atomic_write(tmp_path / "x", "a"):
        pass
