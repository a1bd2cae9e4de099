"""Timed systems: development functions scale what the turtle draws (8.2.1); '%' detaches (8.3)."""

import numpy as np

import lsys_studio
from lsys_studio.interpret.turtle_time import TurtleAnimation

# G draws (equiv F) and grows: its development function makes its length l * age. At t = 2 the module P
# becomes a branch that turns left, detaches and draws one unit; after that the branch must stay where the
# stem's top was at t = 2 even though the stem keeps growing.
SEED_CASE = """
module G;
equiv F G;
g_G(l, age, T) = age;
axiom: (G(1), 0) (P, 0);
(P, 2) -> [ + % F(1) ];
"""


def _lines(g):
    return np.round(np.concatenate([g.lines.start, g.lines.end], axis=1), 6).tolist()


def test_development_functions_scale_the_turtle_parameters():
    anim = TurtleAnimation(lsys_studio.load(SEED_CASE))
    assert _lines(anim.frame(1.5)) == [[0, 0, 0, 0, 1.5, 0]]


def test_a_detached_branch_stays_where_it_was_born_while_its_parent_grows():
    anim = TurtleAnimation(lsys_studio.load(SEED_CASE))
    assert _lines(anim.frame(5.0)) == [[0, 0, 0, 0, 5, 0], [0, 2, 0, -1, 2, 0]]


def test_the_picture_at_a_time_does_not_depend_on_the_times_looked_at_before():
    model = lsys_studio.load(SEED_CASE)
    direct = _lines(TurtleAnimation(model).frame(5.0))
    for times in ([1.0, 2.5, 5.0], [9.0, 0.5, 5.0], [2.0 + 1e-12, 3.0, 5.0]):
        anim = TurtleAnimation(model)
        for t in times:
            g = anim.frame(t)
        assert _lines(g) == direct


def test_without_identities_a_detach_changes_nothing(make_word):
    from lsys_studio.interpret.turtle import Turtle

    g = Turtle().interpret(make_word("F", "%", "F"))
    assert np.round(g.lines.end, 12).tolist() == [[0, 1, 0], [0, 2, 0]]
