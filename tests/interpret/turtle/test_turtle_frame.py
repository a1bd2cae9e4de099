"""The frame stays orthonormal and accurate over a million turns (no drift)."""

import math

import numpy as np

from lsys_studio.develop.word import Alphabet, Word
from lsys_studio.interpret.turtle import INITIAL_FRAME, Turtle, TurtleSettings

N = 1_000_000


def _word(pattern: str, repeat: int, tail: str = "F") -> Word:
    alphabet = Alphabet(list("F+-&^\\/"))
    codes = "".join(alphabet.code(c) for c in pattern) * repeat + alphabet.code(tail)
    return Word(alphabet, codes)


def _frame(g) -> np.ndarray:
    h, u = g.path.heading[-1], g.path.up[-1]
    return np.column_stack([h, np.cross(u, h), u])


def test_a_million_left_turns_end_where_the_angle_sum_says():
    g = Turtle(TurtleSettings(angle=0.7)).interpret(_word("+", N))
    world = math.radians(90 + (0.7 * N) % 360)  # the turtle starts heading up (90 degrees)
    np.testing.assert_allclose(g.path.heading[-1], [math.cos(world), math.sin(world), 0], atol=1e-9)
    np.testing.assert_allclose(g.path.up[-1], [0, 0, 1], atol=0)


def _local(axis: int, sign: int) -> np.ndarray:
    """Exact quarter-turn matrices of the turtle's commands in its own frame (x = H, y = L, z = U)."""
    c, s = 0, sign
    if axis == 2:
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    if axis == 1:
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def test_a_million_three_dimensional_quarter_turns_stay_exact_and_orthonormal():
    pattern = "+&/"  # turn left, pitch down, roll right: 90 degrees each, composed a third of a million times
    repeat = N // 3 + 1
    g = Turtle().interpret(_word(pattern, repeat))
    step = _local(2, 1) @ _local(1, 1) @ _local(0, 1)  # integer arithmetic: no rounding at all
    power = np.eye(3, dtype=int)
    for _ in range(repeat % 24):  # the rotation group of the cube has order 24
        power = power @ step
    assert np.array_equal(np.linalg.matrix_power(step, 24), np.eye(3, dtype=int))
    frame = _frame(g)
    np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(frame, INITIAL_FRAME @ power, atol=1e-9)


def test_a_million_small_three_dimensional_turns_keep_the_frame_orthonormal():
    g = Turtle(TurtleSettings(angle=1.3)).interpret(_word("+&\\^/", N // 5))
    frame = _frame(g)
    np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-12)
    assert abs(np.linalg.det(frame) - 1) < 1e-12


def test_every_frame_of_a_large_random_three_dimensional_word_is_orthonormal():
    rng = np.random.default_rng(7)
    alphabet = Alphabet(list("F+-&^\\/"))
    codes = "".join(alphabet.code(c) for c in rng.choice(list("F+-&^\\/"), 200_000))
    g = Turtle(TurtleSettings(angle=17.0)).interpret(Word(alphabet, codes))
    h, u = g.path.heading, g.path.up
    np.testing.assert_allclose(np.linalg.norm(h, axis=1), 1, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1, atol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ij->i", h, u), 0, atol=1e-12)
