"""Tempo map: exact conversions, step changes, round trips (bars:beats:ticks: tests/music/test_meter.py)."""

from fractions import Fraction

import pytest
from hypothesis import given
from hypothesis import strategies as st

from lsys_studio.timing.tempo import TempoMap, as_fraction, seconds_to_ns


def test_default_tempo_is_120_bpm_half_a_second_per_beat():
    tm = TempoMap()
    assert tm.bpm_at(0) == 120
    assert tm.seconds_at(1) == Fraction(1, 2)
    assert tm.beats_at(3) == 6
    assert tm.ns_at(1) == 500_000_000


def test_step_changes_are_piecewise_exact():
    tm = TempoMap([(4, 60), (8, 240)])
    assert tm.seconds_at(4) == 2
    assert tm.seconds_at(6) == 4
    assert tm.seconds_at(8) == 6
    assert tm.seconds_at(12) == 7
    assert tm.beats_at(7) == 12
    assert tm.beats_at(Fraction(5, 2)) == Fraction(9, 2)
    assert tm.bpm_at(Fraction(79, 10)) == 60


def test_change_at_beat_zero_replaces_default_and_later_duplicate_wins():
    tm = TempoMap([(0, 90), (2, 100), (2, 60)])
    assert [(c.start_beats, c.bpm) for c in tm.changes] == [(0, 90), (2, 60)]


def test_accepts_objects_with_start_beats_and_bpm():
    class Tempo:
        start_beats = 2
        bpm = 60.0

    assert TempoMap([Tempo()]).seconds_at(3) == 2


def test_floats_are_read_as_their_decimal_value():
    assert as_fraction(0.1) == Fraction(1, 10)
    assert TempoMap([(0, 133.33)]).bpm_at(0) == Fraction(13333, 100)


def test_negative_times_extrapolate_the_first_tempo():
    assert TempoMap([(0, 60)]).seconds_at(-1) == -1
    assert TempoMap([(0, 60)]).beats_at(-2) == -2


@pytest.mark.parametrize("bad", [0, -5])
def test_non_positive_tempo_is_rejected(bad):
    with pytest.raises(ValueError, match="positive"):
        TempoMap([(0, bad)])


def test_negative_change_beat_is_rejected():
    with pytest.raises(ValueError, match="negative"):
        TempoMap([(-1, 100)])


def test_nanoseconds_round_to_nearest():
    assert seconds_to_ns(Fraction(1, 3)) == 333_333_333
    assert TempoMap([(0, 90)]).ns_at(1) == 666_666_667


changes = st.lists(
    st.tuples(st.fractions(min_value=0, max_value=64, max_denominator=16), st.integers(20, 300)), max_size=6
)


@given(changes, st.fractions(min_value=0, max_value=200, max_denominator=960))
def test_beats_seconds_round_trip_is_exact(chs, beats):
    tm = TempoMap(chs)
    assert tm.beats_at(tm.seconds_at(beats)) == beats


@given(changes, st.fractions(min_value=0, max_value=100), st.fractions(min_value=0, max_value=100))
def test_seconds_grow_with_beats(chs, a, b):
    tm = TempoMap(chs)
    assert (tm.seconds_at(a) <= tm.seconds_at(b)) == (a <= b)
