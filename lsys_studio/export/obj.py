"""Wavefront OBJ export of turtle geometry, for other 3D programs.

Lines become ``l`` elements (two vertices each), cylinders open tubes and primitives closed meshes
tessellated at their level of detail (:mod:`.meshes`). Each vertex carries its colour as the common
``v x y z r g b`` extension (read by MeshLab, Blender and trimesh; other readers ignore it).
Objects are grouped as ``o lines``, ``o cylinders`` and ``o primitives``.
"""

from __future__ import annotations

import io
import os
from typing import NamedTuple

import numpy as np

from lsys_studio.export.atomic import atomic_write
from lsys_studio.geometry.arrays import PRIMITIVE_KINDS, Geometry
from lsys_studio.geometry.meshes import cylinder_mesh, primitive_mesh, sides

__all__ = ["ObjCounts", "write_obj", "obj_text"]


class ObjCounts(NamedTuple):
    vertices: int
    faces: int
    lines: int


class _Writer:
    def __init__(self) -> None:
        self.out = io.StringIO()
        self.nv = self.nf = self.nl = 0

    def vertices(self, v: np.ndarray, rgb: np.ndarray) -> int:
        first = self.nv + 1
        if len(v):
            np.savetxt(self.out, np.column_stack([v, rgb]), fmt="v %.9g %.9g %.9g %.4g %.4g %.4g")
        self.nv += len(v)
        return first

    def faces(self, f: np.ndarray, first: int) -> None:
        if len(f):
            np.savetxt(self.out, f + first, fmt="f" + " %d" * f.shape[1])
        self.nf += len(f)


def obj_text(geometry: Geometry) -> tuple[str, ObjCounts]:
    w = _Writer()
    w.out.write(f"# LSys Studio turtle geometry: {len(geometry.lines)} lines, {len(geometry.cylinders)} "
                f"cylinders, {len(geometry.primitives)} primitives\n")
    ln = geometry.lines
    if len(ln):
        w.out.write("o lines\n")
        first = w.vertices(ln.vertices(), np.repeat(ln.color[:, :3], 2, axis=0))
        idx = first + np.arange(2 * len(ln)).reshape(-1, 2)
        np.savetxt(w.out, idx, fmt="l %d %d")
        w.nl += len(ln)
    cy = geometry.cylinders
    if len(cy):
        w.out.write("o cylinders\n")
        mats = cy.matrices()
        k_of = np.array([sides(x) for x in cy.lod])
        for k in np.unique(k_of).tolist():
            sel = np.flatnonzero(k_of == k)
            mesh = cylinder_mesh(k)
            m = mats[sel]
            v = np.einsum("nij,vj->nvi", m[:, :3, :3], mesh.vertices) + m[:, None, :3, 3]
            first = w.vertices(v.reshape(-1, 3), np.repeat(cy.color[sel, :3], len(mesh.vertices), axis=0))
            for f in mesh.faces:
                offsets = (np.arange(len(sel)) * len(mesh.vertices))[:, None, None]
                w.faces((f[None] + offsets).reshape(-1, f.shape[1]), first)
    pr = geometry.primitives
    if len(pr):
        w.out.write("o primitives\n")
        for i in range(len(pr)):
            mesh = primitive_mesh(PRIMITIVE_KINDS[pr.kind[i]], pr.size[i], pr.lod[i])
            m = pr.matrix[i]
            v = mesh.vertices @ m[:3, :3].T + m[:3, 3]
            first = w.vertices(v, np.repeat(pr.color[i:i + 1, :3], len(v), axis=0))
            for f in mesh.faces:
                w.faces(f, first)
    return w.out.getvalue(), ObjCounts(w.nv, w.nf, w.nl)


def write_obj(geometry: Geometry, path: str | os.PathLike) -> ObjCounts:
    """Write ``geometry`` as an OBJ file (replaced only once fully written); returns what was written."""
    text, counts = obj_text(geometry)
    with atomic_write(path, "w") as f:
        f.write(text)
    return counts
