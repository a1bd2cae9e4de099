"""Parts that read as music (issue 15 points 4 and 5): clefs from instrument and range, a grand staff for
a wide piano part, instruments and programs, drums, metres, pickups, dotted values and triplets read back
with music21; every showcase piece opens in MuseScore 3; the WAV render honours program, pan, volume,
expression and articulation."""

from __future__ import annotations

import re
import wave

import numpy as np
import pytest
from music21 import clef, converter, instrument, layout, meter, note, stream
from support.paths import REPO

from lsys_studio.cli.render import render_file
from lsys_studio.export.audio import render_wav
from lsys_studio.export.musicxml import write_musicxml
from lsys_studio.export.notation import clef_for
from lsys_studio.music.events import (
    ControlChange,
    Note,
    Performance,
    PlayerInfo,
    ProgramChange,
)

SHOWCASE = sorted((REPO / "grammars" / "showcase").glob("*.*[lc][se][yl][sl]"))


def xml_of(tmp_path, perf):
    path = tmp_path / "out.musicxml"
    write_musicxml(perf, path)
    return path, converter.parse(str(path), format="musicxml", forceSource=True)


def render_text(tmp_path, text):
    src = tmp_path / "piece.lsys"
    src.write_text(text)
    xml = tmp_path / "piece.musicxml"
    summary = render_file(src, musicxml=str(xml), midi=str(tmp_path / "piece.mid"))
    return summary, xml, converter.parse(str(xml), format="musicxml", forceSource=True)


# --- clefs -------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("program, low, high, expected", [
    (0, 60, 72, "treble"), (0, 36, 50, "bass"), (0, 36, 84, "grand"), (0, 55, 84, "treble"),
    (42, 36, 60, "bass"), (42, 62, 81, "treble"), (41, 48, 67, "alto"), (24, 40, 64, "treble8vb"),
    (32, 28, 48, "bass"), (40, 55, 88, "treble"), (73, 60, 90, "treble"),
])
def test_the_clef_comes_from_the_instrument_and_the_range(program, low, high, expected):
    assert clef_for(PlayerInfo("p", 1, program), low, high) == expected


def test_a_wide_piano_part_is_a_braced_grand_staff_split_at_middle_c(tmp_path, musescore):
    notes = [Note(float(i), 1.0, p, player="piano") for i, p in enumerate([36, 43, 48, 55, 60, 64, 67, 72, 79, 84])]
    notes.append(Note(10.0, 2.0, 40, player="piano"))
    notes.append(Note(10.0, 2.0, 76, player="piano"))
    path, score = xml_of(tmp_path, Performance(tuple(notes), players=(PlayerInfo("piano", 1, 0),)))
    staves = list(score.getElementsByClass(stream.PartStaff))
    assert len(staves) == 2
    assert isinstance(staves[0].recurse().getElementsByClass(clef.Clef)[0], clef.TrebleClef)
    assert isinstance(staves[1].recurse().getElementsByClass(clef.Clef)[0], clef.BassClef)
    upper = [p.midi for n in staves[0].recurse().notes for p in n.pitches]
    lower = [p.midi for n in staves[1].recurse().notes for p in n.pitches]
    assert sorted(upper) == [60, 64, 67, 72, 76, 79, 84] and sorted(lower) == [36, 40, 43, 48, 55]
    assert [g.symbol for g in score.getElementsByClass(layout.StaffGroup)] == ["brace"]
    text = path.read_text()
    assert text.count("<score-part ") == 1 and "<staves>2</staves>" in text  # one part, two staves
    musescore(path)


