"""A timed system played (TimedDevelopment): module lives are note lives; it is a Development (reset, advance,
snapshot/restore) whose events do not depend on how it is advanced."""

from __future__ import annotations

import lsys_studio
from lsys_studio.develop.protocol import Development
from lsys_studio.interpret.timed_music import TimedDevelopment
from lsys_studio.music.events import ControlChange, Note

PIECE = """\
player lead, channel 3;
set beats = 6;
axiom: (C4, 0) vol(0.5) (E4, 0.5);
(C4, 1) -> (G4, 0) [ (B4, 0.25) ];
(E4, 2) -> (C5, 0);
(G4, 1.5) -> ;
"""


def _play(dev, times):
    dev.reset()
    out = []
    for t in times:
        out.extend(dev.advance(t))
    return [(type(e).__name__, round(e.start_beats, 9), getattr(e, "pitch", None), getattr(e, "duration_beats", None))
            for e in out]


def test_it_is_a_development_and_plays_each_module_for_its_life():
    dev = TimedDevelopment(lsys_studio.load(PIECE))
    assert isinstance(dev, Development) and dev.end_beats == 6.0
    notes = sorted((n.start_beats, n.pitch, n.duration_beats, n.channel) for n in _notes(dev))
    assert notes == [(0.0, 60, 1.0, 3), (0.0, 64, 1.5, 3), (1.0, 67, 1.5, 3), (1.0, 71, 5.0, 3),
                     (1.5, 72, 4.5, 3)]  # B4 and C5 never die: they sound to the end (6 beats)


def _notes(dev):
    dev.reset()
    return [e for e in dev.advance(6.0 + 1e-6) if isinstance(e, Note)]


def test_commands_act_at_their_birth():
    dev = TimedDevelopment(lsys_studio.load(PIECE))
    dev.reset()
    ccs = [e for e in dev.advance(1.0) if isinstance(e, ControlChange)]
    assert [(c.start_beats, c.controller, c.value) for c in ccs] == [(0.0, 7, 64)]


def test_events_do_not_depend_on_the_sampling_and_snapshots_restart_exactly():
    dev = TimedDevelopment(lsys_studio.load(PIECE))
    coarse = _play(dev, [6.0 + 1e-6])
    fine = _play(dev, [k / 25 for k in range(1, 151)] + [6.0 + 1e-6])
    assert coarse == fine  # the same sequence, simultaneous events included
    dev.reset()
    head = dev.advance(1.2)
    snap = dev.snapshot()
    rest = dev.advance(6.0 + 1e-6)
    dev.restore(snap)
    assert dev.advance(6.0 + 1e-6) == rest and head
