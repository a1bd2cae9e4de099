"""MTC generation and chasing with synthetic clocks: lock, tracking, relocation, free-wheel, robustness."""

import random
from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lsys_studio.midi.mtc import ChaseState, MtcChaser, MtcGenerator
from lsys_studio.timing.smpte import FrameRate, parse_timecode

T0 = 1_000_000_000  # arbitrary start of the synthetic clock
DF = FrameRate.FPS_2997_DF
F25 = FrameRate.FPS_25


def stream(start="01:00:00:00", rate=F25, seconds=2.0, t0=T0, speed=1.0, reverse=False, jitter_ns=0, seed=1):
    """(arrival_ns, bytes) of a DAW sending MTC: ideal sender times scaled by 1/speed, plus jitter."""
    gen = MtcGenerator(rate)
    count = int(seconds * 4 * float(rate.fps))
    rng = random.Random(seed)
    out = []
    for t, msg in gen.quarter_frames(parse_timecode(start, rate), 0, count, reverse=reverse):
        out.append((t0 + int(t / speed) + rng.randint(0, jitter_ns), msg))
    return out


def feed_all(chaser, events):
    for t, msg in events:
        chaser.feed(msg, t)


def frame_ns(rate):
    return 1e9 / float(rate.fps)


def test_generator_sends_four_quarter_frames_per_frame_in_piece_order():
    events = list(MtcGenerator(F25).quarter_frames(parse_timecode("01:00:00:00"), 0, 16))
    assert [t for t, _ in events[:5]] == [0, 10_000_000, 20_000_000, 30_000_000, 40_000_000]
    assert [m[1] >> 4 for _, m in events] == list(range(8)) * 2
    assert events[8][1] == bytes((0xF1, 0x02))  # second set carries frame 2


def test_generator_starts_between_frames_at_the_next_frame_boundary():
    first = next(MtcGenerator(F25).quarter_frames(Fraction(1, 100), 0))
    assert first == (30_000_000, bytes((0xF1, 0x01)))


def test_generator_at_2997_never_drifts():
    events = list(MtcGenerator(DF).quarter_frames(0, 0, 4 * 30000 + 1))
    assert events[-1][0] == 1001 * 1_000_000_000 // 1  # 30000 frames of 1001/30000 s = 1001 s


def test_full_frame_on_locate():
    assert MtcGenerator(F25).full_frame(3600).hex(" ") == "f0 7f 7f 01 01 21 00 00 00 f7"


@pytest.mark.parametrize("rate,start", [(F25, "01:00:00:00"), (DF, "01:00:00;00"), (FrameRate.FPS_24, "00:59:59:00"),
                                        (FrameRate.FPS_30, "10:00:00:00")])
def test_locks_on_the_eighth_quarter_frame_at_assembled_time_plus_175_frames(rate, start):
    chaser = MtcChaser()
    events = stream(start, rate, seconds=0.5)
    feed_all(chaser, events[:7])
    assert chaser.position(events[6][0]).state is ChaseState.STOPPED
    chaser.feed(events[7][1], events[7][0])
    state, seconds, speed = chaser.position(events[7][0])
    assert state is ChaseState.LOCKED and speed == pytest.approx(1.0)
    expected = parse_timecode(start, rate).to_seconds() + Fraction(7, 4) / rate.fps
    assert seconds == pytest.approx(float(expected), abs=1e-9)
    assert chaser.rate is rate
    assert chaser.lock_time_ns - events[0][0] <= 2.25 * frame_ns(rate)


def test_joining_mid_set_locks_at_the_end_of_the_next_complete_set():
    chaser = MtcChaser()
    events = stream(seconds=0.5)
    feed_all(chaser, events[3:16])
    assert chaser.lock_time_ns == events[15][0]


def test_tracks_position_and_speed_through_jitter():
    chaser = MtcChaser()
    events = stream(seconds=4.0, jitter_ns=1_333_000)
    feed_all(chaser, events)
    t_last = events[-1][0]
    state, seconds, speed = chaser.position(t_last + 5_000_000)
    sender_seconds = 3600 + (t_last + 5_000_000 - T0) / 1e9 - 0.000_666  # mean jitter delays arrivals
    assert state is ChaseState.LOCKED
    assert seconds == pytest.approx(sender_seconds, abs=0.0015)
    assert speed == pytest.approx(1.0, abs=0.002)


@pytest.mark.parametrize("speed", [0.999, 1.02])
def test_learns_the_senders_speed(speed):
    chaser = MtcChaser()
    feed_all(chaser, stream(seconds=6.0, speed=speed))
    assert chaser.position(T0 + int(6e9 / speed)).speed == pytest.approx(speed, rel=1e-4)


