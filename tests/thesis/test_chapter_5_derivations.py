"""The thesis's worked examples of chapter 5 and 11.2, reproduced exactly."""


import pytest
from support.paths import REPO

import lsys_studio
from lsys_studio.develop.engines import derivation, derive
from lsys_studio.lang import parse_lsys

GRAMMARS = REPO / "grammars"
MU1_5_1 = "FFR[RFLFLF]L[LFRFRF]"


def spaced(compact: str) -> str:
    return " ".join(compact)


def test_eq_5_1_mu1_is_the_successor_of_F():
    model = lsys_studio.load(GRAMMARS / "eq_5_1_d0l.lsys")
    assert str(derive(model, 1)) == spaced(MU1_5_1)


def test_eq_5_1_mu2_replaces_every_F_of_mu1_by_mu1():
    model = lsys_studio.load(GRAMMARS / "eq_5_1_d0l.lsys")
    expected = MU1_5_1.replace("F", MU1_5_1)  # the definition of a D0L step, by hand
    assert derive(model, 2).compact() == expected
    assert len(derive(model, 2)) == len(expected) == 172


def test_words_written_with_or_without_spaces_are_the_same_word():
    a = parse_lsys("axiom: FFR[RFLFLF]L[LFRFRF];")
    b = parse_lsys("axiom: F F R [ R F L F L F ] L [ L F R F R F ];")
    assert str(derive(a, 0)) == str(derive(b, 0)) == spaced(MU1_5_1)


@pytest.mark.parametrize("strategy, expected_first", [
    ("first", "C"), ("specific", "C"), ("random", None), ("specific-random", "C")])
def test_eq_5_2_first_and_specific_strategies_apply_p1(strategy, expected_first):
    text = (GRAMMARS / "eq_5_2_context.lsys").read_text().replace("resolve first;", f"resolve {strategy};")
    model = parse_lsys(text)
    word = derive(model, 1).names()
    if expected_first is None:  # random: any of the three matching productions
        assert {derive(model, 1, seed=s).names()[0] for s in range(60)} == {"C", "D", "E"}
    else:
        assert word[0] == expected_first
    # the second A has only B to its right: only p3 (A > B -> E) matches it
    assert word[1:] == ["B", "E", "B"]


def test_eq_5_3_first_applies_p1_and_specific_applies_p3():
    text = (GRAMMARS / "eq_5_3_context.lsys").read_text()
    assert derive(parse_lsys(text), 1).names()[0] == "E"
    assert derive(parse_lsys(text.replace("resolve first;", "resolve specific;")), 1).names()[0] == "C"


def test_eq_5_6_fibonacci_words():
    model = lsys_studio.load(GRAMMARS / "eq_5_5_fibonacci.lsys")
    assert [str(w) for w in derivation(model, 4)] == ["A(1,1)", "A(1,2)", "A(2,3)", "A(3,5)", "A(5,8)"]


def test_eq_5_8_newton_iterates_to_six_places():
    model = lsys_studio.load(GRAMMARS / "eq_5_7_newton.lsys")
    xs = [w[0].params[0] for w in derivation(model, 3)]
    assert [round(x, 6) for x in xs] == [1.0, 1.5, 1.416667, 1.414216]
    assert all(w[0].params[1] == 2 for w in derivation(model, 3))


def test_eq_5_7_condition_stops_rewriting_once_x_squared_equals_c():
    model = parse_lsys("axiom: A(2,4); A(x,c) : x*x != c -> A(0.5*(x + c/x), c);")
    assert str(derive(model, 5)) == "A(2,4)"


def test_eq_11_2_iteration_table_and_concatenation():
    model = lsys_studio.load(GRAMMARS / "eq_11_2_melody.lsys")
    words = [w.compact() for w in derivation(model, 5)]
    assert words == ["C", "E", "CGC", "EE", "CGCCGC", "EEEE"]
    assert "".join(words) == "CECGCEECGCCGCEEEE"


def test_empty_successor_erases_the_module():
    assert str(derive(parse_lsys("axiom: A G B; G -> ;"), 1)) == "A B"
