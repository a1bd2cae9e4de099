"""Outputs never destroy inputs (issue 20, part 1): an output that is the program or music file a command
reads, or two outputs on one path, is refused before any work; several outputs are written all or none;
MusicXML of the lowest octave renders; markov learns what a file holds now, not music21's cached parse."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from lsys_studio.cli import main
from lsys_studio.export.musicxml import write_musicxml
from lsys_studio.music.events import Note, Performance, PlayerInfo

REPO = Path(__file__).resolve().parents[2]
GRAMMARS = REPO / "grammars"
PROGRAM = "set steps = 1;\naxiom: C D E;\n"


@pytest.fixture
def program(tmp_path):
    path = tmp_path / "t.lsys"
    path.write_text(PROGRAM)
    return path


def refused(capsys, argv, *words):
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    assert all(w in err for w in words), err
    assert "Traceback" not in err


def test_render_over_its_own_program_is_refused(program, capsys):
    refused(capsys, ["render", program, "-o", program], "is the input", str(program))
    assert program.read_text() == PROGRAM


@pytest.mark.parametrize("link", ["symlink", "hardlink"])
def test_the_program_under_another_name_is_refused_too(program, tmp_path, capsys, link):
    other = tmp_path / "other.mid"
    (os.symlink if link == "symlink" else os.link)(program, other)
    refused(capsys, ["render", program, "-o", other], "is the input")
    assert program.read_text() == PROGRAM


@pytest.mark.parametrize("flags", [["-o", "x.mid", "--musicxml", "x.mid"], ["-o", "x.mid", "--pianoroll", "x.mid"],
                                   ["--musicxml", "x.musicxml", "--wav", "./x.musicxml"]])
def test_two_outputs_on_one_path_are_refused_before_any_work(program, tmp_path, capsys, monkeypatch, flags):
    monkeypatch.chdir(tmp_path)
    refused(capsys, ["render", program, *flags], "goes to the same file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.lsys"]


def test_geometry_and_sonify_refuse_their_own_program(tmp_path, capsys):
    g = tmp_path / "g.lsys"
    shutil.copy(GRAMMARS / "hilbert_11_2.lsys", g)
    before = g.read_bytes()
    refused(capsys, ["geometry", g, "-n", "1", "-o", g], "is the input")
    refused(capsys, ["sonify", g, "-n", "1", "-o", g], "is the input")
    refused(capsys, ["sonify", g, "-n", "1", "-o", tmp_path / "s.mid", "--musicxml", tmp_path / "s.mid"],
            "goes to the same file")
    assert g.read_bytes() == before and not (tmp_path / "s.mid").exists()


def test_markov_learn_refuses_to_overwrite_its_music(program, tmp_path, capsys):
    mid = tmp_path / "m.mid"
    assert main(["render", str(program), "-o", str(mid)]) == 0
    before = mid.read_bytes()
    refused(capsys, ["markov", "learn", mid, "-o", mid], "is the input")
    assert mid.read_bytes() == before


def test_the_lowest_octave_renders_to_midi_and_musicxml(tmp_path, capsys):
    """The issue's repro: absN(1) raised AccidentalException after the .mid was written."""
    from music21 import converter

    src = tmp_path / "l.lsys"
    src.write_text("set steps = 0;\naxiom: absN(1) N absN(0) N absN(11) N absN(10) N;\n")
    assert main(["render", str(src), "-o", str(tmp_path / "l.mid"), "--musicxml", str(tmp_path / "l.xml")]) == 0
    score = converter.parse(str(tmp_path / "l.xml"), format="musicxml", forceSource=True)
    assert [n.pitch.midi for n in score.recurse().notes] == [1, 0, 11, 10]


def test_a_later_output_failing_leaves_no_earlier_one(program, tmp_path, capsys, monkeypatch):
    """The MIDI file is written first; the WAV step then fails (no FluidSynth on PATH): neither file may be
    left, and an existing MIDI file keeps its old content."""
    monkeypatch.setenv("PATH", str(tmp_path / "empty-bin"))
    old = tmp_path / "old.mid"
    old.write_bytes(b"old")
    for mid in (tmp_path / "x.mid", old):
        assert main(["render", str(program), "-o", str(mid), "--wav", str(tmp_path / "x.wav")]) == 1
        assert "FluidSynth" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.mid", "t.lsys"]
    assert old.read_bytes() == b"old"


def melody_file(path: Path, pitches, mtime: float | None = None) -> None:
    perf = Performance(tuple(Note(float(i), 1.0, p, player="m") for i, p in enumerate(pitches)),
                       players=(PlayerInfo("m", 1, 0),), title="tune")
    write_musicxml(perf, path)
    if mtime is not None:
        os.utime(path, (mtime, mtime))


def test_markov_learns_what_the_file_holds_now_not_a_cached_parse(tmp_path, capsys):
    tune, out = tmp_path / "tune.musicxml", tmp_path / "out.lsys"
    melody_file(tune, [60, 62, 64, 65, 67] * 8)
    assert main(["markov", "learn", str(tune), "-o", str(out)]) == 0
    assert "C4" in out.read_text() and "A4" not in out.read_text()
    other = tmp_path / "other.musicxml"  # another melody with an older modification time, as `cp -p` leaves it
    melody_file(other, [69, 71, 72, 74] * 8, mtime=os.path.getmtime(tune) - 3600)
    shutil.copy2(other, tune)
    assert main(["markov", "learn", str(tune), "-o", str(out)]) == 0
    text = out.read_text()
    assert "A4" in text and "C4" not in text
