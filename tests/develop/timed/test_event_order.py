"""One order for a timed development's events, however it is driven (issue 4; docs/timed.md, "Order").

Events come out by time, then by the word order of the modules born at that instant. A render (one call
to the end), the Conductor's live playback (small chunks) and a seek (a snapshot restored, then chunks)
must therefore give the same sequence, simultaneous events included.
"""

from __future__ import annotations

import random

import pytest
from support.paths import REPO

import lsys_studio
from lsys_studio.develop.engines import timed_system
from lsys_studio.interpret.timed_music import TimedDevelopment
from lsys_studio.music.events import Note

GRAMMARS = REPO / "grammars"
TIMED_EXAMPLES = sorted(p.name for p in GRAMMARS.glob("*.lsys") if lsys_studio.load(p).is_timed)


def test_the_timed_examples_are_found():
    readme = (GRAMMARS / "README.md").read_text()
    listed = {line.split("`")[1] for line in readme.splitlines() if line.startswith("| `") and "timed" in line}
    every = {str(p.relative_to(GRAMMARS)) for p in GRAMMARS.glob("**/*.lsys") if lsys_studio.load(p).is_timed}
    assert listed and listed <= every


def _chunks(rng: random.Random, end: float) -> list[float]:
    """A random schedule: frame-sized, tiny, grid-landing and large steps, mixed."""
    times, t = [], 0.0
    while t < end:
        kind = rng.randrange(5)
        if kind == 0:
            t += 1 / 25
        elif kind == 1:
            t += rng.uniform(1e-6, 0.01)
        elif kind == 2:
            t = (int(t * 4) + rng.randint(1, 4)) / 4  # exactly on a quarter-beat rewrite instant
        elif kind == 3:
            t += rng.uniform(0.5, 3.0)
        else:
            t += 1 / 3
        times.append(min(t, end))
    return times


def _play(dev, times) -> list:
    dev.reset()
    out = []
    for t in times:
        out += dev.advance(t)
    return out


@pytest.mark.parametrize("name", TIMED_EXAMPLES)
@pytest.mark.parametrize("seed", range(8))
def test_every_chunk_schedule_gives_the_one_call_sequence(name, seed):
    dev = TimedDevelopment(lsys_studio.load(GRAMMARS / name))
    end = dev.end_beats + 1e-6
    whole = _play(dev, [end])
    assert len({e.start_beats for e in whole}) < len(whole)  # there are simultaneous events to order
    assert _play(dev, _chunks(random.Random(seed), end)) == whole


@pytest.mark.parametrize("name", TIMED_EXAMPLES)
def test_a_restored_snapshot_continues_with_the_same_sequence(name):
    dev = TimedDevelopment(lsys_studio.load(GRAMMARS / name))
    end = dev.end_beats + 1e-6
    whole = _play(dev, [end])
    for at in (0.0, 1.0, 2.5):  # 0: just after reset, when the axiom's births are not yet returned
        dev.reset()
        head = dev.advance(at) if at else []
        snap = dev.snapshot()
        dev.advance(end)
        dev.restore(snap)
        assert head + _rest(dev, _chunks(random.Random(at), end)) == whole, f"restored at {at}"


def _rest(dev, times) -> list:
    out = []
    for t in times:
        out += dev.advance(t)
    return out


def test_simultaneous_drums_sound_in_the_order_of_the_word():
    # At beat 3 of (11.3) the kick rests and a snare and a closed hi-hat are born together; the word then
    # reads RK S HC(6), so the snare's note comes before the hi-hat's, in a render and in live chunks.
    model = lsys_studio.load(GRAMMARS / "rhythm_11_3.lsys")
    word = [m.name for m in timed_system(model).word_at(3.0 + 1e-6).modules() if m.birth == 3.0]
    assert word == ["RK", "S", "HC"]
    pitches = {"S": 38, "HC": 42}
    dev = TimedDevelopment(model)
    for times in ([4.0 + 1e-6], [k / 25 for k in range(1, 101)] + [4.0 + 1e-6]):
        at_3 = [e.pitch for e in _play(dev, times) if isinstance(e, Note) and e.start_beats == 3.0]
        assert at_3 == [pitches[n] for n in word if n in pitches]


def test_a_module_left_as_it_is_by_a_step_is_not_born_again():
    # U's condition (with a random draw, so evaluated one module at a time) fails at every step: U stays,
    # and stays one birth; it used to be reported born again (at its old birth time) at each step.
    state = timed_system(lsys_studio.load("axiom: U(0) (A, 0);\nU(x) : x > 5 + random(0, 1) -> U(x);\n(A, 1) -> (A, 0);\n")).state()
    births = state.advance(3.5)
    assert [(b.time, b.name) for b in births] == [(0.0, "U"), (0.0, "A"), (1.0, "A"), (2.0, "A"), (3.0, "A")]
    assert str(state.word()) == "U(0) (A, 0.5)"
