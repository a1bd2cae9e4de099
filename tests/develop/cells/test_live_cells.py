"""Live names in a ``.cell`` program: rate equations and geometry read them at each update's time, so a
take replays exactly and a seek in its replay lands on the same music."""

from __future__ import annotations

from fractions import Fraction

from lsys_studio.interpret.select import development_for, perform
from lsys_studio.lang.loader import parse_program
from lsys_studio.music.events import Note
from lsys_studio.music.live import LiveInputs
from lsys_studio.playback.conductor import Conductor

#: An oscillator between two notes; 'speed' is its rate, 'height' transposes it (both live).
OSCILLATOR = """live speed = cc(1, default 1, min 0.5, max 4);
live height = cc(2, default 0, min 0, max 12);
set beats = 16;
system osc() {
    module up(real x) {
      rules:
        : x < 1 : rate x = speed;
        : x >= 1 : -> down(x);
      geom: absN(60 + height) N;
    }
    module down(real x) {
      rules:
        : x > 0.1 : rate x = -speed;
        : x <= 0.1 : -> up(x);
      geom: absN(67 + height) N;
    }
} up(0.1);
"""


def notes(events):
    return [(round(e.start_beats, 6), e.pitch) for e in events if isinstance(e, Note)]


def test_defaults_offline_and_a_move_from_its_beat_on():
    m = parse_program(OSCILLATOR, "cell")
    plain = notes(perform(development_for(m)).events)
    assert plain == notes(perform(development_for(m, live=LiveInputs(m.live, fixed=True))).events)
    assert [b for b, _p in plain[:4]] == [0.0, 0.9, 1.8, 2.7]  # 0.9 beats each way at speed 1
    live = LiveInputs(m.live, fixed=True)
    live.set("speed", 4.0, 3.0)
    live.set("height", 12.0, 3.0)
    moved = notes(perform(development_for(m, live=live)).events)
    assert [n for n in moved if n[0] < 3.0] == [n for n in plain if n[0] < 3.0]
    after = [n for n in moved if n[0] >= 3.0]
    assert after and {p for _b, p in after} == {72, 79}  # transposed from the move on
    assert len(after) > 3 * len([n for n in plain if n[0] >= 3.0])  # and four times as fast


def test_a_seek_in_a_replayed_take_is_exact():
    m = parse_program(OSCILLATOR, "cell")
    live = LiveInputs(m.live, fixed=True)
    for beat, speed in ((2.0, 3.0), (6.5, 0.5), (9.25, 2.0)):
        live.set("speed", speed, beat)
    whole = notes(perform(development_for(m, live=live)).events)
    c = Conductor(development_for(m, live=live), live=live)
    for target in (10, 4, 12, 7):
        seconds = c.seconds_at(target)
        c._relocate(seconds)
        got = notes(c.perform(seconds, Fraction(1), send=False).events())
        assert got == [n for n in whole if target <= n[0] < target + 2], target
