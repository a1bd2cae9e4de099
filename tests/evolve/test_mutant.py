"""The one retry-until-valid loop (evolve.mutant.first_valid) that every mutation and crossover runs."""

from __future__ import annotations

import random

import pytest

from lsys_studio.errors import SourceError
from lsys_studio.evolve import mutate_lsystem
from lsys_studio.evolve.mutant import Mutant, MutationError, RoundTripError, first_valid
from lsys_studio.evolve.mutate_lsys import validated
from lsys_studio.lang.lsys_parser import parse_lsys
from lsys_studio.lang.source import Source


def _bad(text: str) -> SourceError:
    return Source(text, "<child>").error("division by zero in a constant", 1, 1)


def test_the_first_child_that_validates_is_returned_with_its_attempt_and_log():
    children = iter(["bad", "bad", "good"])

    def validate(child):
        if child == "bad":
            raise _bad(child)
        return "parsed", "text of good"

    m = first_valid(lambda: (next(children), ["op"]), validate, attempts=5, failure="no valid mutant of p")
    assert m == Mutant("parsed", "text of good", ("op",), 3)


def test_a_child_equal_to_its_parent_does_not_count_for_a_mutation():
    children = iter(["same", "other"])
    m = first_valid(lambda: (next(children), []), lambda c: (c, c), attempts=5, failure="x", parent_text="same")
    assert (m.text, m.attempts) == ("other", 2)


def test_after_the_attempts_the_error_names_the_commonest_reasons():
    with pytest.raises(MutationError, match=r"no valid mutant of p in 4 attempts \(3x division by zero.*; 1x no "
                                            r"change\)"):
        kids = iter(["bad", "same", "bad", "bad"])

        def validate(child):
            if child == "bad":
                raise _bad(child)
            return child, child

        first_valid(lambda: (next(kids), []), validate, attempts=4, failure="no valid mutant of p", parent_text="same")


def test_a_crossover_failure_is_reported_without_reasons():
    def validate(child):
        raise _bad(child)

    with pytest.raises(MutationError, match=r"^no valid crossover of a and b in 2 attempts$"):
        first_valid(lambda: ("bad", []), validate, attempts=2, failure="no valid crossover of a and b")


def test_a_printer_bug_is_raised_at_once():
    calls = []

    def validate(child):
        calls.append(child)
        raise RoundTripError("printed program does not survive a round trip")

    with pytest.raises(RoundTripError):
        first_valid(lambda: ("c", []), validate, attempts=9, failure="x")
    assert calls == ["c"]


def test_mutate_lsystem_runs_through_it():
    model = parse_lsys("axiom: A;\nA -> A B;\nB -> A;\n")
    m = mutate_lsystem(model, random.Random(3))
    assert isinstance(m, Mutant) and 1 <= m.attempts <= 50
    assert validated(m.model)[1] == m.text != validated(model)[1]
