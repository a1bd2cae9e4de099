"""Markov models (thesis 11.3.4, 11.5.3): Figure 11-1 compiled, generated and re-learned; an order-2 model of
a corpus chorale generates only its trigrams; sources (lists, MIDI, MusicXML, corpus), smoothing, the
transient/absorbing report, and the ``markov learn`` command."""

from __future__ import annotations

from fractions import Fraction as F

import mido
import music21
import pytest

import lsys_studio
from lsys_studio.cli import main
from lsys_studio.develop.engines import derivation
from lsys_studio.errors import UsageError
from lsys_studio.music.markov import BOUNDARY, from_matrix, learn, melodies_from

# Figure 11-1: the transition matrix of a nursery-rhyme melody (row F is empty: F never occurs)
FIGURE_11_1 = {"C": {"D": F(2, 3), "E": F(1, 3)}, "D": {"C": F(3, 10), "D": F(3, 10), "E": F(4, 10)},
               "E": {"D": F(5, 11), "E": F(5, 11), "G": F(1, 11)}, "F": {}, "G": {"E": F(1, 2), "G": F(1, 2)}}


def generate(text: str, n: int) -> list[str]:
    return [str(w) for w in derivation(lsys_studio.load(text), n)]


def test_figure_11_1_compiled_generated_for_50000_notes_and_relearned_comes_back_within_1_percent():
    program = from_matrix(FIGURE_11_1).to_lsys(steps=50_000)
    assert "C -> D : 0.6666666666666666;" in program and "F ->" not in program
    notes = [w for w in generate(program, 50_000) if w != BOUNDARY]
    assert len(notes) == 50_000
    again = learn(notes, 1).matrix()
    for cur, row in FIGURE_11_1.items():
        for nxt in "CDEFG":
            want = float(row.get(nxt, 0))
            got = again.get(cur, {}).get(nxt, 0.0)
            assert abs(got - want) < 0.01, (cur, nxt, got, want)


@pytest.fixture(scope="module")
def chorale():
    return melodies_from("bach/bwv66.6", part="Soprano")[0]


def test_order_2_model_of_a_chorale_generates_only_trigrams_of_the_chorale(chorale):
    model = learn("bach/bwv66.6", 2, part="Soprano")
    out = generate(model.to_lsys(), 5000)
    trigrams = {tuple(chorale.tokens[i:i + 3]) for i in range(len(chorale.tokens) - 2)}
    phrase: list[str] = []
    seen = set()
    for w in out:
        if w == BOUNDARY:  # a rest: the melody ended and a phrase begins again
            phrase = []
            continue
        phrase.append(w)
        if len(phrase) >= 3:
            assert tuple(phrase[-3:]) in trigrams, phrase[-3:]
            seen.add(tuple(phrase[-3:]))
    assert len(seen) > len(trigrams) // 2  # and it wanders through much of the chorale


def test_order_2_program_is_context_sensitive_and_starts_phrases_as_the_chorale_does(chorale):
    text = learn("bach/bwv66.6", 2, part="Soprano").to_lsys()
    assert "A4 | B4 -> C#5 : 3/5;" in text  # after A4 B4, the chorale goes on to C#5 three times in five
    assert "axiom: ,;" in text and ", -> C#5 : 1/2;" in text  # half its six phrases begin on C#5
    soprano = music21.corpus.parse("bach/bwv66.6").parts[0].recurse().notes
    fermatas = [k + 1 for k, n in enumerate(soprano)
                if any(isinstance(e, music21.expressions.Fermata) for e in n.expressions)]
    assert sorted(chorale.phrase_starts) == [0, *fermatas[:-1]]  # a phrase begins after each fermata


def test_learning_from_a_note_list_counts_rows_that_sum_to_one():
    model = learn(["C4", "D4", "E4", "C4", "D4", "C4"], 1)
    assert model.row(("C4",)) == {"D4": 2 / 3, BOUNDARY: 1 / 3}  # the melody ends after its last C4
    assert model.row(("D4",)) == {"E4": 0.5, "C4": 0.5}
    assert model.row(("E4",)) == {"C4": 1.0}
    assert model.row((BOUNDARY,)) == {"C4": 1.0}  # it starts its only phrase on C4


def test_smoothing_gives_unseen_transitions_a_small_probability_and_rows_still_sum_to_1():
    model = learn(["C4", "D4", "E4", "C4", "D4", "C4"], 1, smooth=0.01)
    row = model.row(("D4",))
    assert row["D4"] == row[BOUNDARY] == 0.01
    assert row["E4"] == pytest.approx(0.49) and sum(row.values()) == pytest.approx(1.0)
    assert all(sum(model.row(c).values()) == pytest.approx(1.0) for c in model.contexts())
    out = generate(model.to_lsys(seed=5), 3000)
    pairs = set(zip(out, out[1:], strict=False))
    assert ("D4", "D4") in pairs  # an unseen transition, now possible


