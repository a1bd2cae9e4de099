"""What a turtle draws, as numpy arrays a view can hand to the GPU without Python loops.

Lines and cylinders come from ``F``; primitives (sphere, box, torus, cone, disc) from their commands;
the path holds every move (``F`` and ``f``) in the order the turtle made them, for sonification.
Each row records the word position of the module that made it (``module``), so a view can pick and
highlight. Positions are world coordinates; frames are 3x3 with columns H, L, U.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from lsys_studio.geometry.meshes import PRIMITIVE_KINDS, primitive_extent

__all__ = ["Lines", "Cylinders", "Primitives", "TurtlePath", "Geometry", "PRIMITIVE_KINDS"]

#: Primitive kind codes, as in :data:`lsys_studio.geometry.turtle_commands.PRIMITIVES`.


class _Rows:
    """Equal-length arrays; ``len`` is the row count."""

    def __len__(self) -> int:
        return len(getattr(self, fields(self)[0].name))

    def take(self, rows):
        return type(self)(*(None if (v := getattr(self, f.name)) is None else v[rows] for f in fields(self)))


@dataclass(frozen=True, eq=False)
class Lines(_Rows):
    """Segments drawn with width 0: ``start``/``end`` (n, 3), ``color`` RGBA float32 (n, 4)."""

    start: np.ndarray
    end: np.ndarray
    color: np.ndarray
    module: np.ndarray

    def vertices(self) -> np.ndarray:
        """(2n, 3) interleaved start/end points, the layout of a GL line list."""
        out = np.empty((2 * len(self), 3))
        out[0::2], out[1::2] = self.start, self.end
        return out


@dataclass(frozen=True, eq=False)
class Cylinders(_Rows):
    """Segments drawn with a radius: axis ``start``->``end``, ``radius`` (n,), turtle ``frame`` (n, 3, 3)."""

    start: np.ndarray
    end: np.ndarray
    radius: np.ndarray
    frame: np.ndarray
    color: np.ndarray
    lod: np.ndarray
    module: np.ndarray

    def matrices(self) -> np.ndarray:
        """(n, 4, 4) instance transforms of the unit cylinder (radius 1, axis x from 0 to 1)."""
        m = np.zeros((len(self), 4, 4))
        length = np.linalg.norm(self.end - self.start, axis=1)
        m[:, :3, 0] = self.frame[:, :, 0] * length[:, None]
        m[:, :3, 1] = self.frame[:, :, 1] * self.radius[:, None]
        m[:, :3, 2] = self.frame[:, :, 2] * self.radius[:, None]
        m[:, :3, 3] = self.start
        m[:, 3, 3] = 1.0
        return m


@dataclass(frozen=True, eq=False)
class Primitives(_Rows):
    """Instanced primitives: ``kind`` (index into PRIMITIVE_KINDS), ``matrix`` (n, 4, 4) = turtle pose
    times the transformation T, ``size`` (n, 3) the command's parameters (see the turtle table)."""

    kind: np.ndarray
    matrix: np.ndarray
    size: np.ndarray
    color: np.ndarray
    lod: np.ndarray
    module: np.ndarray


@dataclass(frozen=True, eq=False)
class TurtlePath(_Rows):
    """Every move (F and f) in word order, with the turtle's ``heading`` and ``up`` vectors and bracket
    ``depth``. With links (see the turtle's ``interpret``): ``parent`` is the row of the previous move on
    the same branch path (-1 for none) and ``branched`` whether a '[' lies between the two."""

    start: np.ndarray
    end: np.ndarray
    drawn: np.ndarray
    heading: np.ndarray
    up: np.ndarray
    module: np.ndarray
    depth: np.ndarray
    parent: np.ndarray | None = None
    branched: np.ndarray | None = None


_SHAPES = {"start": (3,), "end": (3,), "color": (4,), "frame": (3, 3), "matrix": (4, 4), "size": (3,),
           "heading": (3,), "up": (3,)}
_DTYPES = {"color": np.float32, "module": np.int64, "parent": np.int64, "depth": np.int64, "drawn": bool,
           "branched": bool, "kind": np.uint8}


def _empty(cls):
    return cls(*(np.zeros((0, *_SHAPES.get(f.name, ())), _DTYPES.get(f.name, np.float64)) for f in fields(cls)))


@dataclass(frozen=True, eq=False)
class Geometry:
    """The turtle's output for one word; ``settings`` are the turtle settings that made it."""

    lines: Lines
    cylinders: Cylinders
    primitives: Primitives
    path: TurtlePath
    settings: object = None

    @classmethod
    def empty(cls, settings=None) -> Geometry:
        return cls(_empty(Lines), _empty(Cylinders), _empty(Primitives), _empty(TurtlePath), settings)

    @property
    def segment_count(self) -> int:
        """Segments drawn by F: lines plus cylinders."""
        return len(self.lines) + len(self.cylinders)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) corners of the box around everything drawn (cylinder and primitive extents
        included); two zero vectors when nothing is drawn."""
        lows, highs = [], []
        for pts in (self.lines.start, self.lines.end):
            if len(pts):
                lows.append(pts.min(axis=0))
                highs.append(pts.max(axis=0))
        c = self.cylinders
        if len(c):
            h = c.frame[:, :, 0]
            ext = c.radius[:, None] * np.sqrt(np.clip(1.0 - h * h, 0.0, None))
            for pts in (c.start, c.end):
                lows.append((pts - ext).min(axis=0))
                highs.append((pts + ext).max(axis=0))
        p = self.primitives
        if len(p):
            lo, hi = primitive_extent(p)
            lows.append(lo)
            highs.append(hi)
        if not lows:
            return np.zeros(3), np.zeros(3)
        return np.min(lows, axis=0), np.max(highs, axis=0)
