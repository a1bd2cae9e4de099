"""Issue 21: a cell world's scene (interpret/cell_scene): grids coloured by their geom in one numpy
evaluation (the same colours as reading each cell), spatial cells as points at their positions, and
systems inside systems laid out as nested squares."""

from __future__ import annotations

import numpy as np
from support.paths import REPO

from lsys_studio.develop.cells import CellWorld
from lsys_studio.interpret.cell_grid import grid_colours
from lsys_studio.interpret.cell_scene import cell_scene, cell_scene_track
from lsys_studio.interpret.select import development_for
from lsys_studio.lang.cell_parser import parse_cell
from lsys_studio.lang.loader import load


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


def test_spatial_cells_are_glyphs_sized_and_coloured_by_their_geom():
    text = """system p { pool spatial(1.5);
        module P(vector position, real r) { geom: hsv(120, 1, 1) sphere(r); }
        module B(vector position) { geom: color(1, 0, 0) alpha(0.5) S(2) box(0.3); }
    } P(vec(0, 0, 0), 0.1) P(vec(1, 0, 0), 0.4) B(vec(-1, 1, 0));"""
    scene = cell_scene(world(text), 1.0)
    pts = scene.points
    assert pts.symbols == ("disc", "disc", "square")
    unit = np.linalg.norm(pts.positions[1] - pts.positions[0])  # one unit of the pool in the view
    assert np.allclose(pts.sizes / unit, [0.2, 0.8, 0.6])  # sphere diameters, the box's side times S(2)
    assert np.allclose(pts.colours, [[0, 1, 0, 1], [0, 1, 0, 1], [1, 0, 0, 0.5]])
    assert scene.geometry is None  # drawn as glyphs, not again by the turtle at the word's own position
    assert scene.flat()


def _inside(inner, outer, eps=1e-9) -> bool:
    a, b = inner.rect(), outer.rect()
    return a[0] >= b[0] - eps and a[1] >= b[1] - eps and a[2] <= b[2] + eps and a[3] <= b[3] + eps


def _overlap(a, b, eps=1e-9) -> bool:
    ra, rb = a.rect(), b.rect()
    return ra[0] < rb[2] - eps and rb[0] < ra[2] - eps and ra[1] < rb[3] - eps and rb[1] < ra[3] - eps


def _check_layout(scene) -> int:
    """Every region inside its parent's, siblings apart; the number of regions with a parent."""
    regions = scene.regions
    for k, r in enumerate(regions):
        if r.parent < 0:
            assert k == 0 and r.depth == 0
            continue
        parent = regions[r.parent]
        assert parent.depth == r.depth - 1
        assert _inside(r, parent), (r, parent)
        for other in regions[k + 1:]:
            if other.parent == r.parent:
                assert not _overlap(r, other), (r, other)
    return sum(r.parent >= 0 for r in regions)


HIERARCHY = """system leaf { module c { } } c c;
system branch { pool spatial(1); module q(vector position) { } } q(vec(0, 0, 0)) leaf leaf q(vec(2, 1, 0));
system place { } leaf branch leaf;
system top() { pool grid(2, 2); } place leaf branch place;"""


def test_systems_inside_systems_lie_inside_their_parents_and_apart_from_their_siblings():
    scene = cell_scene(world(HIERARCHY), 0.5)
    assert _check_layout(scene) >= 10
    depths = {r.depth for r in scene.regions}
    assert depths == {0, 1, 2, 3, 4}, depths  # root, top (grid), its sites' systems, theirs, the leaves in branch
    assert {r.pool for r in scene.regions} == {"list", "grid", "spatial"}
    outlined = scene.outlines()
    assert outlined and all(r.pool != "grid" for r in outlined) and scene.flat()


def test_the_sonatas_sections_are_nested_regions():
    dev = development_for(load(REPO / "grammars" / "cell_sonata.cell"))
    for t in (1.0, 30.0, 60.0):
        scene = cell_scene(dev, t)
        _check_layout(scene)
        assert scene.drawn() and scene.flat()
    names = [r.system for r in scene.regions]
    assert names[:2] == ["root", "sonata"] and "sonata::recapitulation" in names
    assert all(r.outlined for r in scene.regions[1:])


def test_the_swarm_example_draws_glyphs_of_changing_sizes():
    dev = development_for(load(REPO / "grammars" / "cell_spatial_swarm.cell"))
    first = cell_scene(dev, 0.0).points
    later = cell_scene(dev, 40.0).points
    assert set(later.symbols) == {"disc", "square"} and len(later.positions) == 28
    assert len(set(np.round(first.sizes, 6))) == 2  # all cold: one size per kind
    assert len(set(np.round(later.sizes, 6))) > 6  # warmed and cooled by their neighbours
