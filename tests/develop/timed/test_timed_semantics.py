"""Timed development semantics: untimed modules at integer steps (8.5.2.2), death without a matching
production, keyed stochastic choice, the epsilon (8.5.2.8), forward prediction, snapshots, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.timed import EQ_8_3, timed

import lsys_studio
from lsys_studio.develop.engines import timed_system
from lsys_studio.develop.timed import mix_key
from lsys_studio.develop.timed_state import mix_keys
from lsys_studio.errors import EvaluationError, GrowthLimitError, SourceError


def test_untimed_modules_rewrite_at_integer_steps_the_axiom_at_time_0():
    ts = timed("axiom: C;\nC -> E;\nE -> C G C;\nG -> ;\n(X, 1) -> (X, 0);\n")
    assert str(ts.word_at(0)) == "C"  # at the instant of step 0 the axiom is still shown
    assert str(ts.word_at(0.5)) == "E"
    assert str(ts.word_at(1.0)) == "E"
    assert str(ts.word_at(1.5)) == "C G C"
    assert str(ts.word_at(2.5)) == "E E"


def test_structural_untimed_module_costs_no_time():
    ts = timed("module bar;\naxiom: bar;\nbar -> (K, 0) [ (H(0), 0) ];\n(K, 1) -> (K, 0);\n(H(n), 0.5) -> (H(n+1), 0);\n")
    assert str(ts.word_at(0.25)) == "(K, 0.25) [ (H(0), 0.25) ]"
    assert str(ts.word_at(0.75)) == "(K, 0.75) [ (H(1), 0.25) ]"


def test_untimed_module_born_mid_step_waits_for_the_next_integer_step():
    ts = timed("axiom: (A, 0);\n(A, 0.5) -> U;\nU -> V;\n")
    assert str(ts.word_at(0.75)) == "U"
    assert str(ts.word_at(1.25)) == "V"


def test_untimed_module_whose_conditions_fail_is_kept():
    ts = timed("axiom: U(0);\nU(x) : x < 2 -> U(x + 1);\n(T, 1) -> (T, 0);\n")
    assert str(ts.word_at(5.5)) == "U(2)"


def test_timed_module_whose_conditions_fail_dies_at_its_terminal_age():
    ts = timed("axiom: (A(1), 0) (A(-1), 0);\n(A(x), 1) : x > 0 -> (A(x), 0);\n")
    assert str(ts.word_at(0.5)) == "(A(1), 0.5) (A(-1), 0.5)"
    assert str(ts.word_at(1.5)) == "(A(1), 0.5)"


def test_a_symbol_without_productions_never_dies_and_ages_on():
    mods = timed("axiom: (B, 0.25) (A, 0);\n(A, 1) -> (A, 0);\n").word_at(10.0).modules()
    assert mods[0].age == 10.25 and math.isinf(mods[0].terminal)


def test_modules_due_within_epsilon_are_rewritten_in_parallel():
    # 1/3 + 1/3 + 1/3 is not exactly 1.0 in floating point; both children are still due together.
    ts = timed("axiom: (A, 0) (B, 0);\n(A, 1/3) -> (A, 0);\n(B, 1) -> (C, 0);\n")
    state = ts.state()
    state.advance(1.0 + 2e-9)
    assert str(state.word()) == str(ts.word_at(1.0 + 2e-9)) == "(A, 2e-09) (C, 2e-09)"


def test_sampling_between_rewrites_only_compares_with_the_predicted_next_change():
    state = timed_system(lsys_studio.load(EQ_8_3)).state()
    state.advance(1.5)
    assert state.next_change == 2.0
    before = state.word()
    assert state.advance(1.9) == [] and state.next_change == 2.0
    assert np.allclose(state.ages(), [0.9, 0.9]) and str(before).replace("0.5", "0.9") == str(state.word())


def test_advance_returns_the_births_in_time_and_word_order():
    state = timed_system(lsys_studio.load(EQ_8_3)).state()
    births = state.advance(2.5)
    assert [(b.time, b.name, b.params) for b in births] == [
        (0.0, "A", (1.0,)), (1.0, "A", (-1.0,)), (1.0, "B", (1.0,)), (2.0, "B", (-1.0,)), (2.0, "A", (1.0,)),
        (2.0, "A", (1.0,))]


def test_going_back_in_time_is_an_error():
    state = timed_system(lsys_studio.load(EQ_8_3)).state()
    state.advance(2.0)
    with pytest.raises(ValueError, match="already developed to time 2"):
        state.advance(1.0)


def test_snapshot_and_restore_continue_identically():
    state = timed_system(lsys_studio.load(EQ_8_3)).state()
    state.advance(3.3)
    snap = state.snapshot()
    state.advance(6.7)
    first = str(state.word())
    state.restore(snap)
    state.advance(6.7)
    assert str(state.word()) == first


def test_stochastic_choice_is_keyed_to_the_module_not_to_the_sampling():
    text = "seed 7;\naxiom: (A(0), 0);\n(A(x), 0.5) -> (A(x+1), 0) (B(x), 0) : 0.5;\n(A(x), 0.5) -> (B(x), 0) : 0.5;\n" \
           "(B(x), 0.75) -> (A(x), 0);\n"
    ts = timed(text)
    fine, coarse = ts.state(), ts.state()
    for k in range(1, 201):
        fine.advance(k * 0.04)
    coarse.advance(8.0)
    assert str(fine.word()) == str(coarse.word()) == str(ts.word_at(8.0))
    assert str(ts.word_at(8.0)) != str(timed(text.replace("seed 7", "seed 8")).word_at(8.0))


def test_frame_sampling_of_a_growing_system_matches_the_axiom_at_every_frame():
    ts = timed_system(lsys_studio.load(EQ_8_3))
    state = ts.state()
    for frame in range(1, 25 * 9):
        t = frame / 25
        state.advance(t)
        if frame % 13 == 0:
            assert str(state.word()) == str(ts.word_at(t))
    assert len(state) == len(ts.word_at(t)) > 50


def test_keys_mix_the_same_in_python_and_numpy():
    keys = [0, 1, 12345, (1 << 64) - 1, 0x9E3779B97F4A7C15]
    assert mix_keys(np.array(keys, dtype=np.uint64)).tolist() == [mix_key(k) for k in keys]


def test_growth_limit_is_our_error_with_the_size():
    ts = timed("axiom: (A, 0);\n(A, 0.1) -> (A, 0) (A, 0);\n")
    ts.size_limit = 1000
    with pytest.raises(GrowthLimitError, match="more than the limit of 1,000"):
        ts.word_at(5)
    with pytest.raises(GrowthLimitError):
        ts.state().advance(5)


def test_division_by_zero_names_the_module_and_time():
    ts = timed("axiom: (A(0), 0);\n(A(x), 1) -> (A(1/x), 0);\n")
    for run in (lambda: ts.word_at(1.5), lambda: ts.state().advance(1.5)):
        with pytest.raises(EvaluationError, match=r"division by zero \(rewriting A\(0\) at time 1\)"):
            run()


@pytest.mark.parametrize("production", ["(A(x), 1) -> (A((x - x) ^ (-1)), 0);",
                                        "(A(x), 1) : (x - x) ^ (-1) > 0 -> (A(x), 0);"])
def test_a_function_error_in_the_vectorised_step_names_the_module_and_time(production):
    # 0 ^ -1 raises inside numpy's element loop (not an inf to spot afterwards): still a located error
    ts = timed(f"axiom: (A(0), 0);\n{production}\n")
    for run in (lambda: ts.word_at(1.5), lambda: ts.state().advance(1.5)):
        with pytest.raises(EvaluationError, match=r"0 \^ -1 is not a real number \(rewriting A\(0\) at time 1\)"):
            run()


def test_a_chord_predecessor_cannot_be_timed():
    with pytest.raises(EvaluationError, match="chord predecessor"):
        timed("axiom: (X, 0);\n(X, 1) -> (X, 0);\n(C E G) -> (G B D);\n")


def test_timed_temporal_context_looks_at_onsets_before_the_birth():
    # In timed development "before" is what started before the module was born: G (born at 2 after C at 0
    # and E at 1) becomes D at its death; the G born later after F does not.
    text = ("axiom: (C, 0);\n(C, 1) -> (E, 0);\n(E, 1) -> (G, 0);\n(G, 1) -> (F, 0);\n(F, 1) -> (G, 0);\n"
            "C E | (G, 1) -> (D, 0);\n(D, 1) -> (F, 0);\n")
    ts = timed(text)
    assert str(ts.word_at(3.5)) == "(D, 0.5)"
    assert str(ts.word_at(4.5)) == "(F, 0.5)"
    assert str(ts.word_at(5.5)) == "(G, 0.5)"
    assert str(ts.word_at(6.5)) == "(F, 0.5)"  # F G | G: not preceded by C E, so G -> F
    coarse, fine = ts.state(), ts.state()
    coarse.advance(6.5)
    for k in range(1, 66):
        fine.advance(k / 10)
    assert str(coarse.word()) == str(fine.word()) == "(F, 0.5)"


def test_timed_chord_context_notes_born_together_are_one_onset():
    text = ("axiom: (C, 0) (E, 0);\n(C, 1) -> (G, 0);\n(E, 1) -> ;\n(C E) | (G, 1) -> (B, 0);\n")
    assert str(timed(text).word_at(2.5)) == "(B, 0.5)"
    later = text.replace("axiom: (C, 0) (E, 0);", "axiom: (C, 0) (X, 0);\n(X, 0.5) -> (E, 0);")
    assert str(timed(later).word_at(2.5)) == ""  # E sounded after C, not with it: G dies unmatched


@pytest.mark.parametrize("text, message, caret", [
    ("axiom: A;\n(A, 1) -> B;\n(A, 2) -> C;\n", "'A' has terminal age 2 here but terminal age 1 on line 2", "    ^"),
    ("axiom: A;\n(A, 1) -> B;\nA -> C;\n", "'A' has no terminal age here but terminal age 1 on line 2", "    ^"),
    ("axiom: A;\n(A, 0) -> B;\n", "the terminal age of 'A' must be greater than 0, not 0", "        ^"),
    ("axiom: A(1);\n(A(x), x) -> B;\n", "unknown name 'x'", "           ^"),
    ("axiom: (C, G);\n", "'(C, G)' reads as a timed module with birth age 'G', an unknown name; chord notes are "
                         "separated by spaces: '(C G)'", "               ^"),
    ("axiom: A;\nA -> (B C, 0);\n", "a timed module '(A, age)' holds one module before its age", "               ^"),
    ("axiom: A;\nA -> B;\nx(a) = a;\n", "only a development function is written 'NAME(...) = expression;'", "    ^"),
    ("axiom: A(1);\nA(x) -> A(x);\ng_A(age, T) = age;\n", "g_A names 0 parameter(s) before the age and terminal "
                                                        "age, but 'A' has 1", "    ^"),
    ("axiom: A;\ng_Q(age, T) = age;\n", "g_Q: no module 'Q' appears in this program", "    ^"),
])
def test_timed_syntax_errors_have_a_message_and_a_caret(text, message, caret):
    with pytest.raises(SourceError) as info:
        lsys_studio.load(text)
    d = info.value.diagnostics[0]
    assert message in d.message
    assert d.format().splitlines()[-1].startswith(caret)


def test_timed_programs_print_back_to_the_same_model():
    text = EQ_8_3 + "g_A(i, age, T) = age / T;\n"
    model = lsys_studio.load(text)
    again = lsys_studio.load(model.to_text())
    assert again.to_text() == model.to_text()
    assert again.productions[0].terminal_age == 1.0 and again.development[0].age == "age"
    assert model.is_timed and not lsys_studio.load("axiom: A;\nA -> B;\n").is_timed


def test_timed_interval_context_transposes_the_answer():
    text = ("set context_intervals = 1;\naxiom: (D, 0);\n(D, 1) -> (F#, 0);\n(F#, 1) -> (A, 0);\n(A, 1) -> ;\n"
            "C E | (G, 1) -> (D, 0);\n")
    assert str(timed(text).word_at(3.5)) == "(E, 0.5)"  # D F# A is C E G a tone up: the answer D moves to E
