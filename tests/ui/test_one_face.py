"""One face per concept: the steps of a model and the piece's title are read in one place, so what the
command line renders, what the studio plays (and draws) and what evolution auditions are the same music.

Before, three answers existed for a program whose ``set steps`` is in an ``lsystem`` block only (render: the
block's, evolution and the 3D view: 1), and a timed program's title kept its underscores in one place."""

from __future__ import annotations

import numpy as np
import pytest

from lsys_studio.cli.render import render_file
from lsys_studio.develop.engines import derive
from lsys_studio.evolve.offspring import RenderOptions, RenderTask, develop_child
from lsys_studio.interpret.turtle import Turtle
from lsys_studio.lang.loader import load

# steps only inside the block; stochastic rules and a seed of its own: every copy must agree on all three
BLOCK_STEPS = """\
seed 5;
axiom: F;
F -> F G : 0.5;
F -> G F + F : 0.5;
G -> F;
lsystem bass {
    set steps = 3;
    axiom: C;
    C -> C E;
}
player lead;
player low: bass, channel 2;
"""
TIMED = "set beats = 6;\naxiom: (C, 0) (E, 0.5);\n(C, 2) -> E C;\n(E, 1) -> G;\n"


def _studio(qtbot, model, **options):
    """What the studio's engine bridge makes of ``model``: (performance, geometry track, development)."""
    from ui.engine_bridge import EngineBridge

    bridge = EngineBridge()
    try:
        with qtbot.waitSignal(bridge.geometryReady, timeout=30_000):
            bridge.set_model(model, **options)
        return bridge.performance, bridge.geometry, bridge.development
    finally:
        bridge.close()


@pytest.mark.parametrize("name,text", [("block_steps.lsys", BLOCK_STEPS), ("timed_piece.lsys", TIMED)])
def test_the_cli_the_studio_and_evolution_play_the_same_piece(qtbot, tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    model = load(path)
    rendered = render_file(path).performance
    studio, _geometry, playing = _studio(qtbot, model)
    child = develop_child(RenderTask(text, "lsys", str(path), str(tmp_path)), RenderOptions(form=False))
    assert child.ok, child.reason
    auditioned = child.performance
    assert rendered.events == studio.events == auditioned.events
    assert rendered.title == studio.title == auditioned.title == name.removesuffix(".lsys").replace("_", " ")
    if not model.is_timed:
        assert model.steps == 3 and playing.steps == 3 and child.steps == 3


def test_the_studio_draws_the_words_it_plays_with_the_seed_it_is_given(qtbot, tmp_path):
    model = load(BLOCK_STEPS.replace("lsystem bass", "lsystem unused").replace("player low: bass, channel 2;\n",
                                                                                ""))
    _performance, geometry, playing = _studio(qtbot, model, seed=11)
    assert playing.seed == 11 and len(geometry.frames) == model.steps + 1
    turtle = Turtle.for_model(model)
    for k, (_start, drawn) in enumerate(geometry.frames):
        expected = turtle.interpret(derive(model, k, seed=11))
        assert np.array_equal(drawn.lines.start, expected.lines.start)
        assert np.array_equal(drawn.lines.end, expected.lines.end)
