"""Polygon meshes of the instanced shapes, in the turtle's local frame (x = H, y = L, z = U).

The level of detail (0..1, the turtle's ``*``) sets how many sides a round shape has:
``sides(lod) = 4 + round(28 * lod)`` (4 at 0, 18 at the default 0.5, 32 at 1). Face arrays list
vertex indices counter-clockwise seen from outside; each array holds faces of one size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Mesh", "sides", "cylinder_mesh", "primitive_mesh", "primitive_extent", "PRIMITIVE_KINDS"]

#: The instanced shapes, in the order of ``Primitives.kind`` codes.
PRIMITIVE_KINDS = ("sphere", "box", "torus", "cone", "disc")


@dataclass(frozen=True, eq=False)
class Mesh:
    vertices: np.ndarray  # (v, 3)
    faces: tuple[np.ndarray, ...]  # each (f, k): triangles, quads


def sides(lod: float) -> int:
    """Sides of round shapes at a level of detail."""
    return 4 + int(round(28 * min(max(float(lod), 0.0), 1.0)))


def _ring(k: int) -> tuple[np.ndarray, np.ndarray]:
    a = 2 * np.pi * np.arange(k) / k
    return np.cos(a), np.sin(a)


def _band(k: int, first_a: int, first_b: int) -> np.ndarray:
    """Quads joining ring a (k vertices from first_a) to ring b."""
    j = np.arange(k)
    jn = (j + 1) % k
    return np.stack([first_a + j, first_a + jn, first_b + jn, first_b + j], axis=1)


def _fan(k: int, centre: int, first: int, reverse: bool = False) -> np.ndarray:
    j = np.arange(k)
    jn = (j + 1) % k
    tri = np.stack([np.full(k, centre), first + j, first + jn], axis=1)
    return tri[:, ::-1] if reverse else tri


def cylinder_mesh(k: int) -> Mesh:
    """Open unit tube: radius 1 around the x axis from x = 0 to 1; 2k vertices, k quads."""
    c, s = _ring(k)
    v = np.concatenate([np.stack([np.zeros(k), c, s], 1), np.stack([np.ones(k), c, s], 1)])
    return Mesh(v, (_band(k, 0, k),))


def _sphere(r: float, k: int) -> Mesh:
    rings = max(2, k // 2)
    c, s = _ring(k)
    verts = [np.array([[r, 0.0, 0.0]])]
    for i in range(1, rings):
        phi = np.pi * i / rings
        verts.append(np.stack([np.full(k, r * np.cos(phi)), r * np.sin(phi) * c, r * np.sin(phi) * s], 1))
    verts.append(np.array([[-r, 0.0, 0.0]]))
    v = np.concatenate(verts)
    last = len(v) - 1
    quads = [_band(k, 1 + (i - 1) * k, 1 + i * k) for i in range(1, rings - 1)]
    tris = np.concatenate([_fan(k, 0, 1, reverse=True), _fan(k, last, 1 + (rings - 2) * k)])
    return Mesh(v, (tris, *([np.concatenate(quads)] if quads else [])))


def _box(h: float, w: float, d: float) -> Mesh:
    corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    quads = np.array([[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]])
    return Mesh(corners * np.array([h, w, d]), (quads,))


def _cone(r: float, h: float, k: int) -> Mesh:
    c, s = _ring(k)
    v = np.concatenate([np.stack([np.zeros(k), r * c, r * s], 1), [[h, 0.0, 0.0], [0.0, 0.0, 0.0]]])
    return Mesh(v, (np.concatenate([_fan(k, k, 0), _fan(k, k + 1, 0, reverse=True)]),))


def _torus(i: float, o: float, k: int) -> Mesh:
    m = max(3, k // 2)
    a = 2 * np.pi * np.arange(k) / k
    b = 2 * np.pi * np.arange(m) / m
    aa, bb = np.meshgrid(a, b, indexing="ij")
    rad = o + i * np.cos(bb)
    v = np.stack([i * np.sin(bb), rad * np.cos(aa), rad * np.sin(aa)], -1).reshape(-1, 3)
    ja, jb = np.meshgrid(np.arange(k), np.arange(m), indexing="ij")
    na, nb = (ja + 1) % k, (jb + 1) % m
    quads = np.stack([ja * m + jb, ja * m + nb, na * m + nb, na * m + jb], -1).reshape(-1, 4)
    return Mesh(v, (quads,))


def _disc(i: float, o: float, k: int) -> Mesh:
    c, s = _ring(k)
    outer = np.stack([np.zeros(k), o * c, o * s], 1)
    if i <= 0:
        return Mesh(np.concatenate([[[0.0, 0.0, 0.0]], outer]), (_fan(k, 0, 1),))
    inner = np.stack([np.zeros(k), i * c, i * s], 1)
    return Mesh(np.concatenate([inner, outer]), (_band(k, 0, k),))


def primitive_mesh(kind: str, size, lod: float) -> Mesh:
    """The mesh of one primitive with the command's parameters ``size`` (see the turtle table)."""
    k = sides(lod)
    a, b, c = (float(x) for x in size)
    if kind == "sphere":
        return _sphere(a, k)
    if kind == "box":
        return _box(a, b, c)
    if kind == "torus":
        return _torus(a, b, k)
    if kind == "cone":
        return _cone(a, b, k)
    if kind == "disc":
        return _disc(a, b, k)
    raise ValueError(f"unknown primitive {kind!r}")


def primitive_extent(prims) -> tuple[np.ndarray, np.ndarray]:
    """World-space bounding corners of primitives (their local boxes transformed; vectorised)."""
    s = prims.size
    lo = np.zeros((len(s), 3))
    hi = np.zeros((len(s), 3))
    kinds = np.asarray(PRIMITIVE_KINDS)[prims.kind]
    r = np.abs(s[:, 0])
    sel = kinds == "sphere"
    lo[sel], hi[sel] = -r[sel, None], r[sel, None]
    sel = kinds == "box"
    hi[sel] = np.abs(s[sel]) / 2
    lo[sel] = -hi[sel]
    sel = kinds == "torus"
    ring = np.abs(s[sel, 0]) + np.abs(s[sel, 1])
    hi[sel] = np.column_stack([np.abs(s[sel, 0]), ring, ring])
    lo[sel] = -hi[sel]
    sel = kinds == "cone"
    lo[sel] = np.column_stack([np.minimum(s[sel, 1], 0), -r[sel], -r[sel]])
    hi[sel] = np.column_stack([np.maximum(s[sel, 1], 0), r[sel], r[sel]])
    sel = kinds == "disc"
    o = np.maximum(np.abs(s[sel, 0]), np.abs(s[sel, 1]))
    hi[sel] = np.column_stack([np.zeros(len(o)), o, o])
    lo[sel] = -hi[sel]
    corners = np.stack([np.stack([np.where(m & 1, hi[:, 0], lo[:, 0]), np.where(m & 2, hi[:, 1], lo[:, 1]),
                                  np.where(m & 4, hi[:, 2], lo[:, 2])], 1) for m in range(8)], 1)
    world = np.einsum("nij,nkj->nki", prims.matrix[:, :3, :3], corners) + prims.matrix[:, None, :3, 3]
    return world.reshape(-1, 3).min(axis=0), world.reshape(-1, 3).max(axis=0)
