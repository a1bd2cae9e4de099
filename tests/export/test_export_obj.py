"""OBJ export, read back by a small reader written here from the format's definition (not the writer's code)."""

import math

import numpy as np

from lsys_studio.develop.engines import derive
from lsys_studio.export.obj import write_obj
from lsys_studio.interpret.turtle import Turtle


def read_obj(path):
    """Vertices (with optional r g b), line elements, faces and object names of an OBJ file."""
    verts, colours, lines, faces, objects = [], [], [], [], []
    for raw in path.read_text().splitlines():
        parts = raw.split()
        if not parts or parts[0].startswith("#"):
            continue
        kind, rest = parts[0], parts[1:]
        if kind == "v":
            verts.append([float(x) for x in rest[:3]])
            colours.append([float(x) for x in rest[3:6]] if len(rest) >= 6 else None)
        elif kind == "l":
            lines.append([int(x) for x in rest])
        elif kind == "f":
            faces.append([int(x.split("/")[0]) for x in rest])
        elif kind == "o":
            objects.append(rest[0])
        else:
            raise AssertionError(f"unexpected OBJ statement {raw!r}")
    return np.array(verts), colours, lines, faces, objects


def test_every_shape_has_the_vertex_count_its_tessellation_gives(make_word, tmp_path):
    word = make_word("F", "F", "!", "F", ("sphere", (0.5,)), "box", ("color", (1, 0, 0)), "disc", "torus", "cone")
    g = Turtle().interpret(word)
    counts = write_obj(g, tmp_path / "shapes.obj")
    verts, colours, lines, faces, objects = read_obj(tmp_path / "shapes.obj")
    # default level of detail 0.5: 18 sides. Lines 2 x 2; tube 2 x 18; sphere 2 poles + 8 rings of 18;
    # box 8; disc with no hole 1 + 18; torus 18 x 9; cone 18 + apex + base centre
    expected = 4 + 36 + (2 + 8 * 18) + 8 + 19 + 18 * 9 + 20
    assert len(verts) == expected == counts.vertices
    assert objects == ["lines", "cylinders", "primitives"]
    assert lines == [[1, 2], [3, 4]]
    np.testing.assert_allclose(verts[:4], [[0, 0, 0], [0, 1, 0], [0, 1, 0], [0, 2, 0]], atol=1e-12)
    assert all(1 <= i <= len(verts) for f in faces for i in f)
    assert len(faces) == counts.faces == 18 + (36 + 7 * 18) + 6 + 18 + 162 + 36
    sphere = verts[40:40 + 146]  # after the lines and the tube, centred where the turtle stands
    np.testing.assert_allclose(np.linalg.norm(sphere - [0, 3, 0], axis=1), 0.5, atol=1e-6)
    box = verts[186:194]
    np.testing.assert_allclose(sorted(map(tuple, np.round(box - [0, 3, 0], 6))),
                               sorted((x, y, z) for x in (-.5, .5) for y in (-.5, .5) for z in (-.5, .5)))
    assert colours[194] == [1.0, 0.0, 0.0] and colours[0] == [1.0, 1.0, 1.0]


def test_level_of_detail_changes_the_number_of_sides(make_word, tmp_path):
    for lod, sides in ((0.0, 4), (1.0, 32)):
        g = Turtle().interpret(make_word(("*", (lod,)), "!", "F"))
        write_obj(g, tmp_path / "tube.obj")
        verts, _c, _l, faces, _o = read_obj(tmp_path / "tube.obj")
        assert len(verts) == 2 * sides and len(faces) == sides
        radius = np.hypot(verts[:, 0], verts[:, 2])
        np.testing.assert_allclose(radius, 0.1, atol=1e-7)
        assert math.isclose(verts[:, 1].max(), 1.0)


def test_the_5_1_tree_exports_two_vertices_per_segment(grammars, tmp_path):
    import lsys_studio

    model = lsys_studio.load(grammars / "turtle_5_1_tree.lsys")
    g = Turtle.for_model(model).interpret(derive(model, 3))
    write_obj(g, tmp_path / "tree.obj")
    verts, _c, lines, faces, _o = read_obj(tmp_path / "tree.obj")
    assert len(verts) == 2 * 512 and len(lines) == 512 and not faces
    lo, hi = g.bounds()
    np.testing.assert_allclose(verts.min(axis=0), lo, atol=1e-6)
    np.testing.assert_allclose(verts.max(axis=0), hi, atol=1e-6)
