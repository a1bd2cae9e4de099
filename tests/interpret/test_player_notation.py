"""The player reads the notation of thesis 11.6.2: note names, '.', '+', '-', ',', '[ ]', '( )'."""

from __future__ import annotations

import pytest
from support.paths import REPO

from lsys_studio.develop.engines import derivation, derive
from lsys_studio.interpret import Player
from lsys_studio.lang.lsys_parser import parse_lsys
from lsys_studio.music.events import Note


def notes(events):
    return [(e.start_beats, e.duration_beats, e.pitch, e.velocity) for e in events if isinstance(e, Note)]


def play(word, text, player=None):
    p = player or Player()
    events, end = p.play_word(word(text), 0.0)
    return notes(events), end, p


def test_equation_11_2_concatenated_derivation_plays_the_seventeen_quarter_notes():
    model = parse_lsys((REPO / "grammars" / "eq_11_2_melody.lsys")
                       .read_text())
    p, t, out = Player(), 0.0, []
    for w in derivation(model, 5):
        events, t = p.play_word(w, t)
        out += notes(events)
    names = {60: "C", 64: "E", 67: "G"}
    assert " ".join(names[n[2]] for n in out) == "C E C G C E E C G C C G C E E E E"
    assert [n[0] for n in out] == [float(i) for i in range(17)]
    assert {n[1] for n in out} == {1.0} and t == 17.0


def test_uppercase_plays_lowercase_only_sets_and_dot_plays_the_current_pitch(word):
    out, end, _ = play(word, "C d . e , E")
    assert [(s, p) for s, _d, p, _v in out] == [(0.0, 60), (1.0, 62), (3.0, 64)]
    assert end == 4.0  # the rest took a beat


def test_C_is_equivalent_to_c_dot(word):
    assert play(word, "C")[0] == play(word, "c .")[0]


@pytest.mark.parametrize("text, pitch", [("C#", 61), ("D&", 61), ("B&3", 58), ("C4", 60), ("A0", 21),
                                         ("G9", 127), ("E@", 64), ("C##", 62), ("F#5", 78)])
def test_note_names_with_accidentals_and_registers(word, text, pitch):
    assert play(word, text)[0][0][2] == pitch


def test_plus_and_minus_move_a_semitone(word):
    out, _, _ = play(word, "c + . + + . - .")
    assert [p for *_x, p, _v in out] == [61, 63, 62]


def test_chord_C_E_G_sounds_three_notes_together_for_the_current_duration(word):
    out, end, _ = play(word, "(C E G) D")
    assert out[:3] == [(0.0, 1.0, 60, 100), (0.0, 1.0, 64, 100), (0.0, 1.0, 67, 100)]
    assert out[3][:3] == (1.0, 1.0, 62) and end == 2.0


def test_relative_chord_gives_the_same_c_major_triad(word):
    explicit = play(word, "(C E G)")[0]
    # the thesis prints c (. + + + . + + + .), which spells C D# F#; a major third is four semitones
    relative = play(word, "c (. + + + + . + + + .)")[0]
    assert relative == explicit
    assert [n[2] for n in play(word, "c (. + + + . + + + .)")[0]] == [60, 63, 66]  # three notes at once
    assert {n[0] for n in play(word, "c (. + + + . + + + .)")[0]} == {0.0}


def test_chord_lasts_its_longest_member(word):
    out, end, _ = play(word, "(HN C QN E) G")
    assert out[0][:3] == (0.0, 2.0, 60) and out[1][:3] == (0.0, 1.0, 64)
    assert out[2][0] == 2.0 and end == 3.0


def test_chord_of_pitch_changes_only_takes_no_time(word):
    assert play(word, "(c e) G")[0] == [(0.0, 1.0, 67, 100)]


def test_brackets_restore_pitch_duration_and_velocity(word):
    out, _, p = play(word, "E [ EN velN(0.25) + + . ] .")
    assert out == [(0.0, 1.0, 64, 100), (1.0, 0.5, 66, 32), (1.5, 1.0, 64, 100)]
    assert p.stack == []


