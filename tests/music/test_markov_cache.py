"""Melodies read from a score file are kept in the per-user cache under a hash of the file's bytes (issue 12:
learning from 8 chorales took 0.73 s against 0.46 s before issue 20 stopped trusting music21's parse cache):
the same bytes are not parsed again, changed bytes always are, even with the old modification time."""

from __future__ import annotations

import os

import pytest
from music21 import corpus

from lsys_studio.music import markov


@pytest.fixture
def score(tmp_path, monkeypatch):
    monkeypatch.setenv("LSYS_STUDIO_CACHE", str(tmp_path / "cache"))
    path = tmp_path / "chorale.mxl"
    path.write_bytes(corpus.getWork("bach/bwv66.6").read_bytes())
    return path


def _no_parse(monkeypatch):
    def refuse(path):
        raise AssertionError(f"{path} parsed again")
    monkeypatch.setattr(markov, "_parse_file", refuse)


def test_the_same_file_is_not_parsed_again_and_learns_the_same_model(score, monkeypatch, tmp_path):
    first = markov.melodies_from(str(score), part=2, durations=True)
    model = markov.learn([str(score)], 2, part=2).to_lsys()
    assert len(list((tmp_path / "cache" / "melodies").glob("*.json"))) == 2  # one entry per (part, durations)
    _no_parse(monkeypatch)
    assert markov.melodies_from(str(score), part=2, durations=True) == first
    assert markov.learn([str(score)], 2, part=2).to_lsys() == model
    copy = tmp_path / "elsewhere.mxl"  # the same bytes under another name: labelled with that name
    copy.write_bytes(score.read_bytes())
    [m] = markov.melodies_from(str(copy), part=2, durations=True)
    assert m.tokens == first[0].tokens and m.source.startswith(str(copy))


def test_changed_bytes_are_read_again_even_with_the_old_modification_time(score, monkeypatch):
    before = markov.melodies_from(str(score), part=1)
    stamp = score.stat()
    score.write_bytes(corpus.getWork("bach/bwv84.5").read_bytes())
    os.utime(score, ns=(stamp.st_atime_ns, stamp.st_mtime_ns))  # as cp -p would leave it
    after = markov.melodies_from(str(score), part=1)
    assert after[0].tokens != before[0].tokens


def test_a_damaged_entry_is_read_from_the_file_again(score, tmp_path):
    first = markov.melodies_from(str(score), part=1)
    [entry] = (tmp_path / "cache" / "melodies").glob("*.json")
    entry.write_text('{"not": "melodies"')
    assert markov.melodies_from(str(score), part=1) == first


def test_with_the_cache_off_nothing_is_kept(score, monkeypatch, tmp_path):
    monkeypatch.setenv("LSYS_STUDIO_CACHE", "off")
    markov.melodies_from(str(score), part=1)
    assert not (tmp_path / "cache").exists()
