"""The memory budget of a rate segment's dense output (issue 18's regression after issue 20's hardening): past
``_MAX_STORED`` numbers a step keeps only where it is and is replayed when read, so a big world that needs
many steps a beat (Figure 9-4's 128 x 128 grid needs up to 29) develops on, and reads the same numbers;
a stiff big world still stops at its work budget with its located message, in bounded memory."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from support.paths import REPO

from lsys_studio.develop.cells import CellWorld, ode
from lsys_studio.errors import EvaluationError
from lsys_studio.lang.cell_parser import parse_cell

RD = REPO / "grammars" / "cell_reaction_diffusion.cell"


def _oscillator(t, y):
    return np.array([y[1], -y[0] + np.sin(3 * t) * y[1]])


def test_light_steps_replayed_read_the_same_numbers_bit_for_bit(monkeypatch):
    whole = ode.integrate(_oscillator, 0.0, np.array([1.0, 0.0]), 20.0)
    monkeypatch.setattr(ode, "_MAX_STORED", 3 * 7 * 2)  # three steps kept whole, the rest light
    light = ode.integrate(_oscillator, 0.0, np.array([1.0, 0.0]), 20.0)
    assert len(light.steps) == len(whole.steps) > 100 and sum(s[2] is None for s in light.steps) == len(whole.steps) - 3
    times = np.linspace(0.0, 20.0, 401)
    for t in [*times, *times[::-40], 7.7, 0.01, 19.99]:  # forwards, backwards (replayed from the start), jumps
        assert np.array_equal(light(float(t)), whole(float(t))), t
    assert np.array_equal(light.y1, whole.y1) and np.array_equal(light.f1, whole.f1)


def _reaction_diffusion(size: int) -> CellWorld:
    text = RD.read_text().replace("ReactionDiffusion(128, 128)", f"ReactionDiffusion({size}, {size})")
    return CellWorld(parse_cell(text, RD.name))


def test_a_world_past_the_memory_budget_develops_on_and_grows_the_same_pattern(monkeypatch):
    """16 x 16 with a budget of two whole steps is the pressure the 128 x 128 grid has (18 whole steps, up to
    29 needed): it reaches 1 200 beats (the 128 x 128 grid failed at beat ~622) with the pattern unchanged."""
    whole = _reaction_diffusion(16)
    whole.develop(1200.5)
    monkeypatch.setattr(ode, "_MAX_STORED", 2 * 7 * 512)
    light = _reaction_diffusion(16)
    light.develop(1200.5)
    assert light.now == whole.now >= 1200
    state = [np.array(c.s) for c in light._walk_cells()]
    assert len(state) >= 256
    assert all(np.array_equal(a, np.array(b.s)) for a, b in zip(state, whole._walk_cells(), strict=True))


def test_stiff_rates_on_a_big_grid_still_stop_located_in_bounded_memory():
    """Figure 9-4's program made stiff on a 64 x 64 grid: its steps grow past the whole-step budget, and it
    stops at the work budget (rejected tries count) with the message at the module."""
    text = RD.read_text().replace("ReactionDiffusion(128, 128)", "ReactionDiffusion(64, 64)")
    text = text.replace("rate a = s * (16 - a * b)", "rate a = -1e9 * a + s * (16 - a * b)")
    tracemalloc.start()
    try:
        with pytest.raises(EvaluationError) as info:
            CellWorld(parse_cell(text, RD.name)).develop(2.0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "too stiff (or too erratic) to follow" in info.value.message and info.value.line == 36
    assert peak < 200e6, peak  # whole steps up to the budget (32 MB), none past it
