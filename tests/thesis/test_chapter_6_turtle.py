"""The thesis's turtle example, L-system (5.1) at derivation 3 (6.4, Figure 6-4), against hand derivations."""

import math

import numpy as np
import pytest
from support.paths import REPO

import lsys_studio
from lsys_studio.develop.engines import derive
from lsys_studio.interpret.turtle import Turtle

TREE = REPO / "grammars" / "turtle_5_1_tree.lsys"


def test_the_first_derivation_draws_the_segments_worked_out_by_hand():
    # mu_1 = F F R [ R F L F L F ] L [ L F R F R F ], R = right turn, L = left turn, 90 degrees, l = 1:
    # up (0,0)-(0,1)-(0,2); branch 1 turns right twice (down), then left, left: (0,2)-(0,1)-(1,1)-(1,2);
    # branch 2 starts heading up again after R then L: left, then right, right: (0,2)-(-1,2)-(-1,3)-(0,3).
    model = lsys_studio.load(TREE)
    g = Turtle.for_model(model, angle=90).interpret(derive(model, 1))
    segments = [tuple(map(tuple, np.round(s, 12) + 0.0)) for s in zip(g.lines.start[:, :2], g.lines.end[:, :2],
                                                                       strict=True)]
    assert segments == [((0, 0), (0, 1)), ((0, 1), (0, 2)), ((0, 2), (0, 1)), ((0, 1), (1, 1)), ((1, 1), (1, 2)),
                        ((0, 2), (-1, 2)), ((-1, 2), (-1, 3)), ((-1, 3), (0, 3))]


def test_derivation_3_at_90_degrees_has_the_hand_derived_segment_count_and_bounding_box():
    # Each F of mu_1 becomes a copy of mu_(n-1), which ends 2^(n-1) further along its heading with the
    # heading unchanged; at 90 degrees the copies' boxes rotate exactly, so box_n is the union of the
    # eight rotated, translated box_(n-1): box_1 = [-1,1]x[0,3], box_2 = [-3,3]x[0,7], box_3 = [-7,7]x[0,15].
    # Segments: 8^3 = 512.
    model = lsys_studio.load(TREE)
    g = Turtle.for_model(model, angle=90).interpret(derive(model, 3))
    assert g.segment_count == 512
    lo, hi = g.bounds()
    assert lo.tolist() == [-7.0, 0.0, 0.0]
    assert hi.tolist() == [7.0, 15.0, 0.0]


def _self_similar_segments(n: int, delta: float) -> np.ndarray:
    """Segments of (5.1) at derivation n from its self-similarity, without a turtle: S_n is the union over
    the eight F of mu_1 (start t_i, heading turned by a_i delta) of 2^(n-1) t_i + R(a_i delta) S_(n-1)."""
    d = math.radians(delta)

    def step(p, a):  # one F from p with the heading turned a deltas left of up
        return (p[0] - math.sin(a * d), p[1] + math.cos(a * d))

    # mu_1 = F F R [ R F L F L F ] L [ L F R F R F ]: the trunk, then the branches from (the trunk's end)
    turns = [0, 0, -2, -1, 0, 1, 0, -1]
    trunk = [(0.0, 0.0), step((0.0, 0.0), 0)]
    top = step(trunk[1], 0)
    branch1 = [top, step(top, -2)]
    branch1.append(step(branch1[1], -1))
    branch2 = [top, step(top, 1)]
    branch2.append(step(branch2[1], 0))
    starts = trunk + branch1 + branch2
    seg = np.array([[[0.0, 0.0], [0.0, 1.0]]])
    for k in range(1, n + 1):
        parts = []
        for (tx, ty), a in zip(starts, turns, strict=True):
            c, s = math.cos(a * d), math.sin(a * d)
            parts.append(seg @ np.array([[c, -s], [s, c]]).T + 2 ** (k - 1) * np.array([tx, ty]))
        seg = np.concatenate(parts)
    return seg


@pytest.mark.parametrize("delta", [22.5, 90.0, 25.7])
def test_derivation_3_matches_the_self_similar_construction(delta):
    model = lsys_studio.load(TREE)
    g = Turtle.for_model(model, angle=delta).interpret(derive(model, 3))
    expected = _self_similar_segments(3, delta)
    assert g.segment_count == len(expected) == 512
    got = np.stack([g.lines.start[:, :2], g.lines.end[:, :2]], axis=1)
    np.testing.assert_allclose(np.sort(got.reshape(-1, 4), axis=0), np.sort(expected.reshape(-1, 4), axis=0),
                               atol=1e-9)
    lo, hi = g.bounds()
    pts = expected.reshape(-1, 2)
    np.testing.assert_allclose(lo[:2], pts.min(axis=0), atol=1e-9)
    np.testing.assert_allclose(hi[:2], pts.max(axis=0), atol=1e-9)


def test_the_shipped_tree_uses_22_5_degrees_and_three_steps():
    model = lsys_studio.load(TREE)
    assert model.settings_dict["angle"] == 22.5 and model.settings_dict["steps"] == 3
    assert model.equivalents == {"L": "+", "R": "-"}
