"""MusicXML export, read back with music21 (pitches, offsets, durations, instruments, signatures,
tempo, title) and opened in MuseScore 3, whose output must carry no error or warning."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest
from music21 import chord, converter, instrument, key, meter, note, tempo

from lsys_studio.export.musicxml import write_musicxml
from lsys_studio.music.events import (
    KeySignature,
    Marker,
    Note,
    Performance,
    PlayerInfo,
    Tempo,
    TimeSignature,
)

MELODY = [60, 64, 60, 67, 60, 64, 64, 60, 67, 60, 60, 67, 60, 64, 64, 64, 64]  # the (11.2) melody


def melody(**kw) -> Performance:
    return Performance(tuple(Note(float(i), 1.0, p, player="melody") for i, p in enumerate(MELODY)),
                       title="Melody 11.2", players=(PlayerInfo("melody", 1, 0),), **kw)


def parse(tmp_path: Path, perf: Performance, name: str = "out.musicxml"):
    path = tmp_path / name
    assert write_musicxml(perf, path) == str(path)
    return converter.parse(str(path), format="musicxml", forceSource=True)


def sounding(part):
    """(offset, pitch names, quarterLength) of notes and chords after joining ties."""
    flat = part.stripTies().flatten()
    return [(float(n.offset), tuple(p.midi for p in n.pitches), float(n.quarterLength))
            for n in flat.notes]


def test_melody_pitches_onsets_durations_and_title(tmp_path):
    score = parse(tmp_path, melody())
    assert score.metadata.bestTitle == "Melody 11.2"
    assert len(score.parts) == 1
    got = sounding(score.parts[0])
    assert [p[0] for _o, p, _d in got] == MELODY
    assert [o for o, _p, _d in got] == [float(i) for i in range(17)]
    assert {d for _o, _p, d in got} == {1.0}


def test_every_part_has_the_instrument_of_its_gm_program(tmp_path):
    perf = Performance((Note(0, 1, 72, player="fl"), Note(0, 1, 43, player="vc", channel=2),
                        Note(0, 1, 36, player="kit", channel=10)),
                       players=(PlayerInfo("fl", 1, 73), PlayerInfo("vc", 2, 42), PlayerInfo("kit", 10)))
    score = parse(tmp_path, perf)
    insts = [p.getInstrument() for p in score.parts]
    assert isinstance(insts[0], instrument.Flute) and insts[0].midiProgram == 73
    assert isinstance(insts[1], instrument.Violoncello) and insts[1].midiProgram == 42
    assert insts[2].midiChannel == 9
    assert [p.partName for p in score.parts] == ["fl", "vc", "kit"]


def test_drums_are_unpitched_notes_at_drum_set_positions(tmp_path):
    kit = [Note(0, 0.5, 36, channel=10), Note(0, 0.5, 42, channel=10), Note(0.5, 0.5, 42, channel=10),
           Note(1, 0.5, 38, channel=10), Note(1.5, 0.5, 46, channel=10)]
    score = parse(tmp_path, Performance(tuple(kit)))
    part = score.parts[0]
    assert part.getInstrument().midiChannel == 9
    hits = []
    for el in part.recurse().notes:
        for u in (el.notes if hasattr(el, "notes") and el.notes else [el]):
            assert isinstance(u, note.Unpitched)
            hits.append((float(el.getOffsetInHierarchy(part)), u.displayName, u.notehead))
    assert sorted(hits) == [(0.0, "F4", "normal"), (0.0, "G5", "x"), (0.5, "G5", "x"), (1.0, "C5", "normal"),
                            (1.5, "G5", "circle-x")]


def test_key_time_signatures_and_tempo_marks(tmp_path):
    perf = Performance((Note(0, 12, 60, player="p"), TimeSignature(0, 3, 4), TimeSignature(6, 6, 8),
                        KeySignature(0, -3), KeySignature(6, 2, "minor"), Tempo(0, 72), Tempo(4.5, 132)))
    score = parse(tmp_path, perf)
    part = score.parts[0]
    sigs = [(float(t.getOffsetInHierarchy(part)), t.ratioString) for t in part.recurse().getElementsByClass(meter.TimeSignature)]
    assert sigs == [(0.0, "3/4"), (6.0, "6/8")]
    keys = [(float(k.getOffsetInHierarchy(part)), k.sharps) for k in part.recurse().getElementsByClass(key.KeySignature)]
    assert keys == [(0.0, -3), (6.0, 2)]
    assert part.recurse().getElementsByClass(key.Key)[1].mode == "minor"
    marks = [(float(m.getOffsetInHierarchy(part)), m.number) for m in part.recurse().getElementsByClass(tempo.MetronomeMark)]
    assert marks == [(0.0, 72), (4.5, 132)]


def test_notes_crossing_barlines_are_tied_and_join_back(tmp_path):
    perf = Performance((Note(3, 2, 62, player="p"), Note(5, 7, 65, player="p")))
    score = parse(tmp_path, perf)
    ties = [n.tie.type for n in score.parts[0].recurse().notes if n.tie]
    assert ties == ["start", "stop", "start", "stop"]  # 3 + 1 beats, then a dotted half and a whole
    assert sounding(score.parts[0]) == [(3.0, (62,), 2.0), (5.0, (65,), 7.0)]


def test_chords_and_overlapping_voices(tmp_path):
    perf = Performance((Note(0, 1, 60), Note(0, 1, 64), Note(0, 1, 67), Note(0, 4, 48), Note(1, 2, 62)))
    score = parse(tmp_path, perf)
    m1 = score.parts[0].getElementsByClass("Measure")[0]
    assert len(m1.voices) == 2
    chords = list(score.parts[0].recurse().getElementsByClass(chord.Chord))
    assert [tuple(p.midi for p in c.pitches) for c in chords] == [(60, 64, 67)]
    assert sorted(sounding(score.parts[0])) == [(0.0, (48,), 4.0), (0.0, (60, 64, 67), 1.0), (1.0, (62,), 2.0)]


def test_awkward_durations_come_back_quantised(tmp_path):
    perf = Performance(tuple(Note(i * 0.3, 0.3, 60 + i) for i in range(10)))
    got = sounding(parse(tmp_path, perf).parts[0])
    assert [p for _o, (p,), _d in got] == [60 + i for i in range(10)]
    for (o, _p, d), i in zip(got, range(10), strict=True):
        assert abs(o - i * 0.3) <= 1 / 16 + 1e-9
        assert abs(d - 0.3) <= 1 / 8 + 1e-9


def test_triplets_come_back_exact(tmp_path):
    perf = Performance(tuple(Note(i / 3, 1 / 3, 60 + i) for i in range(6)))
    got = sounding(parse(tmp_path, perf).parts[0])
    assert [round(o * 3) for o, _p, _d in got] == list(range(6))
    assert {round(d * 3, 6) for _o, _p, d in got} == {1.0}


def test_markers_are_written_on_the_first_part(tmp_path):
    from music21 import expressions

    perf = Performance((Note(0, 8, 60, player="a"), Note(0, 8, 48, player="b"),
                        Marker(4, "Development", "section"), Marker(6, "climax")))
    score = parse(tmp_path, perf)
    texts = [(float(e.getOffsetInHierarchy(score.parts[0])), e.content if hasattr(e, "content") else e.text)
             for e in score.parts[0].recurse().getElementsByClass((expressions.RehearsalMark, expressions.TextExpression))]
    assert sorted(texts) == [(4.0, "Development"), (6.0, "climax")]
    assert not list(score.parts[1].recurse().getElementsByClass(expressions.RehearsalMark))


# --- MuseScore 3 as a real reader ----------------------------------------------------------------

def awkward() -> Performance:
    ev = [Note(i * 0.3, 0.3, 60 + i % 12, player="a") for i in range(30)]
    ev += [Note(0.1, 2.45, 48, player="a"), Note(3.7, 1.9, 50, player="a")]
    return Performance(tuple(ev), title="Awkward durations")


def everything() -> Performance:
    ev: list = []
    ev += [Note(i * 0.5, 0.5, 72 + (i * 5) % 12, player="lead") for i in range(40)]
    ev += [Note(3.5, 1.5, 79, player="lead"), Note(8, 1 / 3, 74, player="lead"), Note(8 + 1 / 3, 2 / 3, 76, player="lead")]
    ev += [Note(float(i), 2.0, 40 + i % 7, player="bass", channel=2) for i in range(0, 24, 2)]
    ev += [Note(1.0, 3.5, 43, player="bass", channel=2)]
    ev += [Note(i * 0.25, 0.2, 36 if i % 4 == 0 else 42, player="kit", channel=10) for i in range(64)]
    ev += [Note(t, 1, p, player="pad", channel=3) for t in (0, 4, 8) for p in (60, 64, 67)]
    ev += [Note(2, 6, 55, player="pad", channel=3), Note(3, 1, 72, player="pad", channel=3)]
    ev += [Tempo(0, 96), Tempo(8, 128), TimeSignature(0, 4, 4), TimeSignature(12, 6, 8), TimeSignature(18, 5, 4),
           KeySignature(0, 3), KeySignature(12, -4, "minor"), Marker(0, "Exposition", "section"),
           Marker(12, "Development", "section")]
    players = (PlayerInfo("lead", 1, 56), PlayerInfo("bass", 2, 33), PlayerInfo("kit", 10, 0),
               PlayerInfo("pad", 3, 89))
    return Performance(tuple(ev), title="Everything at once", players=players)


SCORES = {
    "melody": melody,
    "awkward": awkward,
    "everything": everything,
    "chords": lambda: Performance(tuple(Note(t, d, p) for t, d in ((0, 1), (1, 0.5), (1.5, 2.5), (4, 3))
                                        for p in (60, 63, 67, 70)), title="Chords"),
    "overlapping voices": lambda: Performance(tuple(Note(i * 0.75, 2.25, 55 + i) for i in range(16)), title="Voices"),
    "tempo change": lambda: Performance(tuple(Note(i, 1, 65) for i in range(16)) + (Tempo(0, 60), Tempo(6, 180.5)),
                                        title="Tempo"),
    "empty": lambda: Performance((), title="Nothing"),
}

_PROBLEM = re.compile(r"error|warning|cannot|could not|failed|invalid", re.IGNORECASE)


@pytest.mark.parametrize("name", list(SCORES))
def test_musescore_opens_the_file_without_error_or_warning(name, tmp_path, artifacts_dir):
    out_dir = artifacts_dir / "musicxml"
    out_dir.mkdir(exist_ok=True)
    xml = out_dir / f"{name.replace(' ', '_')}.musicxml"
    pdf = out_dir / f"{name.replace(' ', '_')}.pdf"
    pdf.unlink(missing_ok=True)
    write_musicxml(SCORES[name](), xml)
    runtime = tmp_path / "xdg"
    runtime.mkdir(mode=0o700)
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", "XDG_RUNTIME_DIR": str(runtime)}
    done = subprocess.run(["mscore3", "-o", str(pdf), str(xml)], capture_output=True, text=True, timeout=120,
                          env=env, stdin=subprocess.DEVNULL)
    output = done.stdout + done.stderr
    assert done.returncode == 0, output
    problems = [line for line in output.splitlines() if _PROBLEM.search(line)]
    assert problems == [], output
    assert pdf.is_file() and pdf.stat().st_size > 1000
