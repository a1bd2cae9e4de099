"""C.1-C.2 (conditions, thesis 10.3.2), D.1-D.5 (expression trees, 10.3.2.1) and 10.3.3 (ages and
development functions)."""

from __future__ import annotations

import random

import pytest

from lsys_studio.evolve import MutationError, Probabilities
from lsys_studio.evolve.operators import MAX_EXPR_NODES, Mutator, mutate_expr, node_count, printable
from lsys_studio.lang.expr import Binary, Call, Num, Unary, Var, evaluate, expr_text, is_boolean
from lsys_studio.lang.lsys_parser import parse_lsys


def _expr(text: str):
    return parse_lsys(f"axiom: A(1, 2);\nA(x1, x2) -> A({text}, 0);\n").productions[0].successor[0].args[0]


def _mutate(text: str, key: str, seed: int = 0, names=("x1", "x2"), **kw):
    m = Mutator(random.Random(seed), Probabilities.only(key, value=1.0), constants=(5.0,))
    out = mutate_expr(m, _expr(text), names, **kw)
    return out, m.log


def test_d1_a_variable_becomes_another_formal_parameter():
    out, log = _mutate("x1", "D.1")
    assert isinstance(out, Var) and out.name == "x2" and log == ["D.1: x1 => x2"]


def test_d2_a_constant_moves_by_a_random_amount():
    values = {evaluate(_mutate("5", "D.2", seed=s)[0], {}) for s in range(20)}
    assert 5.0 not in values and len(values) > 3
    assert all(float(v).is_integer() for v in values)  # an integer stays an integer


def test_d3_an_operator_becomes_another_of_the_same_arity():
    seen = {_mutate("x1 + 5", "D.3", seed=s)[0].op for s in range(40)}
    assert "*" in seen and seen <= {"-", "*", "/", "^"}  # x1 + 5 => x1 * 5


def test_d3_keeps_comparisons_comparisons_and_logic_logic():
    for s in range(20):
        out, _ = _mutate("x1 < 5 && x2 > 1", "D.3", seed=s, boolean=True)
        assert out.op in ("||",) and out.left.op in ("<=", ">=", ">", "==", "!=")


def test_d4_a_node_becomes_the_argument_of_a_new_operator():
    seen = set()
    e = _expr("x1 + 5")
    for s in range(3000):
        m = Mutator(random.Random(s), Probabilities.only("D.4", value=0.4), constants=(5.0,))
        out = mutate_expr(m, e, ("x1", "x2"))
        assert node_count(out) >= node_count(e) + 2 * len(m.log)
        seen.add(expr_text(out))
    assert "x2 * (x1 + 5)" in seen  # the thesis's example


def test_d5_an_expression_reduces_to_one_of_its_operands():
    seen = {expr_text(_mutate("x1 + 5", "D.5", seed=s)[0]) for s in range(20)}
    assert seen == {"x1", "5"}  # x1 + 5 => x1 (or 5)


def test_expression_growth_is_bounded():
    m = Mutator(random.Random(1), Probabilities.only("D.4", value=1.0))
    e = _expr("x1")
    for _ in range(30):
        e = mutate_expr(m, e, ("x1", "x2"))
    assert node_count(e) <= MAX_EXPR_NODES


def test_a_power_of_a_negation_is_written_with_pow():
    e = Binary(0, 0, "^", Unary(0, 0, "-", Var(0, 0, "x")), Num(0, 0, 2.0))
    assert printable(e) == Call(0, 0, "pow", (e.left, e.right))
    assert expr_text(printable(e)) == "pow(-x, 2)"


def test_c1_a_parametric_production_splits_on_a_condition(helpers):
    # a(l) -> a(2l) b(l^2)  =>  a(l) : l <= 10 -> a(2l) b(l^2),  a(l) : l > 10 -> (a mutated successor)
    model = helpers.lsys("axiom: a(1);\na(l) -> a(2*l) b(l^2);\n")
    kids = helpers.mutants(model, ["C.1"], n=30, value=1.0)
    complements = 0
    for k in kids:
        p1, p2 = k.model.productions
        assert helpers.successors(k.model, "a")[0] == "a(2 * l) b(l^2)"
        assert is_boolean(p1.condition) and is_boolean(p2.condition)
        assert "l" in expr_text(p1.condition)
        assert helpers.successors(k.model, "a")[1] != "a(2 * l) b(l^2)"
        for value in (0.0, 3.0, 100.0):
            a, b = evaluate(p1.condition, {"l": value}), evaluate(p2.condition, {"l": value})
            complements += a != b
    assert complements > 60  # mostly the complement (l <= 10 / l > 10), sometimes a fresh condition


