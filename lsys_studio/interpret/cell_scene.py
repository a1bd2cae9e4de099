"""What a cell world looks like at a time (thesis 9.2.3, 9.2.4): pools drawn as what they are.

A grid pool is a coloured grid (one square per cell, coloured by its geom's last ``hsv`` or ``rgb``), a
spatial pool is points at the cells' positions, and the cells' turtle commands draw as they do for an
L-system. The hierarchy (systems inside systems) is laid out as nested squares, the way the thesis's
figures draw it (Figures 9-2, 9-5): every system owns a square; its grid fills the square, a system
sitting in a grid site owns that site's square, the systems of a list pool lie side by side in a row
and a spatial pool's cells sit at their positions inside it. World coordinates: x to the right, y up
(grid rows, which grow downwards, go to -y), nested layers a little in front (+z).

A grid that runs as arrays (``develop/cells/vector``) is coloured in one numpy evaluation of its geom;
any other pool is read cell by cell.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lsys_studio.develop.cells.pools import GridPool, ListPool, SpatialPool
from lsys_studio.geometry.arrays import Geometry
from lsys_studio.interpret.cell_geom import cell_word, turtle_commands
from lsys_studio.interpret.select import development_for
from lsys_studio.interpret.turtle import Turtle, TurtleSettings
from lsys_studio.interpret.turtle_math import hsv_to_rgb

__all__ = ["GridLayer", "PointLayer", "CellScene", "SceneTrack", "cell_scene", "cell_scene_track",
           "MAX_SCENE_FRAMES", "PLAIN_SCENE_FRAMES", "has_pools"]

#: Scenes sampled over a piece whose cells only draw turtle geometry.
PLAIN_SCENE_FRAMES = 32
#: At most this many scenes are sampled over a piece for the live view (a 128 x 128 grid is 48 KiB each).
MAX_SCENE_FRAMES = 240
_LAYER_Z = 0.02  # nested layers stand this fraction of their parent's square in front of it
_COLOURS = ("hsv", "rgb")


@dataclass(frozen=True)
class GridLayer:
    """One grid pool: ``rgb`` (height x width x 3, uint8), the top-left corner of site (0, 0) in world
    coordinates and the side of one cell; row r is drawn at y = corner.y - r * cell."""

    system: str
    rgb: np.ndarray
    corner: tuple[float, float, float]
    cell: float
    depth: int


@dataclass(frozen=True)
class PointLayer:
    """Cells of spatial pools (and of nothing else drawable): positions (n, 3), colours (n, 4) 0..1."""

    positions: np.ndarray
    colours: np.ndarray


@dataclass(frozen=True)
class CellScene:
    """Everything the view draws at one time: turtle geometry, grids and points."""

    time: float
    geometry: Geometry | None = None
    grids: tuple[GridLayer, ...] = ()
    points: PointLayer | None = None
    extent: tuple[np.ndarray, np.ndarray] | None = field(default=None, compare=False)

    def drawn(self) -> bool:
        g = self.geometry
        turtle = g is not None and bool(len(g.lines) + len(g.cylinders) + len(g.primitives))
        return turtle or bool(self.grids) or (self.points is not None and len(self.points.positions) > 0)


@dataclass(frozen=True)
class SceneTrack:
    """Scenes over time: ``(start_beats, CellScene)`` in order (the same ``at``/``empty`` as a turtle
    GeometryTrack, so the view and the frames command read either)."""

    frames: tuple[tuple[float, CellScene], ...] = ()

    def at(self, beats: float) -> CellScene | None:
        starts = [s for s, _ in self.frames]
        if not starts:
            return None
        k = int(np.searchsorted(starts, beats + 1e-9, side="right")) - 1
        return self.frames[max(k, 0)][1]

    @property
    def empty(self) -> bool:
        return not any(scene.drawn() for _s, scene in self.frames)


def has_pools(world) -> bool:
    """Whether any living system of the world has a grid or spatial pool (drawn as cells)."""
    return any(isinstance(c.sub, GridPool | SpatialPool) for c in world.systems())


def _colour(cmds) -> tuple[float, float, float] | None:
    """The RGB 0..1 of the last colour command in a cell's commands."""
    out = None
    for name, args in cmds:
        if args is None or len(args) < 3:
            continue
        if name == "hsv":
            r, g, b = hsv_to_rgb(np.array([args[0]]), np.array([args[1]]), np.array([args[2]]))
            out = (float(r[0]), float(g[0]), float(b[0]))
        elif name == "rgb":
            out = tuple(float(x) for x in np.clip(args[:3], 0.0, 1.0))
    return out


def _grid_rgb(world, pool: GridPool, t: float, per_cell: dict) -> np.ndarray:
    """The grid's colours (h x w x 3, 0..1): one numpy evaluation when it runs as arrays."""
    h, w = pool.height, pool.width
    vec = pool.vector
    if vec is not None:
        geom = [g.name for g in vec.master.defn.geom if g.name in _COLOURS]
        last = geom[-1] if geom else None
        args = vec.geom_arrays(last, t, world.timestep) if last else None
        if args is not None and len(args) >= 3:
            a = [np.broadcast_to(x, (h, w)) for x in args[:3]]
            if last == "hsv":
                r, g, b = hsv_to_rgb(*a)
                return np.stack([r, g, b], axis=-1)
            return np.clip(np.stack(a, axis=-1), 0.0, 1.0)
        if last is None:
            return np.full((h, w, 3), 0.5)  # cells without a colour: grey squares
        # a geom without an array form: read the cells one by one
        vec.sync()
        rgb = np.full((h * w, 3), 0.5)
        with world.observe(t):
            for k, c in enumerate(pool.sites):
                if c is None:
                    continue
                cmds = []
                for name, fn, _line, _col in c.master.geom:
                    if name in _COLOURS and fn is not None:
                        cmds.append((name, tuple(float(x) for x in fn(c.s, t - c.birth, t, world.timestep, c.E,
                                                                        (), None, c.K))))
                col = _colour(cmds)
                if col is not None:
                    rgb[k] = col
        return rgb.reshape(h, w, 3)
    rgb = np.zeros((h * w, 3))
    for k, c in enumerate(pool.sites):
        if c is None:
            continue
        col = per_cell.get(id(c))
        rgb[k] = col if col is not None else (0.5, 0.5, 0.5)
    return rgb.reshape(h, w, 3)


