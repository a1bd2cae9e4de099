"""A.1-A.4 on successors (thesis 10.3.1), the mutable alphabet psi, and bracket balancing."""

from __future__ import annotations

import random
from collections import Counter

from lsys_studio.evolve.operators import balance

PARENT = "axiom: a;\na -> a b;\n"


def _changes(h, keys, psi=None, parent=PARENT, n=80):
    model = h.lsys(parent)
    return [h.successors(m.model, "a")[0] for m in h.mutants(model, keys, n=n, psi=psi)]


def test_a1_removes_a_symbol_from_a_successor(helpers):
    seen = set(_changes(helpers, ["A.1"]))
    assert "b" in seen  # the thesis's example: a -> ab => a -> b
    assert seen <= {"a b", "a", "b", ""}


def test_a2_adds_a_copy_of_a_symbol_already_in_the_successor(helpers):
    seen = Counter(_changes(helpers, ["A.2"]))
    assert "a b b" in seen  # a -> ab => a -> abb
    for text in seen:
        assert set(text.split()) <= {"a", "b"} and text.count("a") >= 1 and text.count("b") >= 1


def test_a3_changes_a_symbol_into_another_of_the_successor(helpers):
    seen = set(_changes(helpers, ["A.3"]))
    assert "b b" in seen  # a -> ab => a -> bb
    assert all(len(t.split()) == 2 for t in seen)


def test_a4_adds_a_new_symbol_from_psi(helpers):
    model = helpers.lsys(PARENT)
    kids = helpers.mutants(model, ["A.4"], n=80, psi=["a", "b", "c"])
    names = {tuple(t.name for t in k.model.productions[0].successor) for k in kids}
    assert ("a", "b", "c") in names  # the thesis's example: a -> ab => a -> abc
    assert all(n == ("a", "b") or (len(n) == 3 and set(n) <= {"a", "b", "c"}) for n in names)  # or only the axiom grew
    # 'c' is new to the system: it gets no default arity, so 0..2 parameters (10.3.2)
    arities = {len(t.args or ()) for k in kids for t in k.model.productions[0].successor if t.name == "c"}
    assert arities <= {0, 1, 2} and len(arities) > 1


def test_symbols_outside_psi_are_never_removed_or_changed(helpers):
    seen = _changes(helpers, ["A.1", "A.3"], psi=["b"], n=60)
    assert all(t.split()[0] == "a" for t in seen)  # 'a' is protected; only 'b' mutates
    assert any(t == "a" for t in seen)


def test_a_new_symbol_from_psi_with_a_long_name_is_declared(helpers):
    model = helpers.lsys(PARENT)
    kids = helpers.mutants(model, ["A.4"], psi=["bar"], n=20)
    assert all("module bar;" in k.text for k in kids)
    assert all(any(t.name == "bar" for p in k.model.productions for t in p.successor) or
               any(t.name == "bar" for t in k.model.axiom) for k in kids)


def test_successor_mutation_keeps_branches_balanced(helpers):
    model = helpers.lsys("axiom: F;\nF -> F [ + F ] [ - F ] F;\n")
    kids = helpers.mutants(model, ["A.1", "A.2", "A.3", "A.4"], n=200, value=0.3)
    for k in kids:
        depth = 0
        for t in k.model.productions[0].successor:
            depth += {"[": 1, "]": -1}.get(t.name, 0)
            assert depth >= 0
        assert depth == 0
    assert len({k.text for k in kids}) > 50


def _b(items):
    kinds = {"[": ("[", True), "]": ("[", False), "(": ("(", True), ")": ("(", False)}
    return balance(list(items), random.Random(3), kinds.get, {"[": "]", "(": ")"}.__getitem__)


def test_balance_drops_a_closer_without_opener():
    assert _b("a]b") == list("ab")


def test_balance_closes_an_open_bracket_later_around_balanced_modules():
    for seed in range(20):
        kinds = {"[": ("[", True), "]": ("[", False)}
        out = balance(list("a[b[c]d"), random.Random(seed), kinds.get, {"[": "]"}.__getitem__)
        assert out.count("[") == out.count("]") == 2
        assert "".join(out).replace("[c]", "").count("[") == 1  # the inner pair stays whole


def test_balance_untangles_crossing_branch_and_chord():
    out = "".join(_b("[(])"))
    assert out.count("[") == out.count("]") == 1 and out.count("(") == out.count(")") == 1
    assert out in ("[()]", "[]()", "([])")  # properly nested after the crossing ']' is dropped
