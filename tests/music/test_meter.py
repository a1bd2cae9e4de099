"""Bars:beats:ticks over the piece's time signatures (music.meter): display, entry, meter changes."""

from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lsys_studio.music.events import Note, Performance, TimeSignature
from lsys_studio.music.meter import Meter, format_bbt, parse_bbt


def test_bbt_in_common_time():
    assert format_bbt(0) == "1:1:000"
    assert format_bbt(Fraction(9, 2)) == "2:1:240"
    assert format_bbt(Fraction(7, 480)) == "1:1:007"
    assert parse_bbt("2:1:240") == Fraction(9, 2)
    assert parse_bbt("3") == 8
    assert parse_bbt("3.2") == 9


def test_bbt_beat_is_the_signature_denominator():
    six_eight = TimeSignature(0, 6, 8)
    assert six_eight.bar_length == 3
    assert format_bbt(Fraction(7, 2), six_eight) == "2:2:000"
    assert parse_bbt("2:2:240", six_eight) == Fraction(15, 4)


def test_bbt_rounding_carries_into_next_bar():
    assert format_bbt(Fraction(3999999, 1000000)) == "2:1:000"


def test_bbt_with_meter_changes():
    meter = Meter([TimeSignature(8, 3, 4), TimeSignature(14, 6, 8)])
    assert format_bbt(8, meter) == "3:1:000"
    assert format_bbt(13, meter) == "4:3:000"
    assert format_bbt(14, meter) == "5:1:000"
    assert format_bbt(Fraction(35, 2), meter) == "6:2:000"
    assert parse_bbt("6:2", meter) == Fraction(35, 2)
    assert meter.signature_at(10) == TimeSignature(8, 3, 4)


def test_meter_change_off_a_bar_line_is_rejected():
    with pytest.raises(ValueError, match="bar line"):
        Meter([TimeSignature(6, 3, 4)])


@pytest.mark.parametrize("text", ["", "0:1:000", "1:0", "1:5:000", "1:1:480", "a:b", "-1"])
def test_bad_bbt_strings_are_rejected(text):
    with pytest.raises(ValueError):
        parse_bbt(text)


def test_bad_time_signature_is_rejected():
    with pytest.raises(ValueError):
        TimeSignature(0, 3, 5)


@settings(deadline=None)  # judged on content only: the shared machine's load varies
@given(st.fractions(min_value=0, max_value=400).map(lambda f: Fraction(round(f * 480), 480)))
def test_bbt_round_trip_on_tick_grid(beats):
    meter = Meter([TimeSignature(8, 3, 4), TimeSignature(14, 6, 8)])
    assert parse_bbt(format_bbt(beats, meter), meter) == beats


def test_meter_reads_the_pieces_own_signature_events():
    """The one TimeSignature: a performance's events give the bars the display counts."""
    perf = Performance((Note(0, 1, 60, player="p"), TimeSignature(0, 3, 4), TimeSignature(6, 6, 8)))
    meter = Meter(perf.of_type(TimeSignature))
    assert format_bbt(6, meter) == "3:1:000"
    assert format_bbt(Fraction(15, 2), meter) == "3:4:000"
    assert meter.signature_at(7) == TimeSignature(6, 6, 8)
