"""Existing programs render the same notes as the previous release (issue 14): every grammars/ example's
MIDI notes against tests/interpret/fixtures/notes_1c00ce3.json, made from commit 1c00ce3 by
tests/support/notes_reference.py, apart from the examples changed on purpose (listed, with why)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from support.notes_reference import digest, example_notes, examples

REFERENCE = json.loads((Path(__file__).with_name("fixtures") / "notes_1c00ce3.json").read_text())
#: Examples whose notes changed on purpose since 1c00ce3 (issue 14, and issue 18 for one), and why.
CHANGED = {
    "turtle_5_1_tree.lsys": "a turtle program: F draws, it no longer drones F4 (585 notes -> none)",
    "turtle_plant_3d.lsys": "a turtle program: F draws, it no longer drones F4 (319 notes -> none)",
    "hilbert_11_2.lsys": "a turtle program: F draws (81 F4s -> none); it is heard through sonify",
    "cell_legged_figure.cell": "a program that draws: F(1) is the turtle's segment, not a held F4",
    "cell_chord_progression.cell": "changed by issue 18 (thesis): durations kept in [QN, 2 WN] so Figure 11-11's "
                                   "sample run is reachable",
}


@pytest.mark.parametrize("example", [p for p in examples() if p.name in REFERENCE], ids=lambda p: p.name)
def test_example_renders_the_notes_of_the_previous_release(example):
    ref = REFERENCE[example.name]
    notes = example_notes(example)
    if example.name in CHANGED:  # changed on purpose: the change itself is what is checked
        assert (len(notes), digest(notes)) != (ref["count"], ref["sha256"]), f"listed as changed but unchanged: " \
            f"{CHANGED[example.name]}"
        if "draws" in CHANGED[example.name]:
            assert notes == [] or len(notes) < ref["count"] / 10, "a program that draws must not drone F4"
        else:
            assert notes, "still a piece that sounds"
        return
    assert [list(n) for n in notes[:40]] == ref["first"]
    assert (len(notes), digest(notes)) == (ref["count"], ref["sha256"])


def test_every_example_of_the_previous_release_is_still_there_or_listed():
    names = {p.name for p in examples()}
    assert set(REFERENCE) - names <= set(CHANGED)
