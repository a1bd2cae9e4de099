"""B.1-B.4 (thesis 10.3.1.1): the thesis's worked examples exactly, and probabilities summing to 1 after
any number of random production-set mutations."""

from __future__ import annotations

import pytest

from lsys_studio.evolve.mutate_lsys import (
    change_probability,
    delete_production,
    sigma_interval,
    split_production,
)
from lsys_studio.lang.lsystem_model import word_text


def _weights(prods):
    return [(word_text(p.successor), p.weight) for p in prods]


def test_b1_split_follows_the_thesis_example(helpers):
    # a -0.8-> ab  =>  { a -0.3-> ab, a -0.5-> bb }
    model = helpers.lsys("axiom: a;\na -> a b : 0.8;\na -> c : 0.2;\n")
    bb = helpers.lsys("axiom: b b;\n").axiom
    out = split_production(model.productions, 0, 0.375, bb)
    assert _weights(out) == [("a b", 0.3), ("b b", 0.5), ("c", 0.2)]


def test_b1_split_of_a_deterministic_production_makes_it_stochastic(helpers):
    model = helpers.lsys("axiom: a;\na -> a b;\n")
    kids = helpers.mutants(model, ["B.1"], n=30, value=1.0)
    for k in kids:
        prods = [p for p in k.model.productions if p.strict.name == "a"]
        assert len(prods) >= 2 and prods[0].successor == model.productions[0].successor
        assert word_text(prods[1].successor) != "a b"  # p'* is a mutated copy (A.1-A.4)
        assert helpers.group_sums(k.model) == pytest.approx([1.0], abs=1e-9)


def test_b2_creates_a_production_for_an_identity_symbol(helpers):
    model = helpers.lsys("axiom: a b c;\na -> a b;\n")
    kids = helpers.mutants(model, ["B.2"], n=40)
    created = {p.to_text() for k in kids for p in k.model.productions[1:]}
    assert created and all(t.split(" ->")[0] in ("b", "c") for t in created)
    succ = {t.split("-> ")[1].rstrip(";") for t in created}
    assert succ <= {"a", "b", "c"}  # a successor drawn from psi (= V here)
    assert "c -> c;" in created or "b -> b;" in created  # may be the identity (thesis note on B.2)


def test_b2_gives_new_productions_formal_parameters_for_parametric_symbols(helpers):
    model = helpers.lsys("axiom: a(1) b(2, 3);\na(x) -> a(x + 1);\n")
    kids = helpers.mutants(model, ["B.2"], n=30, value=1.0)
    for k in kids:
        new = [p for p in k.model.productions if p.strict.name == "b"]
        assert len(new) == 1 and new[0].strict.arity == 2


def test_b3_deletion_follows_the_thesis_example(helpers):
    # { a -0.4-> ab, a -0.3-> bb, a -0.3-> abc }  =>  { a -0.5-> bb, a -0.5-> abc }
    model = helpers.lsys("axiom: a;\na -> a b : 0.4;\na -> b b : 0.3;\na -> a b c : 0.3;\n")
    assert _weights(delete_production(model.productions, 0)) == [("b b", 0.5), ("a b c", 0.5)]


def test_b3_deleting_a_deterministic_production_leaves_the_identity(helpers):
    model = helpers.lsys("axiom: a;\na -> a b;\nb -> a;\n")
    assert [p.strict.name for p in delete_production(model.productions, 0)] == ["b"]


def test_b4_probability_change_follows_the_thesis_example(helpers):
    # { a -0.5-> ab, a -0.5-> bb }  =>  { a -0.2-> ab, a -0.8-> bb }, sigma = -0.3
    model = helpers.lsys("axiom: a;\na -> a b : 0.5;\na -> b b : 0.5;\n")
    assert _weights(change_probability(model.productions, 0, -0.3)) == [("a b", 0.2), ("b b", 0.8)]


def test_b4_sigma_range_keeps_every_sibling_positive(helpers):
    # (-pi, 1 - pi) would allow sigma = 0.45 here, leaving 0.3 - 0.225 and 0.2 - 0.225 < 0
    model = helpers.lsys("axiom: a;\na -> a : 0.5;\na -> b : 0.3;\na -> c : 0.2;\n")
    lo, hi = sigma_interval(model.productions, 0)
    assert (lo, hi) == pytest.approx((-0.5, 0.4))
    with pytest.raises(ValueError):
        change_probability(model.productions, 0, 0.45)
    out = change_probability(model.productions, 0, 0.39)
    assert [p.weight for p in out] == pytest.approx([0.89, 0.105, 0.005])


def test_random_production_set_mutations_keep_probabilities_summing_to_one(helpers):
    model = helpers.lsys((helpers.grammars / "markov_11_5_3.lsys").read_text())
    kids = helpers.mutants(model, ["B.1", "B.2", "B.3", "B.4"], n=150, value=0.3, seed=7)
    done = {op.split(":")[0] for k in kids for op in k.operations}
    assert {"B.1", "B.3", "B.4"} <= done
    for k in kids:
        assert helpers.group_sums(k.model) == pytest.approx([1.0] * len(helpers.group_sums(k.model)), abs=1e-9)
        assert all(0 < p.weight <= 1 for p in k.model.productions if p.weight is not None)
