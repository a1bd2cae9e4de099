"""Issue 21: a cell world's scene (interpret/cell_scene): grids coloured by their geom in one numpy
evaluation (the same colours as reading each cell), spatial cells as points at their positions, and
systems inside systems laid out as nested squares."""

from __future__ import annotations

import numpy as np

from lsys_studio.develop.cells import CellWorld
from lsys_studio.interpret.cell_grid import grid_colours
from lsys_studio.interpret.cell_scene import cell_scene, cell_scene_track
from lsys_studio.lang.cell_parser import parse_cell


def world(text: str) -> CellWorld:
    return CellWorld(parse_cell(text, "scene.cell"))


GRID = """set timestep = 1;
system g(integer w, integer h) { pool grid(w, h) vonneumann wrap;
    module C(real a) { a = random(0, 1);
      rules: (C(n))(C(w) me C(e))(C(s)) : TRUE : rate a = 0.1 * (n + w + e + s - 4 * a);
      geom: hsv(360 * a, 1, 0.5 + a / 2); }
} C();
system top() { } g(6, 4) g(3, 3);"""


def test_a_grid_run_as_arrays_is_coloured_as_its_cells_are_read_one_by_one():
    w = world(GRID)
    w.develop(3.5)
    scene = cell_scene(w, w.now)  # grid_colours reads the world at its last update
    assert [g.rgb.shape for g in scene.grids] == [(4, 6, 3), (3, 3, 3)]
    pools = [c.sub for c in w.systems() if hasattr(c.sub, "width")]
    assert all(p.vector is not None for p in pools)  # the array path was taken
    truth = grid_colours(w, "g")  # the first grid, read cell by cell
    assert np.abs(scene.grids[0].rgb / 255 - truth).max() <= 0.5 / 255 + 1e-9
    assert scene.grids[0].rgb.std() > 10


def test_systems_of_a_list_pool_lie_side_by_side_each_grid_filling_its_square():
    scene = cell_scene(world(GRID), 0.0)
    a, b = scene.grids
    assert a.cell == b.cell  # squares in proportion to their natural sizes (6 and 3 cells wide)
    assert a.corner[0] + 6 * a.cell < b.corner[0]  # b to the right of a, with a gap
    assert a.corner[1] == b.corner[1] and a.depth == b.depth == 2


def test_spatial_cells_are_points_at_their_positions_with_their_colours():
    text = """system p { pool spatial(1.5);
        module P(vector position) { geom: hsv(0, 1, 1); }
    } P(vec(0, 0, 0)) P(vec(1, 0, 0)) P(vec(-1, 2, 0));"""
    scene = cell_scene(world(text), 1.0)
    pts = scene.points.positions
    assert len(pts) == 3 and scene.drawn()
    d = pts - pts[0]
    assert np.allclose(d[1] / np.linalg.norm(d[1]), [1, 0, 0]) and d[2][1] > 0 > d[2][0]
    assert np.allclose(scene.points.colours, [[1, 0, 0, 1]] * 3)


def test_a_track_samples_a_pooled_world_once_per_timestep_up_to_its_limit():
    track = cell_scene_track(parse_cell(GRID, "scene.cell"), 10.0)
    assert len(track.frames) == 11 and not track.empty
    assert track.at(4.2) is track.frames[4][1]
