"""A broken device on a real JACK port never blinds the MTC chaser (issue 20, part 3).

A separate JACK process (``jack_peer.py daw``) sends one SysEx event without its F7 (F0 and 2,000 data
bytes), or two seconds of random-byte events, then valid 25 fps timecode; LSys Studio's
:class:`MidiInput` and :class:`MtcChaser` must lock to it and follow it. (rtmidi's JACK input holds back
every event after an unterminated SysEx until one ends in F7: on main the chaser never locked.)
"""

from __future__ import annotations

import random

import pytest

from lsys_studio.midi.mtc import ChaseState

#: real-time: run alone, after the parallel part of `make test`.
pytestmark = pytest.mark.realtime

FRAME_NS = 40_000_000  # 25 fps
GUARD_NS = 50_000_000 + 20_000_000  # MidiInput.GUARD_IDLE_S plus its polling and a JACK cycle or two
# events held back until the guard ends the broken SysEx are lost: then up to a set to wait for piece 0,
# and the set itself (2 frames less a quarter), plus a quarter-frame
LOCK_NS = GUARD_NS + 4.25 * FRAME_NS


def unterminated(rng: random.Random) -> dict:
    return {"raw": [bytes((0xF0, *(rng.randrange(128) for _ in range(2000)))).hex()]}


def noise(rng: random.Random, seconds: float = 2.0) -> dict:
    events = [bytes(rng.randrange(256) for _ in range(rng.randrange(1, 17))).hex() for _ in range(int(seconds * 100))]
    return {"raw": events, "gap": 0.01}


@pytest.mark.parametrize("kind", ["unterminated-sysex", "random-bytes"])
def test_timecode_after_a_broken_device_locks_and_is_followed(jack_peers, attempt_cleanly, kind):
    rng = random.Random(11)
    bad = unterminated(rng) if kind == "unterminated-sysex" else noise(rng)
    plan = [bad, {"tc": "01:00:00:00", "rate": "25", "seconds": 3.0}]
    (relocations, samples, report), missed = attempt_cleanly(lambda: jack_peers.chase_daw(f"daw-{kind}", plan))
    slack, why = (1, f" ({missed} JACK cycles missed)") if missed else (0, "")
    starts, sent = report["starts_ns"], report["sent"]
    first_qf = len(bad["raw"])  # the first quarter-frame after the broken device's events
    assert relocations, f"never locked after the {kind}{why}"
    assert relocations[-1] - starts[1] <= LOCK_NS + 2 * slack * FRAME_NS, why
    timeline = jack_peers.Timeline(sent, "01:00:00:00", "25", first=first_qf)
    errs = [abs(s - timeline.seconds(t)) for t, st, s in samples if starts[1] + 1e9 < t < sent[-1][0] - 1e7]
    assert errs and max(errs) < 0.002 + 0.004 * slack, f"{max(errs)}{why}"
    assert slack or all(st is ChaseState.LOCKED for t, st, _ in samples if starts[1] + 3e8 < t < sent[-1][0])


def test_an_unterminated_sysex_in_running_timecode_costs_a_moment_then_the_jump_is_followed(jack_peers, attempt_cleanly):
    rng = random.Random(12)
    plan = [{"tc": "01:00:00:00", "rate": "25", "seconds": 2.0}, unterminated(rng),
            {"tc": "02:00:00:00", "rate": "25", "seconds": 2.0}]
    (relocations, samples, report), missed = attempt_cleanly(lambda: jack_peers.chase_daw("daw-midstream", plan))
    slack, why = (1, f" ({missed} JACK cycles missed)") if missed else (0, "")
    starts = report["starts_ns"]
    assert len(relocations) >= 2, why
    later = [r for r in relocations if r >= starts[2]]
    assert later and later[0] - starts[2] <= LOCK_NS + 2 * slack * FRAME_NS, why
    sent = report["sent"]
    timeline = jack_peers.Timeline(sent, "02:00:00:00", "25", first=2 * 100 + 1)
    errs = [abs(s - timeline.seconds(t)) for t, st, s in samples if starts[2] + 1e9 < t < sent[-1][0] - 1e7]
    assert errs and max(errs) < 0.002 + 0.004 * slack, f"{max(errs)}{why}"
