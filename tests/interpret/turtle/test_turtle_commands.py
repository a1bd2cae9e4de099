"""Each turtle command of Tables 6-1 to 6-4 (and the colour commands) does what the table says."""

import math

import numpy as np
import pytest

import lsys_studio
from lsys_studio.develop.engines import derive
from lsys_studio.errors import SourceError
from lsys_studio.geometry.turtle_commands import COMMANDS, default_value, reference_markdown
from lsys_studio.interpret.turtle import Turtle, TurtleError, TurtleSettings, check_program


def ends(g):
    return [tuple(np.round(e, 9) + 0.0) for e in g.lines.end]


def test_the_turtle_starts_at_the_origin_heading_up_with_left_minus_x_and_up_plus_z(make_word):
    g = Turtle().interpret(make_word("F"))
    assert g.path.start.tolist() == [[0, 0, 0]]
    assert g.path.heading.tolist() == [[0, 1, 0]]
    assert g.path.up.tolist() == [[0, 0, 1]]
    assert ends(g) == [(0, 1, 0)]


@pytest.mark.parametrize("turn, heading", [
    ("+", (-1, 0, 0)),  # turn left: H towards L = -x
    ("-", (1, 0, 0)),  # turn right
    ("&", (0, 0, -1)),  # pitch down: H towards -U
    ("^", (0, 0, 1)),  # pitch up
    ("\\", (0, 1, 0)),  # rolls leave the heading alone
    ("/", (0, 1, 0)),
    ("|", (0, -1, 0)),  # turn around
])
def test_turns_move_the_heading_the_way_table_6_1_says(make_word, turn, heading):
    g = Turtle().interpret(make_word(turn, "F"))
    assert ends(g) == [heading]


def test_rolls_turn_left_and_up_about_the_heading(make_word):
    g = Turtle().interpret(make_word("\\", "+", "F"))  # after rolling left, L points to -z... so + heads there
    assert ends(g) == [(0, 0, -1)]
    g = Turtle().interpret(make_word("/", "+", "F"))
    assert ends(g) == [(0, 0, 1)]


def test_parameters_override_the_defaults_and_the_program_sets_length_and_angle(make_word):
    g = Turtle(TurtleSettings(length=2, angle=30)).interpret(make_word("+", "F", ("+", (60,)), ("F", (0.5,))))
    a = math.radians(30)
    p1 = (-2 * math.sin(a), 2 * math.cos(a))
    np.testing.assert_allclose(g.lines.end[:, :2], [p1, (p1[0] - 0.5, p1[1])], atol=1e-12)
    model = lsys_studio.load("set length = 3; set angle = 45; axiom: + F;")
    g = Turtle.for_model(model).interpret(derive(model, 0))
    np.testing.assert_allclose(g.lines.end[0], [-3 / math.sqrt(2), 3 / math.sqrt(2), 0], atol=1e-12)


def test_turn_around_takes_a_count(make_word):
    assert ends(Turtle().interpret(make_word(("|", (2,)), "F"))) == [(0, 1, 0)]


def test_small_f_moves_without_drawing(make_word):
    g = Turtle().interpret(make_word("f", "F", ("f", (2,)), "F", "X"))
    assert ends(g) == [(0, 2, 0), (0, 5, 0)]
    assert g.path.drawn.tolist() == [False, True, False, True]


def test_equiv_aliases_act_like_their_base_symbol():
    model = lsys_studio.load("module turn, grow; equiv + turn; equiv F grow; axiom: grow turn grow(2);")
    g = Turtle.for_model(model).interpret(derive(model, 0))
    assert ends(g) == [(0, 1, 0), (-2, 1, 0)]


def test_brackets_restore_the_whole_state(make_word):
    inside = ("&", ("+", (33,)), ("!", (0.3,)), ("*", (0.9,)), ("color", (1, 0, 0)), ("alpha", (0.2,)),
              ("S", (3,)), "F", "f")
    g = Turtle().interpret(make_word("F", "[", *inside, "]", "sphere", "F", "[", "[", *inside, "]", "]", "box", "F"))
    # after each ']' the turtle is back where it was, heading up, drawing white lines at default lod/scale
    assert ends(g) == [(0, 1, 0), (0, 2, 0), (0, 3, 0)]
    assert np.all(g.lines.color == 1.0)
    p = g.primitives
    np.testing.assert_allclose(p.matrix[:, :3, 3], [[0, 1, 0], [0, 2, 0]])
    np.testing.assert_allclose(p.matrix[:, :3, :3], [np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]])] * 2, atol=1e-12)
    assert p.lod.tolist() == [0.5, 0.5]
    assert len(g.cylinders) == 2 and np.allclose(g.cylinders.radius, 0.3)
    np.testing.assert_allclose(g.cylinders.color, [[1, 0, 0, 0.2]] * 2)


