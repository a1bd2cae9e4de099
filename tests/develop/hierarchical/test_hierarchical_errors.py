"""Bad hierarchies stop with a located error of our own (never RecursionError, ZeroDivisionError or a hang):
axioms holding each other, instances nesting without end, runaway rates, arithmetic in a bound axiom."""

from __future__ import annotations

import pytest

import lsys_studio
from lsys_studio.develop.engines import derive
from lsys_studio.develop.hierarchical import MAX_INNER_STEPS, MAX_NESTING
from lsys_studio.errors import EvaluationError, GrowthLimitError, SourceError


def _error(text: str, steps: int = 4):
    with pytest.raises(SourceError) as info:
        derive(lsys_studio.load(text), steps)
    return info.value


@pytest.mark.parametrize("text, line, column, chain", [
    ("lsystem B { axiom: x B; }\naxiom: B;\n", 1, 22, "(B -> B)"),
    ("lsystem B { axiom: C; }\nlsystem C { axiom: y B; }\naxiom: B;\n", 2, 22, "(B -> C -> B)"),
    ("lsystem B(k) { axiom: x(k) B(k + 1); }\naxiom: B(0);\n", 1, 28, "(B -> B)"),
])
def test_blocks_whose_axioms_hold_each_other_are_refused_where_the_cycle_closes(text, line, column, chain):
    exc = _error(text, 0)
    assert type(exc) is SourceError and (exc.line, exc.column) == (line, column)
    assert chain in exc.message and "could never finish starting" in exc.message


def test_instances_that_keep_nesting_stop_at_the_nesting_limit():
    text = "lsystem B(k) { axiom: x; x -> B(k + 1); }\naxiom: B(0);\n"
    assert str(derive(lsys_studio.load(text), MAX_NESTING - 1)) == "x"  # just inside the limit develops
    exc = _error(text, MAX_NESTING + 5)
    assert isinstance(exc, GrowthLimitError) and (exc.line, exc.column) == (1, 31)
    assert f"more than {MAX_NESTING} lsystem instances nest" in exc.message


def test_a_runaway_rate_stops_at_the_step_budget_instead_of_hanging():
    exc = _error("lsystem B { set rate = 1e12; axiom: x; x -> x; }\naxiom: B;\n", 2)
    assert isinstance(exc, GrowthLimitError) and (exc.line, exc.column) == (2, 8)
    assert f"more than {MAX_INNER_STEPS:,} steps in one step of the top system" in exc.message


@pytest.mark.parametrize("axiom, reason", [("x(1 / r)", "division by zero"), ("x(r ^ r ^ r)", "is too large")])
def test_arithmetic_failing_in_a_bound_axiom_names_the_argument_and_the_instance(axiom, reason):
    arg = "0" if "/" in axiom else "99"
    exc = _error(f"lsystem B(r) {{ axiom: {axiom}; }}\naxiom: y B({arg});\n", 1)
    assert isinstance(exc, EvaluationError) and (exc.line, exc.column) == (1, 25)
    assert reason in exc.message and f"in the axiom of lsystem 'B' (started as B({arg}))" in exc.message


def test_a_number_too_large_for_a_float_is_refused_at_its_place():
    exc = _error("lsystem B { axiom: x(1e400); }\naxiom: B;\n", 0)
    assert (exc.line, exc.column) == (1, 22) and "too large" in exc.message