def test_brackets_do_not_rewind_time(word):
    out, end, _ = play(word, "C [D E] F")
    assert [(s, pitch) for s, _d, pitch, _v in out] == [(0, 60), (1, 62), (2, 64), (3, 65)] and end == 4.0


def test_brackets_resend_controllers_that_changed(word):
    p = Player()
    events, _ = p.play_word(word("vol(1) [vol(0.5) C] D"), 0.0)
    ccs = [(e.start_beats, e.controller, e.value) for e in events if hasattr(e, "controller")]
    assert ccs == [(0.0, 7, 127), (0.0, 7, 64), (1.0, 7, 127)]


def test_symbols_without_musical_meaning_are_ignored(word):
    out, end, p = play(word, "F f X + - / & ^ C")
    assert [n[2] for n in out] == [65, 60] and end == 2.0
    assert p.warnings == []


def test_equivalent_symbols_play_like_their_base():
    model = parse_lsys("module melody; equiv C X Y; axiom: X Y C;")
    p = Player(aliases=model.equivalents)
    events, _ = p.play_word(derive(model, 0), 0.0)
    assert [n[2] for n in notes(events)] == [60, 60, 60]


def test_key_signature_applies_to_letters_without_accidental(word):
    out, _, _ = play(word, "key(2) F C F@ C@ B&")
    assert [n[2] for n in out] == [66, 61, 65, 60, 70]


def test_written_register_becomes_the_current_register(word):
    out, _, _ = play(word, "C5 D E3 F")
    assert [n[2] for n in out] == [72, 74, 52, 53]


def test_note_parameter_indexes_the_duration_table_without_changing_the_duration(word):
    out, end, _ = play(word, "C(0) D(3) E .(6) ,(1) G")
    assert [(s, d) for s, d, _p, _v in out] == [(0, 4), (4, 0.5), (4.5, 1), (5.5, 0.0625), (7.5625, 1)]
    assert end == 8.5625


def test_out_of_range_pitch_is_clamped_with_a_warning_naming_the_module_and_step():
    model = parse_lsys("axiom: C absN(60);\nC -> absN(200) N;\n", "song.lsys")
    p = Player(file="song.lsys", locate=lambda name: (2, 6, "C -> absN(200) N;", 4) if name == "absN" else None)
    words = derivation(model, 1)
    p.play_word(words[0], 0.0, step=0)
    events, _ = p.play_word(words[1], 2.0, step=1)
    assert notes(events) == [(2.0, 1.0, 127, 100)]
    (w,) = p.warnings
    assert w.severity == "warning" and (w.file, w.line, w.column) == ("song.lsys", 2, 6)
    assert w.message == "absN(x): x = 200 is outside 0..127; clamped to 127 [player: module 1 of step 1 (absN(200))]"
    assert w.format().startswith("song.lsys:2:6: warning: absN(x): x = 200")


def test_semitone_steps_past_the_top_are_clamped(word):
    out, _, p = play(word, "G9 + + .")
    assert [n[2] for n in out] == [127, 127]
    assert p.warnings and "clamped to 127" in p.warnings[0].message


def test_unmatched_closing_symbols_warn_and_are_ignored(word):
    p = Player()
    events, _ = p.play_word([("]", None), (")", None), ("C", None)], 0.0)
    assert notes(events) == [(0.0, 1.0, 60, 100)]
    assert [w.message.split(" [")[0] for w in p.warnings] == ["']' with no matching '[': ignored",
                                                               "')' with no matching '(': ignored"]


def test_an_open_chord_is_closed_at_the_end_of_the_word(word):
    p = Player()
    events, end = p.play_word([("(", None), ("C", None), ("E", None)], 0.0)
    assert notes(events) == [(0.0, 1.0, 60, 100), (0.0, 1.0, 64, 100)] and end == 1.0


def test_repeated_identical_warnings_are_reported_once(word):
    p = Player()
    p.play_word(word("absN(300) absN(300) absN(300)"), 0.0)
    assert len(p.warnings) == 3  # each names its own module ...
    p2 = Player()
    for _ in range(3):
        p2.command("absN", (300,))
    assert len(p2.warnings) == 1  # ... the same message without a place is said once