def test_c1_leaves_non_parametric_and_conditioned_productions_alone(helpers):
    model = helpers.lsys("axiom: a b(1);\na -> a b(1);\nb(x) : x > 1 -> b(x);\n")
    with pytest.raises(MutationError, match="no change"):
        helpers.mutants(model, ["C.1"], n=1, value=1.0)


def test_c2_a_condition_mutates_and_stays_a_condition(helpers):
    model = helpers.lsys((helpers.grammars / "eq_5_7_newton.lsys").read_text())
    kids = helpers.mutants(model, ["C.2"], n=40, value=0.5)
    texts = {expr_text(k.model.productions[0].condition) for k in kids}
    assert len(texts) > 10 and "x * x != c" not in texts
    assert all(is_boolean(k.model.productions[0].condition) for k in kids)


def test_c2_mutates_a_stochastic_group_as_one(helpers):
    model = helpers.lsys("axiom: a(1);\na(x) : x > 1 -> a(x) : 0.5;\na(x) : x > 1 -> a(x + 1) : 0.5;\n")
    for k in helpers.mutants(model, ["C.2"], n=20, value=0.5):
        c1, c2 = (expr_text(p.condition) for p in k.model.productions)
        assert c1 == c2 and helpers.group_sums(k.model) == pytest.approx([1.0])


TIMED = "axiom: (F(1), 0);\n(F(l), 2) -> (F(l * 2), 0) [ (F(l), 0.5) ];\ng_F(l, t, T) = l * t / T;\n"


def test_t1_birth_and_terminal_ages_move_by_an_amount_proportional_to_them(helpers):
    model = helpers.lsys(TIMED)
    kids = helpers.mutants(model, ["T.1"], n=40, value=0.5)
    terminals = {k.model.productions[0].terminal_age for k in kids}
    assert len(terminals) > 5 and all(1.0 <= t <= 3.0 for t in terminals)  # 2 +- 2/2
    births = {evaluate(t.age, {}) for k in kids for t in k.model.productions[0].successor if t.age is not None}
    assert all(0 <= b <= 0.75 for b in births) and len(births) > 3
    assert all(k.model.development == model.development for k in kids)


def test_t2_a_development_function_mutates_like_an_expression(helpers):
    model = helpers.lsys(TIMED)
    kids = helpers.mutants(model, ["T.2"], n=30, value=0.5)
    texts = {expr_text(k.model.development[0].expr) for k in kids}
    assert len(texts) > 10
    names = set()
    for k in kids:
        stack = [k.model.development[0].expr]
        while stack:
            e = stack.pop()
            if isinstance(e, Var):
                names.add(e.name)
            stack.extend(getattr(e, "args", ()) or [getattr(e, n) for n in ("left", "right", "operand")
                                                       if hasattr(e, n)])
    assert names <= {"l", "t", "T"}  # only the function's own arguments


def test_d2_keeps_a_music_command_inside_the_range_of_its_table_row(helpers):
    # vol(x) is 0..1, cc(n, v) 0..127 and whole; unmutated arguments and non-commands are left as they are
    model = helpers.lsys("axiom: a;\na -> vol(0.9) cc(74, 120) a(7.5);\n")
    seen_vol, seen_cc, seen_a = set(), set(), set()
    for child in helpers.mutants(model, ["D.2"], n=80, value=1.0):
        for t in child.model.productions[0].successor:
            args = [evaluate(a, {}) for a in t.args or ()]
            if t.name == "vol":
                seen_vol.update(args)
            elif t.name == "cc":
                seen_cc.update(args)
            elif t.name == "a":
                seen_a.update(args)
    assert seen_vol and all(0 <= v <= 1 for v in seen_vol) and 1.0 in seen_vol  # pushed over 1: clamped
    assert seen_cc and all(0 <= v <= 127 and v == int(v) for v in seen_cc) and 127.0 in seen_cc
    assert any(v < 0 or v > 127 for v in seen_a)  # a(x) is no command: D.2 may take it anywhere