def test_smoothed_order_2_programs_back_off_to_order_1_and_never_stop():
    model = learn("bach/bwv66.6", 2, part="Soprano", smooth=0.02)
    out = generate(model.to_lsys(seed=3), 2000)
    assert len(set(out[-200:])) > 3  # still moving: no state without a way on


def test_too_much_smoothing_is_refused():
    with pytest.raises(UsageError, match="use a smaller --smooth"):
        learn(["C4", "D4", "E4", "F4", "G4"], 1, smooth=0.3).row(("C4",))


def test_report_finds_transient_absorbing_and_recurrent_states():
    report = from_matrix({"C": {"D": 1}, "D": {"D": 1}, "E": {"E": 0.5, "G": 0.5}, "G": {"E": 1}}).report()
    assert ("D",) in report.absorbing and ("C",) in report.transient
    assert not report.ergodic and len(report.recurrent_classes) == 2
    assert any("not ergodic" in line for line in report.lines())
    assert learn("bach/bwv66.6", 2, part="Soprano").report().ergodic


def test_learning_from_a_midi_file_takes_the_top_voice_and_splits_phrases_at_silences(tmp_path):
    mid = mido.MidiFile(ticks_per_beat=480)
    track = mido.MidiTrack()
    mid.tracks.append(track)
    notes = [(60, 0), (64, 0), (67, 0), (62, 960)]  # (pitch, ticks of silence before): a 2-beat rest
    for pitch, gap in notes:
        track.append(mido.Message("note_on", note=pitch, velocity=90, time=gap))
        if pitch == 60:
            track.append(mido.Message("note_on", note=48, velocity=90, time=0))  # a lower voice
        track.append(mido.Message("note_off", note=pitch, velocity=0, time=480))
        if pitch == 60:
            track.append(mido.Message("note_off", note=48, velocity=0, time=0))
    path = tmp_path / "melody.mid"
    mid.save(str(path))
    mel = melodies_from(path)[0]
    assert mel.tokens == ("C4", "E4", "G4", "D4") and mel.phrase_starts == {0, 3}
    assert melodies_from(path, durations=True)[0].tokens[0] == "C4_q"


def test_learning_from_a_musicxml_file_with_durations(tmp_path):
    s = music21.stream.Stream()
    for name, ql in [("C4", 1), ("D4", 0.5), ("E-4", 0.5), ("C4", 2)]:
        s.append(music21.note.Note(name, quarterLength=ql))
    path = tmp_path / "tune.musicxml"
    s.write("musicxml", fp=str(path))
    mel = melodies_from(path, durations=True)[0]
    assert mel.tokens == ("C4_q", "D4_e", "E&4_e", "C4_h")
    text = learn(path, 1, durations=True).to_lsys()
    assert "equiv C4 C4_q C4_h;" in text and "C4_q -> dur(0.5) D4_e : 1;" in text
    words = generate(text, 6)
    assert words[1].startswith("dur(") and words[2].split()[-1] in {"D4_e", "E&4_e", "C4_h", "C4_q", BOUNDARY}


def test_unknown_parts_and_pieces_say_what_there_is():
    with pytest.raises(UsageError, match="parts: Soprano, Alto, Tenor, Bass"):
        learn("bach/bwv66.6", 1, part="Descant")
    with pytest.raises(UsageError, match="no such file, and music21's corpus has no piece"):
        learn("bach/no-such-piece", 1)
    with pytest.raises(UsageError, match="whole number >= 1"):
        learn(["C4", "D4"], 0)


def test_cli_markov_learn_writes_a_program_that_renders(tmp_path, capsys):
    out = tmp_path / "bwv66.lsys"
    assert main(["markov", "learn", "bach/bwv66.6", "--order", "2", "--part", "Soprano", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "order-2 model from bach/bwv66.6 (Soprano): 36 notes, 6 phrases" in printed
    assert "ergodic: one recurrent class" in printed
    mid = tmp_path / "bwv66.mid"
    assert main(["render", str(out), "-o", str(mid), "--steps", "40"]) == 0
    played = [m.note for m in mido.MidiFile(str(mid)) if m.type == "note_on" and m.velocity]
    assert len(played) >= 30 and set(played) <= {64, 65, 66, 68, 69, 71, 73, 76}


def test_cli_markov_learn_reports_a_bad_part_as_usage(tmp_path, capsys):
    assert main(["markov", "learn", "bach/bwv66.6", "--part", "9", "-o", str(tmp_path / "x.lsys")]) == 2
    assert "has 4 part(s); --part 9 is not one of them" in capsys.readouterr().err
