"""parse_lsys pauses the cyclic collector while it runs (issue 13) and leaves nothing of a large parse young as
it ends (issue 12: left to the collector, a 10 000-module axiom cost 78 + 78 + 99 ms of collections inside the
first frames of its timed system): where nothing is frozen its objects go to the oldest generation without a
scan, where something is (the studio) they are scanned once; a small parse collects nothing."""

from __future__ import annotations

import gc

import pytest

from lsys_studio.lang import parse_lsys


@pytest.fixture
def collections():
    seen: list[int] = []

    def cb(phase, info):
        if phase == "start":
            seen.append(info["generation"])

    gc.collect()
    gc.callbacks.append(cb)
    yield seen
    gc.callbacks.remove(cb)


_LARGE = "axiom: " + " ".join(f"N({k % 12}, {k % 4})" for k in range(20_000)) + ";\nN(p, d) -> N(p + 1, d);\n"


def test_a_large_parse_leaves_nothing_young_where_nothing_is_frozen(collections):
    """Nothing frozen (outside the studio): what the parse made goes to the oldest generation as it ends, with
    no collection, so nothing of it is scanned young, now or in whatever runs next."""
    gc.unfreeze()  # (a frozen set left by another test would choose the other way)
    model = parse_lsys(_LARGE, "young.lsys")
    assert len(model.axiom) == 20_000 and gc.isenabled() and gc.get_freeze_count() == 0
    assert collections == []  # no scan as it ended
    assert gc.get_count()[0] < 5_000  # and nothing of the parse is left young for whatever runs next
    first = model.axiom[0]
    assert any(o is first for o in gc.get_objects(generation=2))


def test_a_large_parse_is_scanned_once_as_it_ends_where_objects_are_frozen(collections):
    """As in the studio (its GcPolicy freezes what lives): the young generations are scanned once as the parse
    ends, not three times inside whatever runs next."""
    gc.freeze()
    try:
        model = parse_lsys(_LARGE, "frozen.lsys")  # (another name: nothing of the last parse reused)
        assert len(model.axiom) == 20_000 and gc.isenabled() and gc.get_freeze_count() > 0
        assert collections and max(collections) >= 1  # the young generations were scanned as the parse ended
        assert gc.get_count()[0] < 5_000  # and nothing of the parse is left young for whatever runs next
    finally:
        gc.unfreeze()


def test_a_small_parse_collects_nothing(collections):
    parse_lsys("axiom: A; A -> A B; B -> A;")
    assert gc.isenabled() and max(collections, default=0) == 0
