"""SMPTE timecode: drop-frame arithmetic, seconds, subframes, parsing; cross-checked with PyPI `timecode`."""

from fractions import Fraction

import pytest
import timecode as pypi_timecode
from hypothesis import given
from hypothesis import strategies as st

from lsys_studio.timing.smpte import FrameRate, Timecode, frames_to_hmsf, hmsf_to_frames, parse_timecode

DF = FrameRate.FPS_2997_DF
PYPI_RATE = {FrameRate.FPS_24: "24", FrameRate.FPS_25: "25", DF: "29.97", FrameRate.FPS_30: "30"}


def test_drop_frame_skips_frames_0_and_1_at_each_minute():
    assert str(parse_timecode("00:00:59;29") + 1) == "00:01:00;02"
    assert str(parse_timecode("00:01:59;29") + 1) == "00:02:00;02"


def test_drop_frame_keeps_frames_at_each_tenth_minute():
    assert str(parse_timecode("00:09:59;29") + 1) == "00:10:00;00"
    assert str(parse_timecode("00:10:00;00") + 1) == "00:10:00;01"
    assert str(parse_timecode("00:10:59;29") + 1) == "00:11:00;02"


def test_drop_frame_going_backwards_over_a_minute():
    assert str(parse_timecode("00:01:00;02") - 1) == "00:00:59;29"
    assert str(parse_timecode("00:10:00;00") - 1) == "00:09:59;29"


def test_drop_frame_known_counts():
    assert parse_timecode("00:10:00;00").frame_count == 17982
    assert parse_timecode("01:00:00;00").frame_count == 107892
    assert parse_timecode("00:01:00;02").frame_count == 1800


def test_dropped_labels_do_not_exist():
    with pytest.raises(ValueError, match="drop-frame"):
        Timecode(0, 1, 0, 0, rate=DF)
    with pytest.raises(ValueError, match="drop-frame"):
        parse_timecode("00:05:00;01")
    assert Timecode(0, 10, 0, 0, rate=DF).frame_count == 17982


def test_one_hour_of_drop_frame_labels_is_one_real_hour_to_within_a_frame():
    seconds = parse_timecode("01:00:00;00").to_seconds()
    assert seconds == Fraction(107892 * 1001, 30000)
    assert abs(seconds - 3600) < Fraction(1001, 30000)


def test_non_drop_2997_runs_slow_against_labels():
    tc = parse_timecode("01:00:00:00", "29.97")
    assert tc.frame_count == 108000
    assert tc.to_seconds() == Fraction(3603.6).limit_denominator(10)


@pytest.mark.parametrize("rate,frames", [(FrameRate.FPS_24, 24), (FrameRate.FPS_25, 25), (FrameRate.FPS_30, 30)])
def test_integer_rates_one_second_is_nominal_frames(rate, frames):
    assert Timecode(0, 0, 1, 0, rate=rate).frame_count == frames
    assert Timecode(0, 0, 1, 0, rate=rate).to_seconds() == 1


def test_seconds_to_timecode_floors_to_the_subframe():
    assert Timecode.from_seconds(3600, FrameRate.FPS_25) == Timecode(1, 0, 0, 0)
    assert Timecode.from_seconds(Fraction(1, 50), FrameRate.FPS_25) == Timecode(0, 0, 0, 0, 50)
    assert Timecode.from_seconds(3600, DF).format(True) == "01:00:00;00.10"


def test_display_formats():
    assert str(Timecode(1, 2, 3, 4)) == "01:02:03:04"
    assert str(Timecode(1, 2, 3, 4, 5)) == "01:02:03:04.05"
    assert Timecode(1, 2, 3, 4).format(subframes=True) == "01:02:03:04.00"
    assert str(Timecode(1, 0, 0, 0, rate=DF)) == "01:00:00;00"


def test_parse_user_strings():
    assert parse_timecode("01:00:00:00") == Timecode(1, 0, 0, 0, rate=FrameRate.FPS_25)
    assert parse_timecode("01:00:00;00") == Timecode(1, 0, 0, 0, rate=DF)
    assert parse_timecode("01:00:00:00", "29.97df") == Timecode(1, 0, 0, 0, rate=DF)
    assert parse_timecode(" 00:00:01:12.50 ", FrameRate.FPS_24).to_seconds() == Fraction(73, 48)


@pytest.mark.parametrize("text", ["1:00:00", "01:00:00:25", "01:61:00:00", "24:00:00:00", "x", "01:00:00:00.100"])
def test_bad_timecodes_are_rejected(text):
    with pytest.raises(ValueError):
        parse_timecode(text)


def test_drop_frame_separator_with_non_drop_rate_is_an_error():
    with pytest.raises(ValueError, match="drop-frame"):
        parse_timecode("01:00:00;00", FrameRate.FPS_25)


def test_frame_rate_parsing():
    assert FrameRate.parse("29.97df") is DF
    assert FrameRate.parse("2997df") is DF
    assert FrameRate.parse("29.97") is FrameRate.FPS_2997_NDF
    assert FrameRate.parse(25) is FrameRate.FPS_25
    with pytest.raises(ValueError, match="choose one of"):
        FrameRate.parse("23.976")


def test_wraps_at_24_hours():
    assert str(Timecode(23, 59, 59, 24) + 1) == "00:00:00:00"
    assert str(Timecode(0, 0, 0, 0) - 1) == "23:59:59:24"
    assert frames_to_hmsf(DF.frames_per_day, DF) == (0, 0, 0, 0)


def test_difference_and_order():
    a, b = parse_timecode("01:00:00:00"), parse_timecode("01:00:01:05")
    assert b - a == 30
    assert a < b and a <= a


def test_rate_conversion_keeps_real_time():
    assert parse_timecode("00:00:02:00", FrameRate.FPS_24).with_rate(FrameRate.FPS_25) == Timecode(0, 0, 2, 0)


@pytest.mark.parametrize("rate", list(PYPI_RATE))
@given(count=st.integers(0, 24 * 3600 * 30 - 1000))
def test_labels_agree_with_pypi_timecode(rate, count):
    count %= rate.frames_per_day
    ours = Timecode.from_frames(count, rate)
    theirs = pypi_timecode.Timecode(PYPI_RATE[rate], frames=count + 1)  # theirs counts from 1
    assert str(ours) == str(theirs)


@pytest.mark.parametrize("rate", list(FrameRate))
@given(count=st.integers(0, 24 * 3600 * 30))
def test_frames_label_round_trip(rate, count):
    count %= rate.frames_per_day
    assert hmsf_to_frames(*frames_to_hmsf(count, rate), rate) == count


@pytest.mark.parametrize("rate", list(FrameRate))
@given(count=st.integers(0, 10**6), sub=st.integers(0, 99))
def test_seconds_round_trip(rate, count, sub):
    tc = Timecode.from_frames(count, rate, sub)
    assert Timecode.from_seconds(tc.to_seconds(), rate) == tc
