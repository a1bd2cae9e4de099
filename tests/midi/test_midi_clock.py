"""MIDI clock: pulses on the tempo map, transport messages, and a follower recovering tempo and position."""

from fractions import Fraction

import pytest
from hypothesis import given
from hypothesis import strategies as st

from lsys_studio.midi.clock import PPQ, ClockFollower, ClockGenerator
from lsys_studio.timing.tempo import TempoMap, TimingError

T0 = 5_000_000_000


def test_pulses_follow_the_tempo_map_exactly():
    gen = ClockGenerator(TempoMap([(0, 120), (1, 60)]))
    times = [t for t, _ in gen.pulses(0, 0, 2)]
    assert len(times) == 2 * PPQ
    assert times[1] == round(1e9 / 48)
    assert times[24] == 500_000_000 and times[25] == 500_000_000 + round(1e9 / 24)


def test_pulses_from_the_middle_of_a_pulse_start_at_the_next_one():
    first = next(ClockGenerator().pulses(Fraction(1, 48), 0))
    assert first == (round(1e9 / 96), b"\xf8")


def test_play_from_zero_sends_start_then_pulses():
    stream = list(ClockGenerator().play(0, T0, 1))
    assert stream[0] == (T0 - 1_000_000, b"\xfa")
    assert stream[1] == (T0, b"\xf8")
    assert len(stream) == 1 + PPQ


def test_play_from_elsewhere_sends_song_position_and_continue_on_a_sixteenth():
    stream = list(ClockGenerator().play(Fraction(9, 8), T0, 2))  # rounds up to beat 1.25 = sixteenth 5
    assert stream[0][1] == bytes((0xF2, 5, 0)) and stream[1][1] == b"\xfb"
    assert stream[2][0] == T0 + 62_500_000  # 1/8 beat later at 120 bpm


def test_song_position_off_the_grid_is_an_error():
    with pytest.raises(TimingError):
        ClockGenerator.song_position(Fraction(1, 3))


def feed(follower, events):
    for t, msg in events:
        follower.feed(msg, t)


@pytest.mark.parametrize("bpm", [60, 120, 133.5, 200])
def test_follower_recovers_the_tempo(bpm):
    follower = ClockFollower()
    feed(follower, ClockGenerator(TempoMap([(0, bpm)])).play(0, T0, 16))
    assert follower.bpm == pytest.approx(bpm, rel=1e-6)


def test_follower_position_from_start():
    follower = ClockFollower()
    events = list(ClockGenerator().play(0, T0, 8))
    feed(follower, events[:2])
    assert follower.position(T0).beats == 0 and follower.position(T0).state == "playing"
    feed(follower, events[2:])
    t = events[-1][0] + 10_000_000  # half a pulse later
    state, beats, bpm = follower.position(t)
    assert state == "playing"
    assert beats == pytest.approx(8 - 1 / 24 + 0.5 / 24, abs=1e-3)


def test_follower_stop_song_position_and_continue():
    follower = ClockFollower()
    gen = ClockGenerator()
    feed(follower, gen.play(0, T0, 2))
    follower.feed(gen.stop(), T0 + 10**9)
    assert follower.position(T0 + 2 * 10**9) == ("stopped", 2.0, pytest.approx(120))
    epoch = follower.epoch
    resume = list(gen.play(4, T0 + 3 * 10**9, 5))
    feed(follower, resume[:3])  # song position, continue, first pulse
    assert follower.epoch > epoch
    assert follower.position(T0 + 3 * 10**9) == ("playing", 4.0, pytest.approx(120))
    feed(follower, resume[3:])
    assert follower.position(resume[-1][0]).beats == pytest.approx(5 - 1 / 24)


def test_pulses_while_stopped_only_refine_tempo():
    follower = ClockFollower()
    feed(follower, ClockGenerator(TempoMap([(0, 90)])).pulses(0, T0, 4))
    assert follower.position(T0 + 10**10) == ("stopped", 0.0, pytest.approx(90))


def test_dropped_pulses_do_not_disturb_tempo():
    follower = ClockFollower()
    events = [e for i, e in enumerate(ClockGenerator().pulses(0, T0, 16)) if i % 10 != 3]
    feed(follower, events)
    assert follower.bpm == pytest.approx(120, rel=1e-3)


@given(st.lists(st.tuples(st.integers(0, 10**8), st.binary(max_size=6)), max_size=50))
def test_follower_never_raises(garbage):
    follower = ClockFollower()
    t = T0
    for dt, data in garbage:
        t += dt
        follower.feed(data, t)
        follower.position(t)


def test_a_pause_in_the_clock_restarts_timing_but_keeps_the_tempo():
    follower = ClockFollower()
    feed(follower, ClockGenerator(TempoMap([(0, 100)])).pulses(0, T0, 4))
    assert follower.bpm == pytest.approx(100, rel=1e-6)
    later = T0 + 10 * 10**9
    feed(follower, ClockGenerator(TempoMap([(0, 140)])).pulses(0, later, 1))
    assert 90 < follower.bpm < 150  # never the nonsense a 7-second "pulse interval" would give
    feed(follower, ClockGenerator(TempoMap([(0, 140)])).pulses(1, later + round(60e9 / 140), 9))
    assert follower.bpm == pytest.approx(140, rel=1e-3)


def test_two_pulses_stamped_together_give_no_zero_period():
    # a busy machine reads a burst of clock bytes late and stamps them alike; the follower must not take a
    # zero interval as the period (that divided by zero in the MIDI reader thread on the next pulse)
    follower = ClockFollower()
    events = list(ClockGenerator().play(0, T0, 2))
    start, first, *rest = events
    follower.feed(start[1], start[0])
    follower.feed(first[1], first[0])
    follower.feed(rest[0][1], first[0])  # the second pulse, stamped with the first's time
    feed(follower, rest[1:])
    state, beats, bpm = follower.position(events[-1][0])
    assert state == "playing" and bpm == pytest.approx(120, rel=0.01)
