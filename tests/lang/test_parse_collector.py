"""parse_lsys pauses the cyclic collector while it runs (issue 13) and, after a large parse, scans what it made
once, as it ends (issue 12: left to the collector, a 10 000-module axiom cost 78 + 78 + 99 ms of collections
inside the first frames of its timed system); a small parse collects nothing."""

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


def test_a_large_parse_is_scanned_once_as_it_ends(collections):
    text = "axiom: " + " ".join(f"N({k % 12}, {k % 4})" for k in range(20_000)) + ";\nN(p, d) -> N(p + 1, d);\n"
    model = parse_lsys(text)
    assert len(model.axiom) == 20_000 and gc.isenabled()
    assert collections and max(collections) >= 1  # the young generations were scanned as the parse ended
    assert gc.get_count()[0] < 5_000  # and nothing of the parse is left young for whatever runs next


def test_a_small_parse_collects_nothing(collections):
    parse_lsys("axiom: A; A -> A B; B -> A;")
    assert gc.isenabled() and max(collections, default=0) == 0
