"""Polyphonic and temporal context (thesis 11.6.3): one test per row of Table 11-1, the interval option, and
what "before" means when derivation words are played in turn (``interpret all``) or only the last."""

from __future__ import annotations

import pytest

import lsys_studio
from lsys_studio.develop.context import match_events, sound_token, transpose_name, word_events
from lsys_studio.develop.engines import compile_model, derivation, derive
from lsys_studio.errors import SourceError


def words(text: str, n: int) -> list[str]:
    return [str(w) for w in derivation(lsys_studio.load(text), n)]


# ---- Table 11-1, row by row

def test_row_1_polyphonic_context_the_chord_sounding_now():
    assert words("axiom: (C E G) (C E) (E G C);\n(C E G) -> (G B D);\n", 1)[1] == "( G B D ) ( C E ) ( G B D )"


def test_row_1_matches_whole_chords_only():
    # C E G played one after another, or inside a bigger chord, is not the chord (C E G)
    assert words("axiom: C E G (C E G B);\n(C E G) -> (G B D);\n", 1)[1] == "C E G ( C E G B )"


def test_row_2_temporal_context_what_was_played_before():
    assert words("axiom: C E G E G;\nC E | G -> D;\n", 1)[1] == "C E D E G"


def test_row_2_is_not_string_context_silent_modules_between_do_not_count():
    # commands between the notes play nothing, so the G was still played right after C and E
    assert words("axiom: C vol(0.5) E QN G;\nC E | G -> D;\n", 1)[1] == "C vol(0.5) E QN D"


def test_row_2_a_chord_or_rest_in_between_breaks_the_context():
    assert words("axiom: C E , G C E (G B) G;\nC E | G -> D;\n", 1)[1] == "C E , G C E ( G B ) G"


def test_row_2_the_current_note_is_a_note_of_its_own_not_one_of_a_chord():
    assert words("axiom: C E (G B);\nC E | G -> D;\n", 1)[1] == "C E ( G B )"


def test_row_3_polyphonic_and_temporal_context_together():
    w = words("axiom: (C E) (G C) (G C) (E C) (C G);\n(C E) | (G C) -> D (C E);\n", 1)[1]
    assert w == "( C E ) D ( C E ) ( G C ) ( E C ) D ( C E )"


# ---- what "before" means

def test_before_reaches_into_the_previous_word_when_words_are_played_in_turn():
    text = "axiom: C;\nC -> E;\nE -> G;\nG -> C;\nC E | G -> D;\n"
    assert words(text, 4) == ["C", "E", "G", "D", "D"]


def test_with_interpret_final_before_stays_within_the_word():
    text = "interpret final;\naxiom: C;\nC -> E;\nE -> G;\nG -> C;\nC E | G -> D;\n"
    assert words(text, 4) == ["C", "E", "G", "C", "E"]


def test_what_was_played_before_rides_on_the_word_so_steps_restart_exactly():
    compiled = compile_model(lsys_studio.load("axiom: C;\nC -> E;\nE -> G;\nG -> C;\nC E | G -> D;\n"))
    w = compiled.axiom_word()
    w1 = compiled.step(w, 1)
    w2 = compiled.step(w1, 2)
    assert str(compiled.step(w2, 3)) == "D" and str(compiled.step(w2, 3)) == "D"  # no hidden state


# ---- relative pitch and intervals

def test_a_relative_chord_does_not_match_the_absolute_one():
    # thesis 11.6.2: c (. + + + . + + + .) sounds C major but is not recognised as (C E G)
    text = "axiom: c (. + + + . + + + .) (C E G);\n(C E G) -> (G B D);\n"
    assert words(text, 1)[1] == "c ( . + + + . + + + . ) ( G B D )"


def test_the_interval_option_matches_a_transposed_theme_and_transposes_the_answer():
    text = "set context_intervals = 1;\naxiom: C E G D F# A E& G B&;\nC E | G -> D;\n"
    assert words(text, 1)[1] == "C E D D F# E E& G F"
    strict = "axiom: C E G D F# A;\nC E | G -> D;\n"
    assert words(strict, 1)[1] == "C E D D F# A"


