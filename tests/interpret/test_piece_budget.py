"""Issue 20 §4: the size limit bounds one word; a piece has its own budget of events and modules, so a
program that never grows but never ends stops with an error at its ``set steps`` (main ran for ever)."""

from __future__ import annotations

import pytest

from lsys_studio.errors import GrowthLimitError
from lsys_studio.interpret.lsystem_music import LSystemComposition
from lsys_studio.interpret.select import perform
from lsys_studio.lang.lsys_parser import parse_lsys


@pytest.mark.parametrize("rule, what", [("C -> C;", "events"), ("X -> X;", "modules read")])
def test_a_billion_steps_stop_at_the_piece_budget_at_set_steps(rule, what):
    model = parse_lsys(f"set steps = 1000000000;\naxiom: {rule[0]};\n{rule}\n", "forever.lsys")
    with pytest.raises(GrowthLimitError) as err:
        perform(LSystemComposition(model, beats=None))
    d = err.value.first
    assert (d.file, d.line, d.column) == ("forever.lsys", 1, 1) and d.length == len("set steps = 1000000000;")
    assert "the piece is too large" in d.message and what in d.message


def test_a_piece_within_the_budget_plays_whole():
    model = parse_lsys("set steps = 2000;\naxiom: C;\nC -> C;\n", "ok.lsys")
    perf = perform(LSystemComposition(model))
    assert sum(1 for e in perf.events if type(e).__name__ == "Note") == 2001
