"""The one walk over expression nodes (lang.expr): children, subexpressions, map_children."""

from __future__ import annotations

from lsys_studio.lang.expr import (
    Binary,
    Call,
    Num,
    Str,
    Unary,
    Var,
    children,
    expr_text,
    map_children,
    subexpressions,
)
from lsys_studio.lang.lsys_parser import parse_lsys


def _condition(text: str):
    model = parse_lsys(f"axiom: A(1);\nA(x) : {text} -> A(x);\n")
    return model.productions[0].condition


def test_children_of_each_node_kind():
    x, one = Var(1, 1, "x"), Num(1, 3, 1.0)
    assert children(Binary(1, 1, "+", x, one)) == (x, one)
    assert children(Unary(1, 1, "-", x)) == (x,)
    assert children(Call(1, 1, "max", (x, one))) == (x, one)
    assert children(x) == children(one) == children(Str(1, 1, "f")) == ()


def test_subexpressions_visit_every_node_once_parent_first_right_before_left():
    e = _condition("x > 1 && max(x, 2) < 3")
    nodes = list(subexpressions(e))
    assert nodes[0] is e
    assert [expr_text(n) for n in nodes] == [
        "x > 1 && max(x, 2) < 3", "max(x, 2) < 3", "3", "max(x, 2)", "2", "x", "x > 1", "1", "x"]
    assert len(nodes) == 9


def test_subexpressions_of_several_expressions_start_with_the_last():
    a, b = Var(1, 1, "a"), Binary(1, 1, "*", Var(1, 1, "b"), Num(1, 1, 2.0))
    assert [expr_text(n) for n in subexpressions(a, b)] == ["b * 2", "2", "b", "a"]


def test_map_children_keeps_an_unchanged_node_and_rebuilds_a_changed_one():
    e = _condition("x + 1 > 2")
    assert map_children(e, lambda c: c) is e

    def rename(n):
        return Var(n.line, n.column, "z") if isinstance(n, Var) and n.name == "x" else map_children(n, rename)

    renamed = rename(e)
    assert expr_text(renamed) == "z + 1 > 2"
    assert renamed.right is e.right  # the untouched side is shared, not copied
    assert (renamed.line, renamed.column) == (e.line, e.column)
