"""An unterminated SysEx or random bytes never blind the MTC chaser (issue 20, part 3), synthetic clock:
a status byte ends an open SysEx (as a MIDI receiver does), so valid timecode locks right after, whether
it comes in the same buffer, in later ones, or joined onto the SysEx in one buffer (rtmidi's JACK input
delivers what follows an unterminated SysEx that way)."""

from __future__ import annotations

import random

import pytest

from lsys_studio.midi.messages import split_messages
from lsys_studio.midi.mtc import ChaseState, MtcChaser, MtcGenerator
from lsys_studio.timing.smpte import FrameRate, parse_timecode

T0 = 1_000_000_000
QUARTER = 10_000_000  # 25 fps


def mtc(t0: int, count: int = 40):
    gen = MtcGenerator(FrameRate.FPS_25)
    return [(t0 + t, m) for t, m in gen.quarter_frames(parse_timecode("01:00:00:00"), 0, count)]


def locked_at(chaser: MtcChaser, events) -> int | None:
    for t, m in events:
        chaser.feed(m, t)
        if chaser.state is ChaseState.LOCKED:
            return t
    return None


def garbage(kind: str, rng: random.Random) -> bytes:
    if kind == "unterminated":
        return bytes((0xF0, *(rng.randrange(128) for _ in range(2000))))
    if kind == "huge":  # longer than any SysEx the parser keeps
        return bytes((0xF0, *(rng.randrange(128) for _ in range(20000))))
    return bytes(rng.randrange(256) for _ in range(4000))


@pytest.mark.parametrize("kind", ["unterminated", "huge", "random"])
@pytest.mark.parametrize("how", ["separate", "same-buffer"])
def test_valid_timecode_locks_after_garbage(kind, how):
    rng = random.Random(5)
    chaser = MtcChaser()
    events = mtc(T0 + QUARTER)
    bad = garbage(kind, rng)
    if how == "separate":
        chaser.feed(bad, T0)
        t = locked_at(chaser, events)
    else:  # the garbage and the first quarter-frame in one buffer
        first_t, first = events[0]
        chaser.feed(bad + first, first_t)
        t = locked_at(chaser, events[1:])
    assert t is not None and t <= events[7][0] + 8 * QUARTER  # within one more set of the clean stream


def test_garbage_between_two_streams_loses_at_most_a_set():
    rng = random.Random(9)
    chaser = MtcChaser()
    assert locked_at(chaser, mtc(T0)) is not None
    for k in range(20):  # random buffers now and then, while timecode goes on
        chaser.feed(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 50))), T0 + 400_000_000 + k)
    later = mtc(T0 + 2_000_000_000, 80)
    for t, m in later:
        chaser.feed(m, t)
    assert chaser.position(later[-1][0]).state is ChaseState.LOCKED


def test_a_status_byte_ends_an_open_sysex_and_later_messages_are_whole():
    data = bytes((0xF0, 1, 2, 3, 0xF1, 0x10, 0x90, 60, 100, 0xF0, 5, 0xF7, 0xF8, 0xF7, 0x42))
    assert [m.hex(" ") for m in split_messages(data)] == ["f1 10", "90 3c 64", "f0 05 f7", "f8"]
