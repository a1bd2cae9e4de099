"""Issue 20 §4-5: ``markov learn`` on hostile or odd files ends with a clean message (main raised
ZeroDivisionError, MemoryError, AttributeError, wrote a program that failed its own parse, or learnt
drums as a melody without a word, and unpacked a zip bomb)."""

from __future__ import annotations

import struct
import zipfile

import mido

from lsys_studio.cli import main
from lsys_studio.lang.loader import load


def _song(path, ticks_per_beat: int = 480, channel: int = 0, division: int | None = None):
    mid = mido.MidiFile(ticks_per_beat=ticks_per_beat)
    track = mido.MidiTrack()
    mid.tracks.append(track)
    for n in (60, 62, 64, 65, 67, 60):
        track.append(mido.Message("note_on", note=n, velocity=64, time=0, channel=channel))
        track.append(mido.Message("note_off", note=n, velocity=0, time=ticks_per_beat // 2, channel=channel))
    mid.save(path)
    if division is not None:  # a header mido will not write: patch the division field
        data = bytearray(path.read_bytes())
        data[12:14] = struct.pack(">H", division)
        path.write_bytes(bytes(data))
    return path


def _learn(capsys, *args) -> tuple[int, str]:
    code = main(["markov", "learn", *map(str, args)])
    return code, capsys.readouterr().err


def test_division_zero_with_durations_is_refused(tmp_path, capsys):
    code, err = _learn(capsys, _song(tmp_path / "d0.mid", division=0), "--durations", "-o", tmp_path / "o.lsys")
    assert code == 2 and "time division is 0" in err


def test_smpte_division_with_durations_learns_a_program_that_parses(tmp_path, capsys):
    out = tmp_path / "o.lsys"
    code, err = _learn(capsys, _song(tmp_path / "smpte.mid", ticks_per_beat=480, division=0xE728), "--durations",
                       "-o", out)
    assert code == 0, err
    load(out)  # main wrote `equiv C4 C4_b-1;`, which its own parser refused


def test_a_bogus_header_length_is_refused_without_allocating_it(tmp_path, capsys):
    f = tmp_path / "bogus.mid"
    f.write_bytes(b"MThd" + struct.pack(">I", 0xFFFFFFF0) + b"\x00\x00\x00\x01\x01\xe0")
    code, err = _learn(capsys, f, "-o", tmp_path / "o.lsys")
    assert code == 2 and "claims 4,294,967,280 bytes" in err


def test_drum_only_midi_is_refused_with_a_word(tmp_path, capsys):
    code, err = _learn(capsys, _song(tmp_path / "drums.mid", channel=9), "-o", tmp_path / "o.lsys")
    assert code == 2 and "only drum notes (MIDI channel 10)" in err


_XML = """<?xml version="1.0" encoding="UTF-8"?>
<score-partwise version="3.1"><part-list><score-part id="P1"><part-name>Kit</part-name></score-part></part-list>
<part id="P1"><measure number="1"><attributes><divisions>1</divisions></attributes>
<note><unpitched><display-step>C</display-step><display-octave>5</display-octave></unpitched><duration>1</duration></note>
<note><pitch><step>C</step><octave>4</octave></pitch><duration>1</duration></note>
<note><pitch><step>D</step><octave>4</octave></pitch><duration>1</duration></note>
<note><pitch><step>C</step><octave>4</octave></pitch><duration>1</duration></note>
</measure></part></score-partwise>"""


def test_unpitched_musicxml_notes_are_skipped(tmp_path, capsys):
    f = tmp_path / "kit.musicxml"
    f.write_text(_XML)
    out = tmp_path / "o.lsys"
    code, err = _learn(capsys, f, "-o", out)
    assert code == 0, err
    load(out)
    text = out.read_text()
    assert "C4 -> D4" in text and "C5" not in text  # the unpitched C5 is not a note of the melody


def test_only_unpitched_notes_are_refused(tmp_path, capsys):
    f = tmp_path / "kit.musicxml"
    f.write_text(_XML.replace("<pitch><step>C</step><octave>4</octave></pitch>", "<unpitched/>")
                 .replace("<pitch><step>D</step><octave>4</octave></pitch>", "<unpitched/>"))
    code, err = _learn(capsys, f, "-o", tmp_path / "o.lsys")
    assert code == 2 and "no pitched notes" in err and "unpitched" in err


def test_an_mxl_zip_bomb_is_refused_before_unpacking(tmp_path, capsys):
    f = tmp_path / "bomb.mxl"
    with zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("META-INF/container.xml", '<container><rootfiles><rootfile full-path="s.xml"/></rootfiles>'
                                             '</container>')
        z.writestr("s.xml", _XML.replace("</score-partwise>", "<!--" + " " * (100 * 1024 * 1024) + "-->"
                                         "</score-partwise>"))
    assert f.stat().st_size < 1_000_000
    code, err = _learn(capsys, f, "-o", tmp_path / "o.lsys")
    assert code == 2 and "unpacks to" in err and "at most 33,554,432" in err