def test_drop_frame_position_stays_continuous_across_a_minute_boundary():
    chaser = MtcChaser()
    events = stream("00:00:58;00", DF, seconds=4.0)
    feed_all(chaser, events)
    t = events[-1][0]
    expected = parse_timecode("00:00:58;00").to_seconds() + Fraction(t - T0, 10**9)
    assert chaser.position(t).seconds == pytest.approx(float(expected), abs=1e-6)
    assert str(chaser.timecode(t)).startswith("00:01:02;0")
    assert chaser.epoch == 1


def test_follows_a_jump_within_two_frames_and_a_quarter():
    chaser = MtcChaser()
    first = stream(seconds=1.0)
    feed_all(chaser, first)
    t_jump = first[-1][0] + 10_000_000
    second = stream("01:02:00:00", seconds=1.0, t0=t_jump)
    feed_all(chaser, second[:8])
    state, seconds, _ = chaser.position(second[7][0])
    assert state is ChaseState.LOCKED and chaser.epoch == 2
    assert seconds == pytest.approx(3720 + 7 / 4 / 25, abs=1e-9)


def test_a_jump_of_one_frame_is_followed_without_relocating():
    chaser = MtcChaser()
    first = stream(seconds=1.0)
    feed_all(chaser, first)
    t_jump = first[-1][0] + 10_000_000
    feed_all(chaser, stream("01:00:01:02", seconds=0.5, t0=t_jump))  # one frame ahead of where it was
    t = t_jump + 400_000_000
    assert chaser.position(t).state is ChaseState.LOCKED and chaser.epoch == 1
    assert chaser.position(t).seconds == pytest.approx(3601 + 2 / 25 + 0.4, abs=1e-4)


def test_a_set_completed_by_an_early_piece_does_not_shift_the_position():
    chaser = MtcChaser()
    events = stream(seconds=1.0)
    feed_all(chaser, events[:22])
    chaser.feed(events[23][1], events[22][0] + 50_000)  # piece 7 arrives a slot early, piece 6 after it
    feed_all(chaser, events[22:23] + events[24:])
    t = events[-1][0]
    assert chaser.position(t).seconds == pytest.approx(3600 + (t - T0) / 1e9, abs=1e-4)


def test_free_wheels_eight_frames_then_stops():
    chaser = MtcChaser()
    events = stream(seconds=1.0)
    feed_all(chaser, events)
    t_last = events[-1][0]
    assert chaser.position(t_last + 20_000_000).state is ChaseState.LOCKED
    coasting = chaser.position(t_last + 100_000_000)
    assert coasting.state is ChaseState.FREEWHEELING
    assert coasting.seconds == pytest.approx(3600 + (t_last + 100_000_000 - T0) / 1e9, abs=1e-4)
    assert chaser.position(t_last + 8 * 40_000_000 + 60_000_000).state is ChaseState.STOPPED
    stopped = chaser.position(t_last + 10**9)
    assert stopped.speed == 0 and stopped.seconds == pytest.approx(3600 + (t_last - T0) / 1e9, abs=1e-6)


def test_free_wheel_length_is_configurable():
    chaser = MtcChaser(freewheel_frames=2)
    events = stream(seconds=1.0)
    feed_all(chaser, events)
    assert chaser.position(events[-1][0] + 150_000_000).state is ChaseState.STOPPED


def test_resumes_from_free_wheel_without_waiting_for_a_set():
    chaser = MtcChaser()
    events = stream(seconds=1.0)
    feed_all(chaser, events[:40])
    assert chaser.position(events[52][0]).state is ChaseState.FREEWHEELING
    chaser.feed(events[53][1], events[53][0])
    assert chaser.state is ChaseState.LOCKED and chaser.epoch == 1


def test_full_frame_locates_and_stops():
    chaser = MtcChaser()
    feed_all(chaser, stream(seconds=1.0))
    t = T0 + 2 * 10**9
    chaser.feed(MtcGenerator(F25).full_frame(parse_timecode("00:10:00:00")), t)
    assert chaser.position(t) == (ChaseState.STOPPED, 600.0, 0.0)
    assert chaser.epoch == 2
    feed_all(chaser, stream("00:10:00:00", seconds=0.2, t0=t + 10**8))
    assert chaser.position(t + 10**8 + 70_000_000).state is ChaseState.LOCKED


