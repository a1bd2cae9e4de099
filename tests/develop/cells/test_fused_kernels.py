"""The compiled grid kernels (develop/cells/fused.py) and the reused last derivative give the states the
numpy path gives (issue 13, target 5): bit for bit for operators, min/max/abs/clamp/linearstep; within
1e-12 relative where sqrt/exp/sin/cos come from the C library. The reference is the numpy path with
every segment evaluating f(t0, y0) afresh, as before the change."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lsys_studio.develop.cells import CellWorld, fused, ode, rates
from lsys_studio.errors import EvaluationError
from lsys_studio.interpret.cell_grid import grid_state
from lsys_studio.lang.cell_parser import parse_cell
from lsys_studio.lang.loader import load

GRAMMARS = Path(__file__).resolve().parents[3] / "grammars"
RD = GRAMMARS / "cell_reaction_diffusion.cell"
BOUND = 1e-12  # relative, on every state value (the bound for floats)


@pytest.fixture
def paths(monkeypatch):
    """A function running a world with the compiled path (forced on every grid) or the reference."""

    def world(model, beats, fast, **options):
        monkeypatch.setattr(fused, "FUSED_CELLS", 1 if fast else 1 << 60)
        monkeypatch.setattr(ode, "FUSED_VALUES", 1 if fast else 1 << 60)
        monkeypatch.setattr(rates.Rates, "reuse_derivative", fast)
        w = CellWorld(model, **options)
        w.develop(beats)
        return w

    return world


def rd(size: int, text: str | None = None):
    text = text or RD.read_text()
    return parse_cell(text.replace("ReactionDiffusion(128, 128)", f"ReactionDiffusion({size}, {size})"), RD.name)


def states(world) -> list:
    for v in world._vectors:
        v.sync()
    return [(c.uid, c.master.display, list(c.s)) for c in world.cells()]


def close(x, y) -> bool:
    if isinstance(x, float) and isinstance(y, float):
        if math.isnan(x) or math.isnan(y):
            return math.isnan(x) and math.isnan(y)
        return x == y or abs(x - y) <= BOUND * max(1.0, abs(y))
    if isinstance(x, (list, tuple)) and isinstance(y, (list, tuple)):
        return len(x) == len(y) and all(close(a, b) for a, b in zip(x, y, strict=True))
    return x == y


def test_reaction_diffusion_32_for_500_ticks_is_bit_identical(paths):
    fast, ref = paths(rd(32), 500.5, True), paths(rd(32), 500.5, False)
    assert fast._vectors[0]._kernel is not None and ref._vectors[0]._kernel is None
    a = grid_state(fast, "ReactionDiffusion", ("a", "b"))
    b = grid_state(ref, "ReactionDiffusion", ("a", "b"))
    assert np.array_equal(a["a"], b["a"]) and np.array_equal(a["b"], b["b"])
    assert fast.now == ref.now == 500
    # one evaluation a tick saved: the next segment starts with the derivative the last one ended with
    assert fast._vectors[0].calls <= ref._vectors[0].calls - 490


def test_the_program_s_own_128_grid_compiles_by_default_and_matches():
    """No forcing: 128 x 128 is above the size that gets a kernel; 60 ticks against the numpy path."""
    fast = CellWorld(rd(128))
    assert fast._vectors[0]._kernel is not None
    fast.develop(60.5)
    ref = CellWorld(rd(128))
    ref._vectors[0]._kernel = None
    saved = ode.FUSED_VALUES
    try:
        ode.FUSED_VALUES = 1 << 60
        ref.develop(60.5)
    finally:
        ode.FUSED_VALUES = saved
    assert np.array_equal(fast._vectors[0].S, ref._vectors[0].S)


@pytest.mark.parametrize("path", sorted(GRAMMARS.rglob("*.cell")), ids=lambda p: p.name)
def test_every_cell_grammar_develops_the_same_states(paths, path):
    model = load(path)
    beats = 24.5
    try:
        ref = paths(model, beats, False)
    except EvaluationError as exc:
        with pytest.raises(EvaluationError) as got:
            paths(model, beats, True)
        assert str(got.value) == str(exc)
        return
    fast = paths(model, beats, True)
    assert fast.now == ref.now
    assert close(states(fast), states(ref))


EXACT = ["max({x}, {y})", "min({x}, {y}, 0.5)", "abs({x})", "clamp({x}, -1, 1)", "linearstep(0, 4, {x})",
         "({x}) * ({y})", "({x}) - ({y})", "({x}) / (1 + ({y}) * ({y}))", "-({x})", "({x}) ^ 2"]
LIBM = ["sqrt(abs({x}))", "exp(-abs({x}))", "sin({x})", "cos({x})"]
LEAVES = ["a", "b", "c", "a_n", "b_w", "c_e", "a_s", "0.25", "k", "time * 0.01"]


@st.composite
def expressions(draw, forms, depth=3):
    if depth == 0 or draw(st.integers(0, 3)) == 0:
        return draw(st.sampled_from(LEAVES))
    form = draw(st.sampled_from(forms))
    return form.format(x=draw(expressions(forms, depth - 1)), y=draw(expressions(forms, depth - 1)))


def grid_program(ea: str, eb: str, ec: str = "c", wrap: str = "wrap") -> str:
    return f"""
