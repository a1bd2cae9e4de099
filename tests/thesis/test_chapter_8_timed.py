"""The thesis's timed L-systems: Table 8-1 for system (8.3), the birth-age example (8.2), the development
function (8.4-8.5), and the rhythm of (11.3) rendered to a MIDI file and read back with mido."""

from __future__ import annotations

import mido
import pytest
from support.paths import REPO

import lsys_studio
from lsys_studio.develop.engines import timed_system
from lsys_studio.develop.timed import timed_word_text
from lsys_studio.errors import EvaluationError
from lsys_studio.export.midifile import write_midi
from lsys_studio.interpret.select import development_for, perform
from lsys_studio.interpret.timed_music import TimedDevelopment

GRAMMARS = REPO / "grammars"

TABLE_8_1 = {
    0.5: "(A(1), 0.5)",
    1.5: "(A(-1), 0.5) (B(1), 0.5)",
    2.5: "(B(-1), 0.5) (A(1), 0.5) (A(1), 0.5)",
}


@pytest.mark.parametrize("t", sorted(TABLE_8_1))
def test_table_8_1_derivation_function_from_the_axiom(eq_8_3, t):
    assert str(timed_system(eq_8_3).word_at(t)) == TABLE_8_1[t]


@pytest.mark.parametrize("t", sorted(TABLE_8_1))
def test_table_8_1_is_the_text_derive_prints(eq_8_3, t):
    assert timed_word_text(eq_8_3, t) == TABLE_8_1[t]


def test_table_8_1_by_incremental_development_sampled_in_turn(eq_8_3):
    state = timed_system(eq_8_3).state()
    for t in sorted(TABLE_8_1):
        state.advance(t)
        assert str(state.word()) == TABLE_8_1[t]


def test_table_8_1_module_ages_parameters_and_terminal_ages(eq_8_3):
    mods = timed_system(eq_8_3).word_at(2.5).modules()
    assert [(m.name, m.params, m.age, m.terminal, m.birth) for m in mods] == [
        ("B", (-1.0,), 0.5, 1.0, 2.0), ("A", (1.0,), 0.5, 1.0, 2.0), ("A", (1.0,), 0.5, 1.0, 2.0)]


def test_at_the_instant_of_a_rewrite_the_old_module_is_shown_at_its_terminal_age(eq_8_3):
    # Rule 2 of D: (s, lambda, tau + t) while tau + t <= beta.
    assert str(timed_system(eq_8_3).word_at(1.0)) == "(A(1), 1)"
    assert str(timed_system(eq_8_3).word_at(1.0 + 1e-6)) == "(A(-1), 1e-06) (B(1), 1e-06)"


def test_birth_age_expression_of_production_8_2_shortens_the_life():
    # (A(t), 3.0) -> (A(t+1), 3.0/t): the child of A(2) is born aged 1.5 and lives 1.5.
    ts = timed_system(lsys_studio.load("axiom: (A(2), 0);\n(A(t), 3.0) -> (A(t+1), 3.0/t);\n"))
    assert str(ts.word_at(3.5)) == "(A(3), 2)"  # born at 3 aged 1.5
    assert str(ts.word_at(5.0)) == "(A(4), 1.5)"  # born at 4.5 aged 3/3 = 1
    assert ts.word_at(4.5).modules()[0].params == (3.0,)


def test_production_8_2_from_a_1_would_be_born_at_its_terminal_age():
    ts = timed_system(lsys_studio.load("axiom: (A(1), 0);\n(A(t), 3.0) -> (A(t+1), 3.0/t);\n"))
    with pytest.raises(EvaluationError) as info:
        ts.word_at(4)
    assert "born at age 3, not below its terminal age 3" in str(info.value)


