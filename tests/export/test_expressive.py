"""Expressive output (issue 15): dynamics, articulation and gradual tempo changes go through the one
command table and the notation passes, so the MIDI file, the MusicXML (read back with music21), the
Conductor and a seek agree."""

from __future__ import annotations

import math
import time
from fractions import Fraction

import mido
import pytest
from music21 import articulations, converter, dynamics, expressions, spanner, tempo

from lsys_studio import load
from lsys_studio.cli.render import render_file
from lsys_studio.interpret import development_for, perform
from lsys_studio.midi.mtc import MtcChaser, MtcGenerator
from lsys_studio.music.commands import ACCENT_VELOCITY, BY_NAME, STACCATO_GATE
from lsys_studio.music.dynamics import DYNAMIC_MARKS, mark_for, velocity_for
from lsys_studio.music.events import Note, Tempo
from lsys_studio.playback.conductor import Conductor
from lsys_studio.playback.seek import Seeker
from lsys_studio.timing.smpte import FrameRate, Timecode
from lsys_studio.timing.tempo import TempoMap, ramp_seconds

# bar 1: pp; bar 2: a crescendo to ff at its last note; bar 3: a slur over four notes; bar 4: staccato;
# bar 5: accent, then tenuto; bars 6-7: a ritardando to 60 over two bars, with a gate; then pp again.
PIECE = """set steps = 0;
axiom: bpm(100) velN(0.3) C D E F velN(0.4) G velN(0.55) A velN(0.7) B velN(0.9) C5
  slur(4) D E F G stac(4) A G F E acc(1) D C ten(2) B4 A
  bpmTo(60, 8) gate(0.8) G F E D C D E F velN(0.3) C;
"""


def render(tmp_path, text, name="piece.lsys"):
    src = tmp_path / name
    src.write_text(text)
    mid, xml = tmp_path / "out.mid", tmp_path / "out.musicxml"
    summary = render_file(src, midi=str(mid), musicxml=str(xml))
    return summary, mid, converter.parse(str(xml), format="musicxml", forceSource=True)


def by_measure(score, kind):
    part = score.parts[0]
    return [(m.number, x) for m in part.getElementsByClass("Measure") for x in m.recurse().getElementsByClass(kind)]


# --- dynamics ----------------------------------------------------------------------------------------------

def test_the_velocity_table_is_one_table_and_each_mark_reads_back_as_itself():
    assert [m for m, _ in DYNAMIC_MARKS] == ["ppp", "pp", "p", "mp", "mf", "f", "ff", "fff"]
    for m, v in DYNAMIC_MARKS:
        assert mark_for(v) == m and velocity_for(m) == v
    assert mark_for(100) == "f" and mark_for(127) == "fff" and mark_for(1) == "ppp"


def test_velocity_changes_become_marks_and_a_rising_run_a_crescendo(tmp_path):
    _summary, mid, score = render(tmp_path, PIECE)
    marks = [(n, d.value) for n, d in by_measure(score, dynamics.Dynamic)]
    assert marks == [(1, "pp"), (2, "ff"), (8, "pp")]
    ff = next(d for n, d in by_measure(score, dynamics.Dynamic) if d.value == "ff")
    assert ff.offset == 3  # at the note where the crescendo arrives (C5, beat 4 of bar 2)
    wedges = score.parts[0].spannerBundle.getByClass(dynamics.Crescendo)
    assert len(wedges) == 1
    first, last = wedges[0].getFirst(), wedges[0].getLast()
    assert (first.measureNumber, first.offset, first.nameWithOctave) == (1, 3, "F4")
    assert (last.measureNumber, last.offset, last.nameWithOctave) == (2, 3, "C5")
    # the MIDI file keeps the exact velocities (an accent adds its own)
    vels = [m.velocity for m in mido.MidiFile(str(mid)).tracks[1] if m.type == "note_on" and m.velocity]
    assert vels[:8] == [38, 38, 38, 38, 51, 70, 89, 114]
    assert vels[16] == 114 + ACCENT_VELOCITY - 7  # 114 + 20 capped at 127
    assert vels[-1] == 38


def test_expression_falling_over_held_velocity_is_a_diminuendo(tmp_path):
    text = "set steps = 0;\naxiom: velN(0.8) expr(1) C expr(0.8) D expr(0.6) E expr(0.4) F expr(0.2) G;\n"
    _summary, _mid, score = render(tmp_path, text)
    assert [d.value for _n, d in by_measure(score, dynamics.Dynamic)] == ["f", "ppp"]  # 102 at full expression; 102 x 25/127 = 20
    assert len(score.parts[0].spannerBundle.getByClass(dynamics.Diminuendo)) == 1