system G(integer w, integer h) {{
    real k = 0.3;
    pool grid(w, h) vonneumann {wrap};
    module R(real a, real b, real c) {{
        a = 1 + random(-0.5, 0.5);
        b = 1 + random(-0.5, 0.5);
        c = 1 + random(-0.5, 0.5);
      rules:
        (R(a_n, b_n, c_n))(R(a_w, b_w, c_w) me R(a_e, b_e, c_e))(R(a_s, b_s, c_s)) : TRUE :
            rate a = 0.05 * ({ea}) - 0.05 * a,
            rate b = 0.05 * ({eb}) - 0.05 * b,
            rate c = 0.05 * ({ec}) - 0.05 * c;
    }}
}} R();
system top() {{ }} G(6, 5);
"""


@settings(max_examples=4, deadline=None, suppress_health_check=list(HealthCheck))
@given(expressions(EXACT), expressions(EXACT), expressions(EXACT + LIBM))
def test_random_equations_agree(paths, ea, eb, ec):
    """Three random equations a program (one compilation each); bit for bit unless the C library's
    sqrt/exp/sin/cos are used (then within the bound)."""
    model = parse_cell(grid_program(ea, eb, ec), "random.cell")
    try:
        ref = paths(model, 6.5, False)
    except EvaluationError as exc:
        with pytest.raises(EvaluationError) as got:
            paths(model, 6.5, True)
        assert str(got.value) == str(exc)
        return
    fast = paths(model, 6.5, True)
    assert fast._vectors and fast._vectors[0]._kernel is not None
    if not any(f in ec for f in ("sqrt", "exp", "sin", "cos")):
        assert np.array_equal(fast._vectors[0].S, ref._vectors[0].S, equal_nan=True)
    assert close(states(fast), states(ref))


def test_grids_without_a_scalar_form_keep_the_numpy_path(paths):
    for text in (grid_program("a_n + b", "b_w", wrap=""), grid_program("fmod(a_n, 2)", "b"),
                 grid_program("smoothstep(0, 1, a_n)", "b"), grid_program("a", "if(a_n > 1, b, 0)")):
        model = parse_cell(text, "g.cell")
        fast, ref = paths(model, 4.5, True), paths(model, 4.5, False)
        assert fast._vectors and fast._vectors[0]._kernel is None
        assert np.array_equal(fast._vectors[0].S, ref._vectors[0].S)


def test_the_last_derivative_is_not_reused_after_an_update(paths):
    """A world whose cells update at every tick: each segment after an update evaluates f(t0, y0) again."""
    text = """
system top() { } A(1);
module A(real x) {
    real y = 0;
  rules:
    : TRUE : rate x = -0.1 * x + y;
    : TRUE : y = y + 0.25;
}
"""
    model = parse_cell(text, "u.cell")
    fast, ref = paths(model, 8.5, True), paths(model, 8.5, False)
    assert states(fast) == states(ref)