def test_parts_carry_instrument_names_and_midi_programs_and_drums_are_unpitched(tmp_path, musescore):
    perf = Performance((Note(0, 1, 64, player="violin"), Note(0, 1, 43, player="cello", channel=2),
                        Note(0, 1, 36, player="drums", channel=10), Note(1, 1, 42, player="drums", channel=10),
                        Note(1, 1, 38, player="drums", channel=10)),
                       players=(PlayerInfo("violin", 1, 40), PlayerInfo("cello", 2, 42),
                                PlayerInfo("drums", 10, 0)))
    path, score = xml_of(tmp_path, perf)
    violin, cello, drums = score.parts
    assert (violin.partName, violin.getInstrument().midiProgram) == ("violin", 40)
    assert (cello.partName, cello.getInstrument().midiProgram) == ("cello", 42)
    assert isinstance(cello.recurse().getElementsByClass(clef.Clef)[0], clef.BassClef)
    assert isinstance(drums.recurse().getElementsByClass(clef.Clef)[0], clef.PercussionClef)
    assert drums.getInstrument().midiChannel == 9  # channel 10
    assert isinstance(drums.getInstrument(), instrument.Percussion)
    hits = list(drums.recurse().getElementsByClass(note.Unpitched)) + [
        u for c in drums.recurse().getElementsByClass("PercussionChord") for u in c.notes]
    assert sorted(u.displayName for u in hits) == ["C5", "F4", "G5"]  # snare, bass drum, closed hi-hat
    musescore(path)


# --- metre, pickups, dotted values and triplets ------------------------------------------------------------

def test_a_three_four_piece_with_a_pickup_is_numbered_from_bar_0(tmp_path, musescore):
    summary, xml, score = render_text(tmp_path, "set steps = 0;\nset pickup = 1;\nmeter 3/4;\n"
                                                "axiom: G4 C5 D E F HN G QN E C;\n")
    part = score.parts[0]
    measures = list(part.getElementsByClass(stream.Measure))
    assert [m.number for m in measures] == [0, 1, 2, 3]
    assert measures[0].duration.quarterLength == 1 and measures[0].paddingLeft == 2
    sigs = [(m.number, t.ratioString) for m in measures for t in m.getElementsByClass(meter.TimeSignature)]
    assert sigs == [(0, "3/4")]  # the pickup shows the piece's metre, no 1/4 bar
    assert [n.nameWithOctave for n in measures[0].notes] == ["G4"]
    assert summary.bars() == pytest.approx(1 + 8 / 3)  # the pickup bar and 2 2/3 bars of 3/4
    musescore(xml)


def test_a_bad_pickup_is_a_located_error(tmp_path):
    src = tmp_path / "p.lsys"
    src.write_text("set steps = 0;\nset pickup = 5;\naxiom: C;\n")
    with pytest.raises(Exception) as info:
        render_file(src, midi=str(tmp_path / "p.mid"))
    assert "pickup" in str(info.value) and "p.lsys:2" in str(info.value)


def test_six_eight_dotted_values_and_triplets_are_single_values_not_tied_chains(tmp_path, musescore):
    text = "set steps = 0;\nmeter 6/8;\naxiom: dot(2) C D EN E F G dot QN A EN B dot C5 SN D EN E E F;\n"
    _summary, xml, score = render_text(tmp_path, text)
    part = score.parts[0]
    assert [t.ratioString for t in part.recurse().getElementsByClass(meter.TimeSignature)] == ["6/8"]
    written = [(n.measureNumber, n.duration.type, n.duration.dots) for n in part.recurse().notes]
    assert written == [(1, "quarter", 1), (1, "quarter", 1), (2, "eighth", 0), (2, "eighth", 0), (2, "eighth", 0),
                       (2, "quarter", 1), (3, "eighth", 0), (3, "eighth", 1), (3, "16th", 0), (3, "eighth", 0),
                       (3, "eighth", 0), (3, "eighth", 0)]
    assert not any(n.tie for n in part.recurse().notes)  # each value written as one note, no tied chain
    musescore(xml)
    text = "set steps = 0;\naxiom: QN C trip(3) EN D E F HN G;\n"
    _summary, xml, score = render_text(tmp_path, text)
    notes = list(score.parts[0].recurse().notes)
    assert [(n.duration.type, len(n.duration.tuplets)) for n in notes] == [
        ("quarter", 0), ("eighth", 1), ("eighth", 1), ("eighth", 1), ("half", 0)]
    assert [n.duration.tuplets[0].type for n in notes[1:4]] == ["start", None, "stop"]
    assert not any(n.tie for n in notes)
    musescore(xml)


# --- every showcase piece in MuseScore, one converted to PDF -------------------------------------------------

