"""Mutation probabilities (thesis 10.3.4): one per operator, group factors that keep ratios, files."""

from __future__ import annotations

import pytest

from lsys_studio.errors import UsageError
from lsys_studio.evolve import GROUPS, OPERATORS, Probabilities


def test_every_operator_of_the_thesis_has_a_probability():
    keys = [op.key for op in OPERATORS]
    for k in ("A.1", "A.2", "A.3", "A.4", "B.1", "B.2", "B.3", "B.4", "C.1", "C.2", "D.1", "D.2", "D.3", "D.4",
              "D.5", "T.1", "T.2", "K.1", "K.2", "K.3", "K.4", "K.5"):
        assert k in keys
    p = Probabilities()
    assert all(0 <= p[k] <= 1 for k in keys)


def test_a_group_factor_scales_its_operators_and_keeps_their_ratios():
    p = Probabilities()
    q = p.with_group("successor", 2.0)
    assert q["A.1"] / q["A.4"] == pytest.approx(p["A.1"] / p["A.4"])
    assert q["A.1"] == pytest.approx(2 * p["A.1"]) and q["B.1"] == p["B.1"]


def test_effective_probabilities_are_clipped_to_one():
    assert Probabilities().with_rate("A.1", 0.6).with_group("successor", 3)["A.1"] == 1.0


def test_adjusting_makes_a_new_object_and_leaves_the_old_one():
    p = Probabilities()
    q = p.with_rate("B.3", 0.0).scaled(0.5)
    assert p["B.3"] > 0 and q["B.3"] == 0 and q["A.1"] == pytest.approx(p["A.1"] / 2)


def test_only_switches_everything_else_off():
    p = Probabilities.only("D.2", value=0.7)
    assert p["D.2"] == 0.7 and sum(p[o.key] for o in OPERATORS) == pytest.approx(0.7)


def test_probabilities_survive_a_json_round_trip():
    p = Probabilities().with_rate("A.2", 0.2).with_group("expression", 0.5).scaled(1.5)
    assert Probabilities.from_dict(p.to_dict()) == p


@pytest.mark.parametrize("make, message", [
    (lambda: Probabilities().with_rate("Z.9", 0.1), "unknown mutation operator 'Z.9'"),
    (lambda: Probabilities().with_rate("A.1", 1.5), "must be in [0, 1]"),
    (lambda: Probabilities().with_group("nope", 1), "unknown mutation group 'nope'"),
    (lambda: Probabilities().scaled(-1), "0 or more"),
    (lambda: Probabilities.from_dict({"rate": {}}), "unknown key(s)"),
])
def test_bad_probabilities_say_what_is_wrong(make, message):
    with pytest.raises(UsageError, match=message.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(")
                       .replace(")", r"\)")):
        make()


def test_groups_are_listed_once_in_order():
    assert GROUPS == ("successor", "production set", "condition", "expression", "age", "cell")
