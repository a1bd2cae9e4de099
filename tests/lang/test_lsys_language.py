"""The forms of the .lsys language: how text becomes modules, directives and productions."""

import math

import pytest

from lsys_studio.develop.engines import derive
from lsys_studio.lang import FUNCTIONS, parse_lsys


def names(text):
    return [m.name for m in parse_lsys(text).axiom]


def test_note_names_are_single_modules_with_accidentals_and_register():
    assert names("axiom: C#4 e& G B@3 Ab;") == ["C#4", "e&", "G", "B@3", "A", "b"]


def test_undeclared_runs_split_into_letters_declared_names_stay_whole():
    assert names("axiom: FFR;") == ["F", "F", "R"]
    assert names("module bar, HC; axiom: bar HC HCH;") == ["bar", "HC", "H", "C", "H"]


def test_equiv_declares_its_multi_character_symbols():
    model = parse_lsys("equiv + turn plus; axiom: turn plus +;")
    assert [m.name for m in model.axiom] == ["turn", "plus", "+"]
    assert model.equivalents == {"turn": "+", "plus": "+"}


def test_parenthesis_right_after_a_module_opens_its_parameters_after_a_space_a_group():
    model = parse_lsys("axiom: A(1) A (B C) (D) +(30);")
    assert [(m.name, m.args is not None) for m in model.axiom] == [
        ("A", True), ("A", False), ("(", False), ("B", False), ("C", False), (")", False),
        ("(", False), ("D", False), (")", False), ("+", True)]


def test_group_chords_survive_derivation_as_bracket_modules():
    assert str(derive(parse_lsys("axiom: c (. + + + . + + + .);"), 0)) == "c ( . + + + . + + + . )"


def test_comments_and_block_comments_are_removed():
    model = parse_lsys("// a comment\naxiom: A /* inline */ B; /* block\nover lines */ A -> C;")
    assert str(derive(model, 1)) == "C B"


def test_set_statements_define_constants_usable_in_expressions():
    model = parse_lsys("set growth = 2; axiom: A(1); A(x) -> A(x * growth);")
    assert model.settings_dict == {"growth": 2.0}
    assert str(derive(model, 3)) == "A(8)"


def test_operators_follow_c_precedence_and_power_is_right_associative():
    word = derive(parse_lsys("axiom: A(1 + 2 * 3, 2 ^ 3 ^ 2, -2 ^ 2, 7 % 4, 1 < 2 == 1, !0 + 1);"), 0)
    assert word[0].params == (7.0, 512.0, -4.0, 3.0, 1.0, 2.0)


def test_duration_and_pi_constants():
    word = derive(parse_lsys("axiom: A(WN, QN, XN, PI);"), 0)
    assert word[0].params == (4.0, 1.0, 0.0625, math.pi)


def test_printer_round_trips_to_the_same_model():
    text = ("seed 4; module bar; equiv + turn; ignore - ; resolve specific; set k = 0.5;\n"
            "axiom: bar(1) A(2, 3) [ + F ] (C E G);\n"
            "A(x, y) < bar(z) > F : x > 1 && !(z == 2) -> bar(z * k) F(sin(x) ^ 2, -y);\n"
            "F -> F F : 1/3; F -> F : 2/3; G -> ;\n")
    model = parse_lsys(text)
    again = parse_lsys(model.to_text())
    assert again.to_text() == model.to_text()
    assert str(derive(again, 3)) == str(derive(model, 3))


@pytest.mark.parametrize("call, expected", [
    ("step(1, 0.5)", 0.0), ("step(1, 1)", 1.0), ("pulse(1, 2, 1.5)", 1.0), ("pulse(1, 2, 3)", 0.0),
    ("clamp(5, 0, 2)", 2.0), ("linear(2, 4, 0.25)", 2.5), ("linearstep(2, 4, 3)", 0.5),
    ("smooth(0, 10, 0.5)", 5.0), ("smoothstep(0, 1, 0.25)", 0.15625), ("spline(0, 1, 2, 3, 4)", 2.0),
    ("spline(1, 1, 2, 3, 4)", 3.0), ("if(0, 1, 2)", 2.0), ("sign(-3)", -1.0), ("floor(-1.5)", -2.0),
    ("ceil(1.2)", 2.0), ("log(100)", 2.0), ("ln(E)", 1.0), ("pow(2, 10)", 1024.0), ("sqrt(27, 3)", 3.0),
])
def test_builtin_functions(call, expected):
    assert derive(parse_lsys(f"axiom: A({call});"), 0)[0].params[0] == pytest.approx(expected)


def test_random_distributions_have_the_right_moments():
    n = 4000
    word = derive(parse_lsys("axiom: " + "A " * n + "; A -> B(gaussian(5, 2)) C(poisson(3)) D(irandom(1, 6));"), 1)
    g = [m.params[0] for m in word if m.name == "B"]
    p = [m.params[0] for m in word if m.name == "C"]
    d = {m.params[0] for m in word if m.name == "D"}
    mean = sum(g) / n
    assert abs(mean - 5) < 0.15 and abs(math.sqrt(sum((x - mean) ** 2 for x in g) / n) - 2) < 0.15
    assert abs(sum(p) / n - 3) < 0.15
    assert d == {1.0, 2.0, 3.0, 4.0, 5.0, 6.0}


def test_noise_functions_are_smooth_and_bounded():
    vals = [FUNCTIONS["noise1D"].impl(i / 100) for i in range(1000)]
    assert all(-1 <= v <= 1 for v in vals)
    assert max(abs(a - b) for a, b in zip(vals, vals[1:], strict=False)) < 0.05
    assert FUNCTIONS["noise3D"].impl(1.3, 2.7, 0.1) == FUNCTIONS["noise3D"].impl(1.3, 2.7, 0.1)
    assert FUNCTIONS["turbulence"].impl(0.3, 0.2, 0.1, 4) >= 0


def test_every_function_in_the_table_has_a_doc_and_group():
    for fn in FUNCTIONS.values():
        assert fn.doc and fn.group in {"maths", "interpolation", "random", "noise", "environment"}


def test_set_constants_can_use_earlier_ones():
    model = parse_lsys("set a = 2; set b = a * 3 + 1; axiom: A(b);")
    assert model.settings_dict == {"a": 2.0, "b": 7.0}
    assert str(derive(model, 0)) == "A(7)"


def test_weights_may_use_set_constants():
    model = parse_lsys("set p = 0.25; axiom: C; C -> D : p; C -> E : 1 - p;")
    assert [p.weight for p in model.productions] == [0.25, 0.75]


def test_equiv_names_are_not_printed_as_module_declarations():
    model = parse_lsys("equiv C2 K; equiv F#2 HC; module bar; axiom: K HC bar;")
    assert model.declared == ("bar",)
    again = parse_lsys(model.to_text())
    assert [m.name for m in again.axiom] == ["K", "HC", "bar"]


def test_a_negated_base_of_a_power_keeps_its_meaning_when_printed():
    from lsys_studio.lang.expr import Binary, Num, Unary, expr_text

    e = Binary(1, 1, "^", Unary(1, 1, "-", Num(1, 1, 2.0)), Num(1, 1, 2.0))
    assert expr_text(e) == "(-2)^2"
    assert derive(parse_lsys(f"axiom: A({expr_text(e)});"), 0)[0].params == (4.0,)