def test_production_8_1_with_two_parameters_and_a_condition():
    text = ("axiom: (A(1, 3), 0);\n(A(j, k), 3.0) : j < k -> (B(j * k), 0.0) (C(j + 1, k - 1), 0.5);\n")
    ts = timed_system(lsys_studio.load(text))
    assert str(ts.word_at(3.25)) == "(B(3), 0.25) (C(2,2), 0.75)"


def test_development_function_scales_the_parameters_interpretation_sees():
    # g_s (8.4): lambda' = g_s . lambda; here g grows linearly over the module's life.
    text = "axiom: (F(2), 0);\n(F(l), 4) -> (F(l), 0);\ng_F(l, age, T) = age / T;\n"
    state = timed_system(lsys_studio.load(text)).state()
    state.advance(1.0)
    assert state.developed()[0, 0] == pytest.approx(0.5)
    state.advance(3.0)
    assert state.developed()[0, 0] == pytest.approx(1.5)
    assert state.P[0, 0] == 2.0  # the actual parameter itself never changes with age


def _notes_by_pitch(path):
    mid = mido.MidiFile(str(path))
    ppq = mid.ticks_per_beat
    onsets: dict[int, list[float]] = {}
    ends: dict[int, list[float]] = {}
    for track in mid.tracks:
        now = 0
        for msg in track:
            now += msg.time
            if msg.type == "note_on" and msg.velocity > 0:
                assert msg.channel == 9  # General MIDI drums: channel 10
                onsets.setdefault(msg.note, []).append(now / ppq)
            elif msg.type == "note_off" or (msg.type == "note_on" and msg.velocity == 0):
                ends.setdefault(msg.note, []).append(now / ppq)
    return onsets, ends


KICK, SNARE, CLOSED_HAT, OPEN_HAT = 36, 38, 42, 46


def test_rhythm_11_3_renders_one_4_4_bar_where_a_drummer_expects_it(tmp_path):
    model = lsys_studio.load(GRAMMARS / "rhythm_11_3.lsys")
    dev = development_for(model)
    assert isinstance(dev, TimedDevelopment)
    perf = perform(dev)
    assert perf.end_beats == 4.0
    path = tmp_path / "rhythm.mid"
    write_midi(perf, path)
    onsets, ends = _notes_by_pitch(path)
    assert onsets[KICK] == [0.0, 2.0]  # beats 1 and 3
    assert onsets[SNARE] == [1.0, 3.0]  # the backbeat, 2 and 4
    assert onsets[CLOSED_HAT] == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]  # straight eighths ...
    assert onsets[OPEN_HAT] == [3.5]  # ... opening on the last one
    assert ends[KICK] == [1.0, 3.0] and ends[OPEN_HAT] == [4.0]  # a module's life is its note's life


def test_rhythm_11_3_repeats_bar_after_bar():
    model = lsys_studio.load(GRAMMARS / "rhythm_11_3.lsys")
    perf = perform(development_for(model, beats=16))
    by_pitch: dict[int, list[float]] = {}
    for n in perf.notes():
        by_pitch.setdefault(n.pitch, []).append(n.start_beats)
    for bar in range(4):
        assert [t - 4 * bar for t in by_pitch[KICK] if 4 * bar <= t < 4 * bar + 4] == [0.0, 2.0]
        assert [t - 4 * bar for t in by_pitch[SNARE] if 4 * bar <= t < 4 * bar + 4] == [1.0, 3.0]
        assert [t - 4 * bar for t in by_pitch[OPEN_HAT] if 4 * bar <= t < 4 * bar + 4] == [3.5]


def test_rhythm_as_printed_never_plays_the_snare():
    printed = (GRAMMARS / "rhythm_11_3.lsys").read_text().replace(
        "(S, QN) -> (RS, 0);", "(S, QN) -> (K, 0);").replace("(RS, QN) -> (S, 0);", "(RS, QN) -> (RS, 0);")
    perf = perform(development_for(lsys_studio.load(printed), beats=16))
    assert SNARE not in {n.pitch for n in perf.notes()}
