"""Cells read by the turtle (thesis 9.2.4): each geom list's turtle commands, evaluated at a time."""

import pytest

from lsys_studio.interpret.cell_geom import cell_geometry, cell_word, turtle_commands


def test_the_oscillator_draws_a_sphere_whose_size_follows_its_state(cells):
    world = cells.world(cells.example("cell_oscillator.cell"))
    sizes = []
    for t in (0.5, 0.7, 1.2, 2.0):
        word, ids = cell_word(world, t)
        assert [m.name for m in word] == ["alpha", "sphere"]
        sizes.append(word[1].params[0])
        assert len(set(ids)) == 1
    assert sizes == pytest.approx([0.6, 0.8, 0.7, 0.3], abs=1e-9)
    geometry = cell_geometry(world, 2.0)
    assert geometry.primitives.size[0][0] == pytest.approx(0.3)


def test_the_legged_figure_draws_limbs_for_every_leg(cells):
    world = cells.world(cells.example("cell_legged_figure.cell"))
    cmds = turtle_commands(world, 1.0)
    legs = [c for c, name, _a in cmds if name == "F" and c.name.endswith("legSegment")]
    assert len(legs) == 12
    assert len(cell_geometry(world, 1.0).lines.start) + len(cell_geometry(world, 1.0).cylinders.start) >= 12


def test_music_commands_are_left_to_the_player(cells):
    world = cells.world(cells.example("cell_scale.cell"))
    assert turtle_commands(world, 0.5) == []
