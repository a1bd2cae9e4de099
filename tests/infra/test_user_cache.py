"""lsys_studio/cache.py, the per-user cache folder: where it is, whole-or-nothing entries, a bounded read, and
the oldest entries removed beyond the number kept (a lifetime of edited cell programs stays a few MB)."""

from __future__ import annotations

import os

from lsys_studio import cache


def test_the_folder_is_the_environment_s_or_none_when_off(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.ENV, str(tmp_path / "c"))
    assert cache.folder("kind") == tmp_path / "c" / "kind" and (tmp_path / "c" / "kind").is_dir()
    for off in ("off", "", "0"):
        monkeypatch.setenv(cache.ENV, off)
        assert cache.folder("kind") is None
    monkeypatch.delenv(cache.ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.folder("kind") == tmp_path / "xdg" / "lsys-studio" / "kind"


def test_a_folder_that_cannot_be_made_means_no_cache(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(cache.ENV, str(blocker))
    assert cache.folder("kind") is None


def test_digest_tells_lists_apart_that_join_alike():
    assert cache.digest("ab", "c") != cache.digest("a", "bc")
    assert cache.digest("ab", "c") == cache.digest(b"ab", b"c")
    assert len(cache.digest("x")) == 32


def test_an_entry_is_written_whole_and_a_large_one_is_not_read(tmp_path, monkeypatch):
    entry = tmp_path / "e.json"
    assert cache.read(entry) is None
    assert cache.write(entry, b"[1, 2]") and cache.read(entry) == b"[1, 2]"
    assert [p.name for p in tmp_path.iterdir()] == ["e.json"]  # no temporary left beside it
    monkeypatch.setattr(cache, "MAX_ENTRY_BYTES", 3)
    assert cache.read(entry) is None
    assert not cache.write(tmp_path / "missing" / "e.json", b"x")  # an unwritable place is no entry, no error


def test_prune_keeps_the_newest_and_removes_numba_s_files_of_the_others(tmp_path):
    (tmp_path / "__pycache__").mkdir()
    for i in range(5):
        (tmp_path / f"k_{i}.py").write_text("x")
        (tmp_path / "__pycache__" / f"k_{i}._vk-12.py311.nbi").write_text("x")
        os.utime(tmp_path / f"k_{i}.py", (1000 + i, 1000 + i))
    cache.prune(tmp_path, "k_*.py", keep=2)
    assert sorted(p.name for p in tmp_path.glob("k_*.py")) == ["k_3.py", "k_4.py"]
    assert sorted(p.name for p in (tmp_path / "__pycache__").iterdir()) == ["k_3._vk-12.py311.nbi",
                                                                          "k_4._vk-12.py311.nbi"]


def test_the_lock_is_taken_and_given_back(tmp_path):
    with cache.locked(tmp_path):
        pass
    with cache.locked(tmp_path):  # released: taken again at once
        pass