@pytest.mark.parametrize("path", SHOWCASE, ids=[p.name for p in SHOWCASE])
def test_every_showcase_piece_opens_in_musescore_without_a_warning(tmp_path, path, musescore):
    xml = tmp_path / (path.stem + ".musicxml")
    summary = render_file(path, musicxml=str(xml))
    assert summary.notes > 0
    musescore(xml)


def test_the_sonata_converts_to_a_pdf_with_pages(tmp_path, musescore):
    xml = tmp_path / "sonata.musicxml"
    render_file(REPO / "grammars" / "showcase" / "sonata.cell", musicxml=str(xml))
    musescore(xml)  # the fixture converts it to sonata.pdf in tmp_path
    pdf = (tmp_path / "sonata.pdf").read_bytes()
    assert pdf.startswith(b"%PDF-")
    pages = len(re.findall(rb"/Type\s*/Page(?![a-zA-Z])", pdf))  # page objects (not /Pages)
    assert pages >= 2


# --- audio -------------------------------------------------------------------------------------------------



def wav(tmp_path, perf, name):
    path = tmp_path / f"{name}.wav"
    render_wav(perf, path, tail_seconds=0.5)
    with wave.open(str(path), "rb") as w:
        frames = w.readframes(w.getnframes())
    return np.frombuffer(frames, dtype="<i2").astype(np.float64).reshape(-1, 2) / 32768.0


def energy(x) -> float:
    return float(np.sum(x ** 2))


def melody(*extra, program=0, **note):
    notes = tuple(Note(float(i), 1.0, p, player="m", **note) for i, p in enumerate([60, 64, 67, 72]))
    return Performance(notes + tuple(extra), players=(PlayerInfo("m", 1, program),))


def test_the_wav_honours_pan_volume_and_expression(tmp_path):
    left = wav(tmp_path, melody(ControlChange(0, 10, 0, 1, "m")), "left")
    right = wav(tmp_path, melody(ControlChange(0, 10, 127, 1, "m")), "right")
    centre = wav(tmp_path, melody(), "centre")
    # FluidR3's piano is a stereo sample: hard left keeps some right (measured 3.2 : 1, centre 1.06 : 1)
    assert energy(left[:, 0]) > 2 * energy(left[:, 1]) and energy(right[:, 1]) > 2 * energy(right[:, 0])
    assert 0.7 < energy(centre[:, 0]) / energy(centre[:, 1]) < 1.4
    full = wav(tmp_path, melody(ControlChange(0, 7, 127, 1, "m")), "full")
    quiet = wav(tmp_path, melody(ControlChange(0, 7, 40, 1, "m")), "quiet")
    soft = wav(tmp_path, melody(ControlChange(0, 11, 40, 1, "m")), "soft")
    assert energy(quiet) < energy(full) / 10 and energy(soft) < energy(full) / 10


def test_the_wav_honours_program_changes(tmp_path):
    piano = wav(tmp_path, melody(), "piano")
    organ = wav(tmp_path, melody(ProgramChange(0, 19, 1, "m")), "organ")  # Church Organ
    # an organ holds its level through each note, a piano decays: compare the second half of each beat
    beat = 22050  # 120 bpm
    late = lambda x: sum(energy(x[k * beat + beat // 2:(k + 1) * beat]) for k in range(4))  # noqa: E731
    early = lambda x: sum(energy(x[k * beat:k * beat + beat // 2]) for k in range(4))  # noqa: E731
    assert late(organ) / early(organ) > 1.5 * late(piano) / early(piano)


def test_the_wav_honours_staccato(tmp_path):
    legato = wav(tmp_path, melody(program=19), "legato")
    stacc = wav(tmp_path, melody(program=19, written_beats=1.0, articulation="staccato").with_events(
        Note(n.start_beats, 0.5, n.pitch, player="m", written_beats=1.0, articulation="staccato")
        for n in melody().notes()), "staccato")
    beat = 22050
    gap = lambda x: sum(energy(x[k * beat + 3 * beat // 5:(k + 1) * beat]) for k in range(3))  # noqa: E731
    # the second half of each staccato beat holds only the organ's release (measured 3.6 times less)
    assert gap(stacc) < gap(legato) / 2.5