def cell_scene(world, t: float, turtle=None) -> CellScene:
    """The scene at ``t`` (the world develops up to it): pools laid out as nested squares, grids
    coloured, spatial cells as points, turtle commands drawn by ``turtle`` (the program's by default)."""
    cmds = turtle_commands(world, t, arrays=False)  # grids run as arrays are read below, as arrays
    per_cell_cmds: dict[int, list] = {}
    for cell, name, args in cmds:
        per_cell_cmds.setdefault(id(cell), []).append((name, args))
    per_cell = {k: _colour(v) for k, v in per_cell_cmds.items()}
    geometry = None
    if cmds:
        word, ids = cell_word(world, t, cmds=cmds)
        if turtle is None:
            turtle = Turtle(TurtleSettings.from_program(world.program.settings_dict))
        geometry = turtle.interpret(word, ids=ids)
    grids: list[GridLayer] = []
    points, colours = [], []
    root = world.root
    # (cell, corner of its square (top-left), side, depth)
    stack = [(root, np.array([0.0, _natural(root), 0.0]), float(_natural(root)), 0)]
    with world.observe(t):
        while stack:
            c, corner, side, depth = stack.pop()
            sub = c.sub
            if sub is None:
                continue
            z = corner[2] + _LAYER_Z * side
            if isinstance(sub, GridPool):
                n = max(sub.width, sub.height)
                cs = side / n
                rgb = _grid_rgb(world, sub, t, per_cell)
                grids.append(GridLayer(c.name, np.rint(np.clip(rgb, 0, 1) * 255).astype(np.uint8),
                                       (float(corner[0]), float(corner[1]), float(z)), cs, depth))
                for k, child in enumerate(() if sub.vector is not None else sub.sites):  # arrays: no systems
                    if child is not None and child.sub is not None:
                        y, x = divmod(k, sub.width)
                        stack.append((child, np.array([corner[0] + x * cs, corner[1] - y * cs, z]), cs, depth + 1))
            elif isinstance(sub, SpatialPool):
                for child in sub:
                    p = np.asarray(SpatialPool.position(child), float)
                    at = np.array([corner[0] + side / 2, corner[1] - side / 2, z]) + p * side / _natural(c)
                    points.append(at)
                    col = per_cell.get(id(child))
                    colours.append((*(col if col is not None else (1.0, 1.0, 1.0)), 1.0))
                    if child.sub is not None:
                        stack.append((child, at + np.array([-side / 8, side / 8, 0.0]), side / 4, depth + 1))
            elif isinstance(sub, ListPool):
                children = [ch for ch in sub if ch.sub is not None]
                total = sum(_natural(ch) for ch in children) * 1.1 or 1.0
                scale = side / total
                x = corner[0]
                for ch in children:
                    s = _natural(ch) * scale
                    stack.append((ch, np.array([x, corner[1], z]), s, depth + 1))
                    x += s * 1.1
    pts = PointLayer(np.array(points, float).reshape(-1, 3), np.array(colours, float).reshape(-1, 4)) \
        if points else None
    return CellScene(float(t), geometry, tuple(reversed(grids)), pts)


def _natural(cell) -> float:
    """The side a system's square has when nothing shrinks it: its grid's larger dimension, its list
    pool's systems side by side, 1 for anything else."""
    sub = cell.sub
    if isinstance(sub, GridPool):
        return float(max(sub.width, sub.height))
    if isinstance(sub, ListPool):
        kids = [_natural(ch) for ch in sub if ch.sub is not None]
        return sum(kids) * 1.1 if kids else 1.0
    if isinstance(sub, SpatialPool):
        return max(1.0, 2.0 * max((float(np.max(np.abs(SpatialPool.position(ch)))) for ch in sub), default=0.5))
    return 1.0


def cell_scene_track(model, end_beats: float, frames: int | None = None, open_beats: float = 0.0,
                     **options) -> SceneTrack:
    """Scenes of a cell program sampled evenly over ``[0, end_beats]`` (``open_beats`` at least when the
    world grows for ever: its music may be silent while its grid develops) (at most one per timestep and
    :data:`MAX_SCENE_FRAMES`; :data:`PLAIN_SCENE_FRAMES` when no system has a grid or spatial pool), from a world developed with ``options`` (seed, beats ...)."""
    world = development_for(model, **options)
    length = world.end_beats  # the program's own length (a silent piece's performance ends at 0)
    end = max(float(end_beats), 1.0, open_beats if length is None else float(length))
    if frames is None:
        world.develop(0.0)
        frames = int(min(MAX_SCENE_FRAMES, max(2, end / max(world.timestep, 1e-9) + 1))) if has_pools(world) \
            else PLAIN_SCENE_FRAMES
    out = []
    for k in range(frames):
        t = end * k / max(frames - 1, 1)
        out.append((t, cell_scene(world, t)))
    return SceneTrack(tuple(out))
