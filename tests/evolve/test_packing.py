"""Performances packed into columns for the trip from a worker come back as exactly the same events."""

from __future__ import annotations

import pickle

from lsys_studio.evolve import RenderOptions, RenderTask, develop_child
from lsys_studio.evolve.packing import pack_performance


def test_a_packed_performance_unpacks_to_the_same_events_in_the_same_order(helpers):
    text = (helpers.grammars / "trio_players_11_6_2.lsys").read_text()
    r = develop_child(RenderTask(text, name="trio.lsys"), RenderOptions())
    perf = r.performance
    assert len(perf) > 100 and len({type(e) for e in perf.events}) > 2
    packed = pickle.loads(pickle.dumps(pack_performance(perf)))
    assert packed.unpack() == perf


def test_a_piano_roll_reads_the_notes_without_unpacking(helpers):
    r = develop_child(RenderTask((helpers.grammars / "eq_11_2_melody.lsys").read_text()), RenderOptions())
    sent = pickle.loads(pickle.dumps(r.packed()))
    roll = sent.piano_roll()
    notes = r.performance.notes()
    assert len(roll) == len(notes) == 17
    assert roll["pitch"].tolist() == [n.pitch for n in notes]
    assert roll["start"].tolist() == [n.start_beats for n in notes]
    assert (r.piano_roll() == roll).all()
    assert sent.performance == r.performance
