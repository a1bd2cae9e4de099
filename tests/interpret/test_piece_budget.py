"""Issue 20 §4: the size limit bounds one word; a piece has its own budget of events and modules, so a
program that never grows but never ends stops with an error at its ``set steps`` (main ran for ever)."""

from __future__ import annotations

import time

import pytest

from lsys_studio.errors import GrowthLimitError
from lsys_studio.interpret.lsystem_music import LSystemComposition
from lsys_studio.interpret.select import perform
from lsys_studio.lang.lsys_parser import parse_lsys


@pytest.mark.parametrize("rule", ["C -> C;", "X -> X;"])
@pytest.mark.parametrize("interpret", ["", "interpret final;\n"])
def test_a_billion_steps_are_refused_at_once_at_set_steps(rule, interpret):
    """Every step reads at least _STEP_COST modules, so without 'set beats' a billion steps cannot fit:
    refused before the first step is played (main played 150 000 events first: 6 s)."""
    model = parse_lsys(f"set steps = 1000000000;\n{interpret}axiom: {rule[0]};\n{rule}\n", "forever.lsys")
    began = time.process_time()
    with pytest.raises(GrowthLimitError) as err:
        perform(LSystemComposition(model, beats=None))
    assert time.process_time() - began < 1.0
    d = err.value.first
    assert (d.file, d.line, d.column) == ("forever.lsys", 1, 1) and d.length == len("set steps = 1000000000;")
    assert "the piece is too large: at least 10,000,000,010 modules read by derivation step 1000000000" in d.message


@pytest.mark.parametrize("axiom, rule, what, step", [("C " * 100, "C -> C;", "150,100 events", 1500),
                                                     ("X " * 1000, "X -> X;", "1,500,860 modules read", 1485)])
def test_steps_that_fit_stop_where_the_piece_budget_is_spent(axiom, rule, what, step):
    model = parse_lsys(f"set steps = 10000;\naxiom: {axiom};\n{rule}\n", "long.lsys")
    with pytest.raises(GrowthLimitError) as err:
        perform(LSystemComposition(model, beats=None))
    assert f"the piece is too large: {what} by derivation step {step} " in err.value.first.message


def test_interpret_final_counts_the_steps_it_derives_without_playing():
    model = parse_lsys("set steps = 10000;\ninterpret final;\naxiom: " + "X " * 1000 + ";\nX -> X;\n", "final.lsys")
    with pytest.raises(GrowthLimitError) as err:
        perform(LSystemComposition(model, beats=None))
    assert "modules read by derivation step 1485 " in err.value.first.message


def test_a_piece_within_the_budget_plays_whole():
    model = parse_lsys("set steps = 2000;\naxiom: C;\nC -> C;\n", "ok.lsys")
    perf = perform(LSystemComposition(model))
    assert sum(1 for e in perf.events if type(e).__name__ == "Note") == 2001
