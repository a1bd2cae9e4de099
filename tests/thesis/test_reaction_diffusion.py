"""Figure 9-4 (thesis 9.2.3.1.2, equation 9.3): ``grammars/cell_reaction_diffusion.cell`` develops Turing
spots and keeps them.

The long run is on a 32 x 32 grid: the equations are the same for every cell, and the pattern's
wavelength (about 8 cells) does not depend on the grid's size, so 32 x 32 (four wavelengths each way, on
a torus) forms the same spots as 128 x 128 at a sixteenth of the cost. ``benchmarks/reaction_diffusion.py``
runs the program's own 128 x 128 grid for 20 000 beats and draws docs/images/reaction_diffusion.png.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lsys_studio.develop.cells import CellWorld
from lsys_studio.errors import EvaluationError
from lsys_studio.export.png import png_bytes
from lsys_studio.interpret.cell_grid import dominant_wavelength, grid_colours, grid_state, torus_regions
from lsys_studio.lang.cell_parser import parse_cell

PROGRAM = Path(__file__).resolve().parents[2] / "grammars" / "cell_reaction_diffusion.cell"
GUARD = "max(s * (a * b - b - beta) + Db * (b_n + b_w + b_e + b_s - 4 * b), -b / timestep)"
PRINTED = "s * (a * b - b - beta) + Db * (b_n + b_w + b_e + b_s - 4 * b)"  # (9.3) without the clamp


def program(size: int, text: str | None = None):
    text = text or PROGRAM.read_text()
    return parse_cell(text.replace("ReactionDiffusion(128, 128)", f"ReactionDiffusion({size}, {size})"),
                      PROGRAM.name)


@pytest.fixture(scope="module")
def developed():
    """The 32 x 32 world at 3000 beats, and its spot counts at 2000, 2500 and 3000 beats."""
    world = CellWorld(program(32))
    counts = []
    for t in (2000, 2500, 3000):
        world.develop(t + 0.5)
        a = grid_state(world, "ReactionDiffusion", ("a",))["a"]
        counts.append(torus_regions(a > a.mean()))
    world.counts = counts
    return world


def test_the_program_clamps_b_as_turk_does():
    assert GUARD in PROGRAM.read_text()


def test_it_develops_3000_beats_and_b_never_goes_negative(developed):
    assert developed.now == 3000
    state = grid_state(developed, "ReactionDiffusion", ("a", "b"))
    assert state["b"].min() >= -1e-9
    assert np.isfinite(state["a"]).all() and 2.0 < state["a"].min() < state["a"].max() < 10.0


def test_it_forms_spots_of_the_turing_wavelength(developed):
    a = grid_state(developed, "ReactionDiffusion", ("a",))["a"]
    high = a > a.mean()
    spots = torus_regions(high)
    assert 10 <= spots <= 30, spots  # 32 x 32 holds about 16 spots 8 cells apart
    assert 0.15 < high.mean() < 0.45, "spots, not stripes or a flat field"
    assert 6.0 <= dominant_wavelength(a) <= 11.0
    assert a.max() - a.min() > 2.0, "a strong pattern, not a ripple"


def test_the_spots_stay_once_formed(developed):
    """From 2000 to 3000 beats the spots neither dissolve nor multiply (a stable pattern)."""
    counts = developed.counts
    assert min(counts) >= 10 and max(counts) - min(counts) <= 2, counts


def test_the_printed_equation_without_the_clamp_blows_up_before_any_pattern():
    """Why the clamp is needed: (9.3) as printed drives b below zero and the system diverges."""
    text = PROGRAM.read_text()
    assert GUARD in text
    world = CellWorld(program(32, text.replace(GUARD, PRINTED)))
    with pytest.raises(EvaluationError, match="rate equations"):
        world.develop(1500)


def test_the_geom_colours_render_as_a_png(developed):
    rgb = grid_colours(developed, "ReactionDiffusion")
    assert rgb.shape == (32, 32, 3) and rgb.std() > 0.05, "the spots show in the colours"
    data = png_bytes(rgb, scale=2)
    assert data.startswith(b"\x89PNG\r\n\x1a\n") and b"IHDR" in data[:16]
