"""Issue 20 §4: equations too stiff to follow fail fast. A big grid may try few integration steps a tick (its
work budget), so once the steps left cannot reach the end of the tick even growing as fast as the integrator
allows, it says "too stiff" at once instead of trying hundreds of steps it cannot accept (a stiff 250 x 250
reaction-diffusion grid evaluated its equations 272 times before its error; main took 35 s on a loaded machine)."""

from __future__ import annotations

import numpy as np
import pytest
from support.paths import REPO

from lsys_studio.develop.cells import CellWorld
from lsys_studio.develop.cells.ode import OdeError, integrate
from lsys_studio.errors import EvaluationError
from lsys_studio.lang.cell_parser import parse_cell


class Counted:
    """dy/dt = -rate * y, counting its evaluations."""

    def __init__(self, rate: float):
        self.rate, self.calls = rate, 0

    def __call__(self, t, y):
        self.calls += 1
        return -self.rate * y


def test_a_stiff_big_system_is_refused_after_a_few_evaluations():
    f = Counted(9e15)  # 125 000 values: the two of each cell of a 250 x 250 grid; 200 tries a tick allowed
    with pytest.raises(OdeError, match="too stiff .* more than 200 integration steps between 0 and 1 beats"):
        integrate(f, 0.0, np.full(125_000, 4.0), 1.0)
    # the tries budget bounds it (7 evaluations a try); the dense-output memory cap no longer cuts the steps to
    # 16 (it replays steps past it instead: tests/develop/cells/test_rates_memory_budget.py)
    assert f.calls <= 7 * 200 + 2


@pytest.mark.parametrize("rate", [1.0, 50.0, 200.0])
def test_a_system_the_steps_can_follow_is_solved(rate):
    f = Counted(rate)  # 2 000 values: 299 steps a tick allowed; decay at 200/beat takes 278 of them
    seg = integrate(f, 0.0, np.full(2000, 4.0), 1.0)
    assert np.allclose(seg.y1, 4.0 * np.exp(-rate), rtol=1e-6, atol=1e-12)
    assert seg(0.5)[0] == pytest.approx(4.0 * np.exp(-rate / 2), rel=1e-5, abs=1e-12)


def test_a_stiff_250_by_250_grid_stops_with_the_located_message():
    text = (REPO / "grammars" / "cell_reaction_diffusion.cell").read_text()
    text = text.replace("real Da = 0.125;", "real Da = 9007199254740993;")
    text = text.replace("ReactionDiffusion(128, 128);", "ReactionDiffusion(250, 250);")
    world = CellWorld(parse_cell(text, "rd.cell"))
    with pytest.raises(EvaluationError) as err:
        world.develop(3.5)
    d = err.value.first
    assert (d.file, d.line, d.column) == ("rd.cell", 36, 12)
    assert "too stiff (or too erratic) to follow: more than 200 integration steps between 0 and 1 beats" in d.message
    assert "'ReactionDiffusion::R'" in d.message