def test_the_interval_option_transposes_chords_too():
    text = "set context_intervals = 1;\naxiom: (D F# A) (C E G);\n(C E G) -> (G B D);\n"
    assert words(text, 1)[1] == "( A C# E ) ( G B D )"


# ---- tokens

def test_notes_match_by_pitch_class_in_any_register_unless_the_pattern_names_one():
    assert words("axiom: C4 E5 G3;\nC E | G -> D;\n", 1)[1] == "C4 E5 D"
    assert words("axiom: C4 E5 G3;\nC4 E4 | G -> D;\n", 1)[1] == "C4 E5 G3"
    assert words("axiom: B#3 F& G;\nC E | G -> D;\n", 1)[1] == "B#3 F& D"  # enharmonics


def test_a_symbol_equivalent_to_a_note_sounds_that_note_and_matches_by_its_own_name():
    text = "equiv C2 K;\nequiv D2 S;\naxiom: K S K C2 S K;\nK S | K -> S;\nC | S -> K;\n"
    # K S | K needs the symbols K and S themselves (C2 is not K); C | S takes any C, so K (= C2) too
    assert words(text, 1)[1] == "K K S C2 K K"


def test_tokens_and_events():
    assert sound_token("F#4") == ("note", 6, 4) and sound_token(",") == ("rest",)
    assert sound_token("f#") is None and sound_token("vol") is None  # lower case sets the pitch only
    events, owner, starts = word_events(["C", "vol", "(", "E", "G", ")", ","])
    assert events == [(("note", 0, None),), (("note", 4, None), ("note", 7, None)), (("rest",),)]
    assert owner == [0, 1, 1, 1, 1, 1, 2] and starts == [0, 2, 6]
    assert match_events([(("note", 0, None),)], [(("note", 2, 4),)], intervals=True) == 2
    assert transpose_name("B&3", 2) == "C4" and transpose_name("e", 11) == "d#"


@pytest.mark.parametrize("text, message", [
    ("axiom: C;\nX | C -> D;\n", "'X' does not sound, so it can never have been played"),
    ("axiom: C;\nC < (E G) -> D;\n", "chords '( ... )' cannot be used in '<' '>' context"),
    ("axiom: C;\nC E | G | A -> D;\n", "only one '|' may separate what was played before from the predecessor"),
    ("axiom: C;\nC E | -> D;\n", "nothing after '|': write the predecessor after what was played before"),
    ("axiom: C;\nC(x) | G -> D;\n", "they take no parameters"),
    ("axiom: C;\nA < C E | G -> D;\n", "either the word around it ('<' '>') or the music"),
])
def test_context_mistakes_are_reported_where_they_are(text, message):
    with pytest.raises(SourceError) as info:
        lsys_studio.load(text)
    assert message in info.value.diagnostics[0].message


def test_music_context_and_ordinary_productions_rewrite_in_parallel():
    # ordinary productions rewrite everything else in the same step, (m,n) context included
    text = "axiom: C E G A B;\nC E | G -> D;\nA > B -> F;\nB -> C;\n"
    assert words(text, 1)[1] == "C E D F C"


def test_stochastic_music_context_productions_choose_with_their_weights():
    text = "seed 3;\naxiom: C E G;\nC E | G -> D : 0.5;\nC E | G -> A : 0.5;\n"
    picks = {str(derive(lsys_studio.load(text.replace("seed 3", f"seed {s}")), 1))[-1] for s in range(1, 30)}
    assert picks == {"D", "A"}


def test_music_context_programs_print_back_to_the_same_model():
    text = "axiom: C;\n(C E G) -> (G B D);\nC E | G -> D;\n(C E) | (G C) -> D (C E);\n, | C -> E : 1;\n"
    model = lsys_studio.load(text)
    assert lsys_studio.load(model.to_text()).to_text() == model.to_text()
