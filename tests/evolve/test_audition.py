"""Mouse-proximity audition (thesis 11.8): shares of the mix from the pointer, and the looping weighted mix."""

from __future__ import annotations

import pytest

from lsys_studio.evolve.audition import AuditionMix, proximity_weights
from lsys_studio.music.events import Note, Performance

TILES = [(0, 0, 100, 100), (150, 0, 100, 100), (300, 0, 100, 100)]


def test_on_an_icon_only_that_child_is_heard():
    assert proximity_weights((170, 50), TILES) == [0.0, 1.0, 0.0]


def test_the_nearer_the_pointer_the_larger_the_share():
    between = proximity_weights((125, 50), TILES)  # halfway between the first two
    assert between[0] == pytest.approx(between[1]) and between[2] < between[0]
    nearer = proximity_weights((110, 50), TILES)
    assert nearer[0] > between[0] and between[1] > nearer[1]
    assert sum(nearer) == pytest.approx(1.0)


def test_far_from_every_icon_nothing_is_heard():
    assert proximity_weights((2000, 2000), TILES) == [0.0, 0.0, 0.0]


def _perf(pitches, velocity=100):
    return Performance(tuple(Note(float(i), 1.0, p, velocity) for i, p in enumerate(pitches)))


def test_the_mix_loops_and_plays_only_the_soloed_child():
    mix = AuditionMix([_perf([60, 62, 64]), _perf([70, 71])])
    assert mix.loop_beats == 3.0
    mix.solo(0)
    notes = mix.advance(7.0)
    assert [(n.start_beats, n.pitch) for n in notes] == [(0, 60), (1, 62), (2, 64), (3, 60), (4, 62), (5, 64),
                                                         (6, 60)]
    mix.solo(1)
    assert [(n.start_beats, n.pitch) for n in mix.advance(9.0)] == [(7, 71)]  # bar 3 of child 2: 70 at 6, 71 at 7


def test_shares_scale_velocities_and_tiny_shares_are_silent():
    mix = AuditionMix([_perf([60]), _perf([70]), _perf([80])], loop_beats=1.0)
    mix.set_weights([0.6, 0.3, 0.05])
    got = {n.pitch: n.velocity for n in mix.advance(1.0)}
    assert got == {60: 100, 70: 50}  # 0.05 is below a tenth of the largest share