def test_an_accent_is_not_a_change_of_dynamic(tmp_path):
    text = "set steps = 0;\naxiom: velN(0.6) C D acc(1) E F G;\n"
    _summary, _mid, score = render(tmp_path, text)
    assert [d.value for _n, d in by_measure(score, dynamics.Dynamic)] == ["mf"]


# --- articulation ---------------------------------------------------------------------------------------

def test_articulations_shape_midi_lengths_and_are_marked_in_the_score(tmp_path):
    _summary, mid, score = render(tmp_path, PIECE)
    f = mido.MidiFile(str(mid))
    notes, on, t = [], {}, 0
    for m in f.tracks[1]:
        t += m.time
        if m.type == "note_on" and m.velocity:
            on[m.note] = t
        elif m.type in ("note_off", "note_on") and m.note in on:
            notes.append((on.pop(m.note), t - on.get(m.note, 0) if False else t))
    ppq = f.ticks_per_beat
    starts = sorted(notes)
    lengths = [(e - s) / ppq for s, e in starts]
    assert lengths[8:12] == [1.0] * 4  # slurred: full length
    assert lengths[12:16] == [STACCATO_GATE] * 4  # staccato
    assert lengths[18:20] == [1.0, 1.0]  # tenuto
    assert lengths[20:28] == [pytest.approx(0.8, abs=1 / ppq)] * 8  # gate 0.8
    marks = {}
    for n, el in by_measure(score, "Note"):
        for a in el.articulations:
            marks.setdefault(type(a), []).append((n, el.offset))
    assert marks[articulations.Staccato] == [(4, 0), (4, 1), (4, 2), (4, 3)]
    assert marks[articulations.Accent] == [(5, 0)]
    assert marks[articulations.Tenuto] == [(5, 2), (5, 3)]
    slurs = score.parts[0].spannerBundle.getByClass(spanner.Slur)
    assert [(s.getFirst().measureNumber, s.getFirst().offset, s.getLast().measureNumber, s.getLast().offset)
            for s in slurs] == [(3, 0, 3, 3)]
    # gated and staccato notes are written as the value the program asked for: quarters, no rests
    bar4 = score.parts[0].measure(4)
    assert [x.quarterLength for x in bar4.notesAndRests] == [1.0] * 4
    assert [x.quarterLength for x in score.parts[0].measure(6).notesAndRests] == [1.0] * 4


def test_articulation_commands_are_in_the_one_table_and_work_in_a_cell_program(tmp_path):
    for name in ("gate", "stac", "ten", "acc", "slur", "bpmTo"):
        assert name in BY_NAME
    cell = """system scale(integer start, integer end) {
    module note(integer n) {
      rules:
        : age > QN && n < end : -> note(n + 1);
        : age > QN : -> ;
      geom:
        velN(0.5) acc(1) stac(1) absN(start) incN(n, 0) N;
    }
} note(1);
system piece() { } scale(60, 4);
"""
    path = tmp_path / "art.cell"
    path.write_text(cell)
    perf = perform(development_for(load(str(path))))
    notes = perf.notes()
    assert notes and "staccato" in notes[0].articulation and "accent" in notes[0].articulation
    assert notes[0].velocity == 64 + ACCENT_VELOCITY
    assert notes[0].written_beats is not None
    assert notes[0].duration_beats == pytest.approx(notes[0].written_beats * STACCATO_GATE)


# --- gradual tempo changes ------------------------------------------------------------------------------

RAMP = "set steps = 0;\naxiom: bpm(120) bpmTo(60, 80) " + "C " * 88 + ";\n"


def midi_tempo_seconds(path):
    """Seconds at each beat of a MIDI file, from its tempo events alone."""
    f = mido.MidiFile(str(path))
    changes, t = [], 0
    for m in f.tracks[0]:
        t += m.time
        if m.type == "set_tempo":
            changes.append((Fraction(t, f.ticks_per_beat), Fraction(60_000_000, m.tempo)))
    return TempoMap(changes)