def test_reverse_timecode_locks_with_negative_speed():
    chaser = MtcChaser()
    events = stream("01:00:10:00", seconds=2.0, reverse=True)
    feed_all(chaser, events[:8])
    assert chaser.lock_time_ns == events[7][0]
    assert chaser.position(events[7][0]).seconds == pytest.approx(3610.0, abs=1e-9)
    feed_all(chaser, events[8:])
    state, seconds, speed = chaser.position(events[-1][0])
    assert state is ChaseState.LOCKED and speed == pytest.approx(-1.0, abs=1e-3)
    assert seconds == pytest.approx(3610 + 7 / 100 - (events[-1][0] - T0) / 1e9, abs=1e-4)


def test_rate_override_reads_code_3_as_2997_non_drop():
    chaser = MtcChaser(rate=FrameRate.FPS_2997_NDF)
    feed_all(chaser, stream("01:00:00:00", FrameRate.FPS_2997_NDF, seconds=2.0))
    assert chaser.rate is FrameRate.FPS_2997_NDF
    assert chaser.position(T0 + 2 * 10**9).speed == pytest.approx(1.0, abs=1e-4)


def test_dropped_duplicated_and_reordered_quarter_frames_keep_the_lock():
    chaser = MtcChaser()
    events = stream(seconds=3.0)
    mangled = []
    for i, (t, msg) in enumerate(events):
        if i % 17 == 5:
            continue  # dropped
        mangled.append((t, msg))
        if i % 23 == 7:
            mangled.append((t + 100_000, msg))  # duplicated
    for i in range(30, len(mangled) - 1, 41):  # reordered pairs
        (ta, a), (tb, b) = mangled[i], mangled[i + 1]
        mangled[i], mangled[i + 1] = (ta, b), (tb, a)
    feed_all(chaser, mangled)
    t = events[-1][0]
    state, seconds, _ = chaser.position(t)
    assert state is ChaseState.LOCKED and chaser.epoch == 1
    assert seconds == pytest.approx(3600 + (t - T0) / 1e9 + 0.0, abs=0.001)


messages = st.one_of(
    st.binary(min_size=1, max_size=12),
    st.tuples(st.just(0xF1), st.integers(0, 255)).map(bytes),
    st.builds(lambda h, m, s, f, r: bytes((0xF0, 0x7F, 0x7F, 1, 1, (r << 5) | h, m, s, f, 0xF7)),
              st.integers(0, 31), st.integers(0, 127), st.integers(0, 127), st.integers(0, 127), st.integers(0, 3)),
)


@settings(max_examples=200, deadline=None)
@given(garbage=st.lists(st.tuples(st.integers(0, 50_000_000), messages), max_size=60),
       rate=st.sampled_from([F25, DF]))
def test_garbage_never_raises_and_clean_timecode_relocks(garbage, rate):
    chaser = MtcChaser()
    t = T0
    for dt, msg in garbage:
        t += dt
        chaser.feed(msg, t)
        chaser.position(t)
    t0 = t + 10**9  # a second of silence, then clean timecode
    clean = stream("01:00:00:00" if rate is F25 else "01:00:00;00", rate, seconds=0.5, t0=t0)
    feed_all(chaser, clean)
    state, seconds, _ = chaser.position(clean[-1][0])
    assert state is ChaseState.LOCKED and chaser.rate is rate
    expected = parse_timecode("01:00:00:00", rate).to_seconds() + Fraction(clean[-1][0] - t0, 10**9)
    assert seconds == pytest.approx(float(expected), abs=1e-6)


@settings(max_examples=100, deadline=None)
@given(drop=st.sets(st.integers(0, 199), max_size=30), dup=st.sets(st.integers(0, 199), max_size=30),
       swap=st.sets(st.integers(0, 198), max_size=15))
def test_mangled_streams_never_lose_the_position(drop, dup, swap):
    events = stream(seconds=2.0)
    out = []
    for i, e in enumerate(events):
        if i not in drop:
            out.append(e)
        if i in dup:
            out.append((e[0] + 50_000, e[1]))
    for i in sorted(swap):
        if i + 1 < len(out):
            (ta, a), (tb, b) = out[i], out[i + 1]
            out[i], out[i + 1] = (ta, b), (tb, a)
    chaser = MtcChaser()
    feed_all(chaser, out)
    t = events[-1][0]
    state, seconds, _ = chaser.position(t)
    if chaser.lock_time_ns is not None and state is not ChaseState.STOPPED:
        assert seconds == pytest.approx(3600 + (t - T0) / 1e9, abs=0.0005)