def test_width_draws_cylinders_and_zero_draws_lines_again(make_word):
    g = Turtle().interpret(make_word("!", "F", ("!", (0,)), "F"))
    assert len(g.cylinders) == 1 and g.cylinders.radius.tolist() == [0.1]  # default r = l/10
    assert len(g.lines) == 1
    m = g.cylinders.matrices()[0]
    np.testing.assert_allclose(m @ [1, 0, 0, 1], [0, 1, 0, 1])  # unit cylinder's far end is the segment end
    np.testing.assert_allclose(m @ [0, 1, 0, 1], [-0.1, 0, 0, 1])  # its radius along L


@pytest.mark.parametrize("name, size", [("sphere", [1, 0, 0]), ("box", [1, 1, 1]), ("torus", [0.1, 0.5, 0]),
                                        ("cone", [0.1, 1, 0]), ("disc", [0, 1, 0])])
def test_primitives_take_their_table_defaults(make_word, name, size):
    g = Turtle().interpret(make_word("F", name))
    assert g.primitives.size.tolist() == [size]
    assert g.primitives.kind.tolist() == [["sphere", "box", "torus", "cone", "disc"].index(name)]
    assert ends(g) == [(0, 1, 0)]  # primitives do not move the turtle


def test_transform_commands_scale_shear_and_reset_instanced_geometry(make_word):
    g = Turtle().interpret(make_word(("S", (2,)), ("SX", (3,)), "sphere", "RT", "sphere", ("SH", (45,)), "sphere"))
    m = g.primitives.matrix[:, :3, :3]
    frame = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]])  # H, L, U as columns
    np.testing.assert_allclose(m[0], frame @ np.diag([6, 2, 2]), atol=1e-12)
    np.testing.assert_allclose(m[1], frame, atol=1e-12)
    # SH(45) about U: U leans towards H; a point on U moves along H by tan 45 = 1
    np.testing.assert_allclose(m[2] @ [0, 0, 1], frame @ [1, 0, 1], atol=1e-12)


def test_colour_commands_set_rgb_hsv_and_alpha(make_word):
    g = Turtle().interpret(make_word(("color", (0.5,)), "F", ("hsv", (120, 1, 1)), "F", ("alpha", (0.25,)),
                                     ("color", (1, 0.5, 0)), "F"))
    np.testing.assert_allclose(g.lines.color, [[0.5, 0.5, 0.5, 1], [0, 1, 0, 1], [1, 0.5, 0, 0.25]])


def test_lod_is_clamped_to_0_1(make_word):
    g = Turtle().interpret(make_word(("*", (3,)), "!", "F", ("*", (-1,)), "F"))
    assert g.cylinders.lod.tolist() == [1.0, 0.0]


def test_scale_multiplies_every_parameter_defaults_included(make_word):
    g = Turtle().interpret(make_word("F", "+", "F"), scale=[2.0, 0.5, 1.0])
    np.testing.assert_allclose(g.lines.end[:, :2], [[0, 2], [-math.sqrt(0.5), 2 + math.sqrt(0.5)]], atol=1e-12)


def test_too_many_parameters_and_unbalanced_brackets_are_errors_that_say_where(make_word):
    with pytest.raises(TurtleError, match=r"module 1 'F' has 2 parameters; the turtle command F\(l\) takes at most 1"):
        Turtle().interpret(make_word("X", ("F", (1, 2))))
    with pytest.raises(TurtleError, match=r"module 2 is a '\]' that closes no '\['"):
        Turtle().interpret(make_word("F", "X", "]"))
    with pytest.raises(TurtleError, match="module 0 'F' gives the turtle a value that is not a finite number"):
        Turtle().interpret(make_word(("F", (math.inf,))))


def test_the_program_check_points_at_too_many_parameters_and_undeclared_commands():
    with pytest.raises(SourceError) as exc:
        check_program(lsys_studio.load("axiom: F +(1, 2);"))
    d = exc.value.first
    assert (d.line, d.column, d.message) == (1, 10, "the turtle command +(a) takes at most 1 parameter, not 2")
    warnings = check_program(lsys_studio.load("axiom: FSX F;"))
    assert [(w.column, w.message) for w in warnings] == [
        (9, "'SX' reads as 2 modules (S X); to use the turtle command SX write it apart from its neighbours, "
            "e.g. 'F SX F'")]
    assert check_program(lsys_studio.load("axiom: F SX F;")) == []


def test_settings_are_checked():
    with pytest.raises(TurtleError, match="'lod' must be in 0..1"):
        TurtleSettings(lod=2)
    with pytest.raises(TurtleError, match="'angle' must be a finite number"):
        TurtleSettings(angle=math.nan)


def test_the_table_covers_every_command_the_thesis_lists_and_its_defaults_are_numbers():
    listed = "f F + - & ^ \\ / | [ ] % S SX SY SZ SH RT ! * sphere box torus cone disc color hsv alpha".split()
    assert sorted(COMMANDS) == sorted(listed)
    for cmd in COMMANDS.values():
        for p in cmd.params:
            assert default_value(p.default, 1.0, 90.0) is not None or p.default in [q.name for q in cmd.params]


def test_the_language_reference_turtle_section_is_generated_from_the_table(grammars):
    doc = (grammars.parent / "docs" / "turtle.md").read_text()
    assert reference_markdown() in doc, "regenerate docs/turtle.md's command table from reference_markdown()"