def test_a_ramps_midi_tempo_map_is_the_exact_integral_of_the_tempo_curve(tmp_path):
    _summary, mid, score = render(tmp_path, RAMP)
    tm = midi_tempo_seconds(mid)
    exact_total = ramp_seconds(80, 120, 60)
    assert exact_total == pytest.approx(55.45177444479562)
    errors = [abs(float(tm.seconds_at(Fraction(b, 4))) - ramp_seconds(80, 120, 60, b / 4)) for b in range(0, 321)]
    assert max(errors) < 0.001  # within 1 ms over almost a minute
    after = float(tm.seconds_at(84)) - exact_total
    assert after == pytest.approx(4 * 60 / 60, abs=1e-6)  # then 60 bpm
    # the score: "rit." at the start, a metronome mark of the new tempo where it arrives (bar 21)
    words = [(n, x.content) for n, x in by_measure(score, expressions.TextExpression)]
    assert (1, "rit.") in words
    marks = [(n, x.offset, x.number) for n, x in by_measure(score, tempo.MetronomeMark)]
    assert marks == [(1, 0, 120), (21, 0, 60)]


def test_an_accelerando_reads_accel_and_the_conductor_plays_it_on_the_curve():
    text = "set steps = 0;\naxiom: bpm(60) bpmTo(180, 16) " + "C " * 20 + ";\n"
    perf = Conductor(development_for(load(text))).render()
    assert [t.ramp for t in perf.tempos() if t.ramp in ("accel", "rit")] == ["accel"]
    for n in perf.notes()[:17]:
        assert perf.seconds_at(n.start_beats) == pytest.approx(ramp_seconds(16, 60, 180, n.start_beats), abs=2e-4)


def test_a_seek_inside_a_ramp_gives_what_playing_through_gives():
    model = load(RAMP)
    through = Seeker(development_for(model))
    played = through.advance(90)
    later = [e for e in played if e.start_beats >= Fraction(101, 3)]
    jumper = Seeker(development_for(model))
    state = jumper.seek(Fraction(101, 3)).copy()  # inside the ramp (it runs from beat 0 to 80)
    after = jumper.advance(90)
    assert after == later
    to_there = Seeker(development_for(model))
    to_there.advance(Fraction(101, 3))
    assert state.tempos == to_there.state.tempos and any(t.ramp == "ramp" for t in state.tempos)
    whole = TempoMap([e for e in played if isinstance(e, Tempo)])
    assert TempoMap(state.tempos).seconds_at(Fraction(101, 3)) == whole.seconds_at(Fraction(101, 3))
    # and the Conductor's clock at the seek point is the curve's
    c = Conductor(development_for(model))
    c.locate(Fraction(101, 3))
    c.sync()
    assert c.status.position_seconds == pytest.approx(ramp_seconds(80, 120, 60, 101 / 3), abs=1e-4)
    c.close()


def test_notes_stay_the_same_without_the_new_commands():
    perf = perform(development_for(load("set steps = 0;\naxiom: C D E (C E G);\n")))
    assert all(isinstance(n, Note) and n.written_beats is None and n.articulation == "" for n in perf.notes())


def test_mtc_out_and_a_chaser_follow_the_ramp(live):
    """A locate inside the ramp sends the full frame of the curve's time; a chaser's time maps back."""
    mtc = live.Recorder()
    c = Conductor(development_for(load(RAMP)), mtc_out=mtc, start_timecode="00:00:00:00", mtc_rate="25")
    target = Fraction(101, 3)
    c.locate(target)
    c.sync()
    time.sleep(0.05)
    exact = ramp_seconds(80, 120, 60, float(target))
    assert bytes(mtc.messages()[0].bytes()) == MtcGenerator(FrameRate.FPS_25).full_frame(
        Timecode.from_seconds(exact, FrameRate.FPS_25))
    # what a chaser decodes from quarter frames is seconds: the Conductor turns them into the same beat
    chaser = MtcChaser()
    generator = MtcGenerator(FrameRate.FPS_25)
    start = Timecode.from_seconds(exact, FrameRate.FPS_25)
    for i, (_t, data) in enumerate(generator.quarter_frames(start, 0, count=16)):
        chaser.feed(data, i * 10_000_000)
    _state, seconds, _ = chaser.position(15 * 10_000_000)
    assert seconds == pytest.approx(exact, abs=0.25)  # locked near the frame it started from
    curve_beats = -160 * (math.exp(-seconds / 80) - 1)  # the inverse of the 120 -> 60 curve over 80 beats
    # within 1 ms of the curve (1e-3 beats at 93 bpm; measured 3e-4: the map is learnt up to the locate point)
    assert float(c.beats_at(seconds)) == pytest.approx(curve_beats, abs=1e-3)
    c.close()
