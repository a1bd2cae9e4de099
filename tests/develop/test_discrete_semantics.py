"""Stochastic choice, context matching, parameters and limits of discrete development."""

from collections import Counter

import pytest

from lsys_studio.develop.engines import derive
from lsys_studio.errors import EvaluationError, GrowthLimitError
from lsys_studio.lang import parse_lsys


def test_stochastic_frequencies_within_one_percent_of_the_weights():
    model = parse_lsys("axiom: " + "C " * 60000 + "; C -> D : 0.2; C -> E : 0.3; C -> F : 0.5;")
    counts = Counter(derive(model, 1, seed=7).names())
    total = sum(counts.values())
    for sym, weight in (("D", 0.2), ("E", 0.3), ("F", 0.5)):
        assert abs(counts[sym] / total - weight) < 0.01


def test_each_occurrence_gets_its_own_choice():
    model = parse_lsys("axiom: C C C C C C C C C C C C C C C C; C -> D : 1/2; C -> E : 1/2;")
    assert set(derive(model, 1, seed=3).names()) == {"D", "E"}


def test_same_seed_same_word_and_seed_statement_is_the_default():
    text = "axiom: C C C C C C C C C C; C -> D : 1/2; C -> E : 1/2;"
    model = parse_lsys(text)
    assert str(derive(model, 3, seed=11)) == str(derive(model, 3, seed=11))
    assert {str(derive(model, 1, seed=s)) for s in range(20)} != {str(derive(model, 1, seed=0))}
    seeded = parse_lsys("seed 11; " + text)
    assert str(derive(seeded, 3)) == str(derive(model, 3, seed=11))
    assert str(derive(seeded, 3, seed=5)) == str(derive(model, 3, seed=5))  # the caller's seed overrides


def test_context_skips_branches_when_looking_right_and_left():
    model = parse_lsys("axiom: A [ X ] B; A > B -> Y; B < A -> Z;")
    # 'A > B': the branch [X] after A is skipped. 'B < A': nothing matches B (its left is A? no: B's
    # left neighbour, skipping the branch, is A, so 'A < B' would; here the rule is for A with left B).
    assert str(derive(model, 1)) == "Y [ X ] B"
    model = parse_lsys("axiom: A [ X ] B; A < B -> Z;")
    assert str(derive(model, 1)) == "A [ X ] Z"


def test_left_context_steps_out_of_a_branch_to_its_parent():
    model = parse_lsys("axiom: A [ B ] C; A < B -> X;")
    assert str(derive(model, 1)) == "A [ X ] C"


def test_right_context_does_not_leave_a_branch():
    model = parse_lsys("axiom: A [ B ] C; B > C -> X;")
    assert str(derive(model, 1)) == "A [ B ] C"


def test_ignored_symbols_are_skipped_in_context():
    model = parse_lsys("ignore + -; axiom: A + - B; A > B -> X;")
    assert str(derive(model, 1)) == "X + - B"
    assert str(derive(parse_lsys("axiom: A + - B; A > B -> X;"), 1)) == "A + - B"


def test_parametric_context_binds_neighbour_parameters():
    model = parse_lsys("axiom: A(1) B(5) A(2); A(x) < B(y) > A(z) -> B(x + y + z);")
    assert str(derive(model, 1)) == "A(1) B(8) A(2)"


def test_parameter_count_must_match_for_a_production_to_apply():
    model = parse_lsys("axiom: A(1) A(1,2) A; A(x) -> B(x);")
    assert str(derive(model, 1)) == "B(1) A(1,2) A"


def test_conditions_use_c_truth_values_and_thesis_logic_operators():
    model = parse_lsys("axiom: A(1) A(2) A(3); A(x) : x > 1 & x < 3 | x == 1 -> B(x > 1);")
    assert str(derive(model, 1)) == "B(0) B(1) A(3)"


def test_first_matching_production_in_order_applies():
    model = parse_lsys("axiom: A(5); A(x) : x > 1 -> B; A(x) : x > 3 -> C;")
    assert str(derive(model, 1)) == "B"


def test_growth_limit_stops_with_a_clear_message():
    model = parse_lsys("axiom: F; F -> F F;")
    with pytest.raises(GrowthLimitError) as err:
        derive(model, 30, size_limit=1000)
    assert "more than the limit of 1,000" in err.value.message
    assert "step 10" in err.value.message


def test_growth_limit_applies_to_parametric_systems_too():
    model = parse_lsys("axiom: F(1); F(x) -> F(x) F(x+1);")
    with pytest.raises(GrowthLimitError):
        derive(model, 30, size_limit=500)


def test_division_by_zero_at_derivation_time_names_the_production():
    model = parse_lsys("axiom: A(0);\nA(x) -> A(1/x);")
    with pytest.raises(EvaluationError) as err:
        derive(model, 1)
    d = err.value.first
    assert (d.line, d.column) == (2, 11)  # the failing sub-expression 1/x, not the production's start
    assert d.message == "division by zero (rewriting A(0) at derivation step 1)"


def test_keyed_random_gives_the_same_value_for_the_same_key():
    model = parse_lsys("axiom: A(3) A(3) A(4); A(x) -> B(random_k(x, 0, 1));")
    vals = [m.params[0] for m in derive(model, 1)]
    assert vals[0] == vals[1] != vals[2]
    plain = derive(parse_lsys("axiom: A(3) A(3); A(x) -> B(random(0, 1));"), 1)
    assert plain[0].params != plain[1].params


def test_macros_expand_before_parsing():
    model = parse_lsys("#define k_min 0.5\n#define sq(x) ((x)*(x))\naxiom: A(3);\nA(x) -> A(sq(x) + k_min);")
    assert str(derive(model, 1)) == "A(9.5)"


def test_data_reads_numbers_from_the_program_folder(tmp_path):
    (tmp_path / "curve.txt").write_text("0.5\n1.5\n2.5\n")
    prog = tmp_path / "p.lsys"
    prog.write_text('axiom: A(1);\nA(i) -> A(i + 1) B(data("curve.txt", i));\n')
    import lsys_studio

    word = derive(lsys_studio.load(prog), 2)
    assert str(word) == "A(3) B(1.5) B(0.5)"


def test_data_refuses_files_outside_the_program_folder(tmp_path):
    prog = tmp_path / "p.lsys"
    prog.write_text('axiom: A(1);\nA(i) -> B(data("../secret.txt", 1));\n')
    import lsys_studio

    with pytest.raises(EvaluationError) as err:
        derive(lsys_studio.load(prog), 1)
    assert "outside the program's folder" in err.value.message
