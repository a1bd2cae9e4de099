"""Smoke test of every turtle example in grammars/: parses, develops, draws, exports OBJ and MIDI."""

import mido
import pytest

import lsys_studio
from lsys_studio.develop.engines import derive
from lsys_studio.export.obj import write_obj
from lsys_studio.interpret.sonify import sonify_performance
from lsys_studio.interpret.turtle import Turtle, check_program

EXAMPLES = ["turtle_5_1_tree.lsys", "turtle_plant_3d.lsys", "hilbert_11_2.lsys"]


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_draws_and_exports(grammars, tmp_path, name):
    from lsys_studio.export.midifile import write_midi

    model = lsys_studio.load(grammars / name)
    assert check_program(model) == [] and not model.warnings
    word = derive(model, int(model.settings_dict["steps"]))
    g = Turtle.for_model(model).interpret(word, links=True)
    assert g.segment_count > 0
    counts = write_obj(g, tmp_path / "out.obj")
    assert counts.vertices > 0
    perf = sonify_performance(g, title=name)
    write_midi(perf, tmp_path / "out.mid")
    assert sum(1 for t in mido.MidiFile(tmp_path / "out.mid").tracks for m in t if m.type == "note_on") == \
        len(perf.notes()) > 0


def test_the_3d_plant_is_three_dimensional_with_stems_leaves_and_flowers(grammars):
    model = lsys_studio.load(grammars / "turtle_plant_3d.lsys")
    g = Turtle.for_model(model).interpret(derive(model, 6))
    lo, hi = g.bounds()
    assert (hi - lo).min() > 1.0  # it has depth as well as width and height
    assert len(g.cylinders) > 100 and len(g.lines) == 0
    kinds = set(g.primitives.kind.tolist())
    assert kinds == {0, 4}  # spheres (flowers) and discs (leaves)
    assert g.cylinders.radius.max() == pytest.approx(0.12) and g.cylinders.radius.min() < 0.03
