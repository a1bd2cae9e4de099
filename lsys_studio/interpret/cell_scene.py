"""What a cell world looks like at a time (thesis 9.2.3, 9.2.4): pools drawn as what they are.

A grid pool is a coloured grid (one square per cell, coloured by its geom's last ``hsv`` or ``rgb``), a
spatial pool is glyphs at the cells' positions (each cell's geom gives its glyph: a ``sphere`` or
``disc`` a disc, a ``box`` a square, a ``cone`` a triangle, a ``torus`` a ring, sized by the primitive's
radius or side and by ``S``, coloured by its colour and ``alpha``), and the other cells' turtle commands
draw as they do for an L-system. The hierarchy (systems inside systems) is laid out as nested squares,
the way the thesis's figures draw it (Figures 9-2, 9-10, 11-10): every system owns a square (a
:class:`Region`); its grid fills the square, a system sitting in a grid site owns that site's square,
the systems of a list pool lie side by side in a row (its plain cells as dots in a strip along the
bottom) and a spatial pool's systems own small squares at their positions. A child's square lies inside
its parent's and siblings' squares do not overlap. World coordinates: x to the right, y up (grid rows,
which grow downwards, go to -y), nested layers a little in front (+z).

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

__all__ = ["GridLayer", "PointLayer", "Region", "CellScene", "SceneTrack", "cell_scene", "cell_scene_track",
           "MAX_SCENE_FRAMES", "PLAIN_SCENE_FRAMES", "has_pools"]

#: Scenes sampled over a piece whose cells only draw turtle geometry.
PLAIN_SCENE_FRAMES = 32
#: At most this many scenes are sampled over a piece for the live view (a 128 x 128 grid is 48 KiB each).
MAX_SCENE_FRAMES = 240
_LAYER_Z = 0.002  # nested layers stand this fraction of their parent's square in front of it (a
# small step: the face-on perspective barely enlarges them)
_COLOURS = ("hsv", "rgb", "color")
_GLYPHS = {"sphere": "disc", "disc": "disc", "box": "square", "cone": "triangle_up", "torus": "ring"}
DOT = 0.2  # a spatial cell whose geom names no primitive: a dot this wide (in its pool's own units)
_STRIP = 0.08  # a list pool's plain cells: dots in a strip this fraction of its square high, along the bottom
_SPATIAL_CHILD = 0.25  # a system in a spatial pool owns a square at most this fraction of its parent's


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
    """Cells drawn as glyphs (spatial pools' cells, list pools' plain cells): positions (n, 3), colours
    (n, 4) 0..1, sizes (n,) in world units (a glyph's width) and symbols (n names: disc, square,
    triangle_up, ring)."""

    positions: np.ndarray
    colours: np.ndarray
    sizes: np.ndarray | None = None
    symbols: tuple[str, ...] = ()


@dataclass(frozen=True)
class Region:
    """The square a system owns in the layout: top-left ``corner`` (x, y, z), ``side``, ``depth`` (0 the
    root), its pool's kind; ``outlined`` when the view draws its outline (a system whose grid fills its
    square is not: the grid shows it; nor is a system whose pool holds only one system when it is the
    root or the one system is a grid, whose square then shows the region)."""

    system: str
    corner: tuple[float, float, float]
    side: float
    depth: int
    pool: str
    outlined: bool = True
    parent: int = -1  # index of the parent's region in the scene's regions (-1: the root)

    def rect(self) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1) with y0 < y1."""
        x, y, _z = self.corner
        return x, y - self.side, x + self.side, y


@dataclass(frozen=True)
class CellScene:
    """Everything the view draws at one time: turtle geometry, grids and points."""

    time: float
    geometry: Geometry | None = None
    grids: tuple[GridLayer, ...] = ()
    points: PointLayer | None = None
    regions: tuple[Region, ...] = ()
    extent: tuple[np.ndarray, np.ndarray] | None = field(default=None, compare=False)

    def turtle_drawn(self) -> bool:
        g = self.geometry
        return g is not None and bool(len(g.lines) + len(g.cylinders) + len(g.primitives))

    def flat(self) -> bool:
        """Whether the scene is only the layout of the pools (grids, glyphs, regions: a plane seen face
        on, as the thesis's figures draw it), with no turtle geometry."""
        return not self.turtle_drawn() and (bool(self.grids) or bool(self.outlines()) or self.points is not None)

    def outlines(self) -> tuple[Region, ...]:
        """The regions the view outlines: the hierarchy, unless turtle geometry draws the cells (its own
        coordinates are not the layout's)."""
        return () if self.turtle_drawn() else tuple(r for r in self.regions if r.outlined)

    def drawn(self) -> bool:
        return self.turtle_drawn() or bool(self.grids) or bool(self.outlines()) or \
            (self.points is not None and len(self.points.positions) > 0)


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
        elif name in ("rgb", "color"):
            out = tuple(float(x) for x in np.clip(args[:3], 0.0, 1.0))
    return out


def glyph(cmds, length: float = 1.0) -> tuple[str, float, tuple[float, float, float, float]]:
    """(symbol, width in the cell's own units, RGBA 0..1) of a cell drawn as a glyph, from its geom's
    commands: its last primitive (a sphere of radius r is a disc r * 2 wide, a box of side h a square,
    a cone a triangle, a torus a ring, a disc its outer diameter; ``length`` stands for omitted sizes),
    scaled by every ``S``; its last colour (white without one) and ``alpha``."""
    symbol, width, scale, alpha = "disc", DOT, 1.0, 1.0
    for name, args in cmds:
        a = tuple(args) if args is not None else ()
        if name in _GLYPHS:
            symbol = _GLYPHS[name]
            if name == "sphere":
                width = 2 * (a[0] if a else length)
            elif name == "box":
                width = max(a[:2]) if a else length
            elif name == "cone":
                width = max(2 * a[0], a[1] if len(a) > 1 else length) if a else length
            elif name == "torus":
                width = 2 * (a[1] if len(a) > 1 else length / 2)
            else:  # disc(inner, outer)
                width = 2 * (a[1] if len(a) > 1 else length)
                symbol = "ring" if a and a[0] > 0 else "disc"
        elif name == "S" and a:
            scale *= a[0]
        elif name == "alpha" and a:
            alpha = float(np.clip(a[0], 0.0, 1.0))
    rgb = _colour(cmds) or (1.0, 1.0, 1.0)
    return symbol, abs(width * scale), (*rgb, alpha)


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
    coloured, spatial cells as glyphs, turtle commands drawn by ``turtle`` (the program's by default)."""
    cmds = turtle_commands(world, t, arrays=False)  # grids run as arrays are read below, as arrays
    per_cell_cmds: dict[int, list] = {}
    for cell, name, args in cmds:
        per_cell_cmds.setdefault(id(cell), []).append((name, args))
    per_cell = {k: _colour(v) for k, v in per_cell_cmds.items()}
    settings = TurtleSettings.from_program(world.program.settings_dict)
    glyphs: set[int] = set()  # the cells of spatial pools (found by the layout walk below)
    grids: list[GridLayer] = []
    regions: list[Region] = []
    points, colours, sizes, symbols = [], [], [], []

    def dot(at, cell, width: float, unit: float) -> None:
        symbol, w, rgba = glyph(per_cell_cmds.get(id(cell), ()), settings.length)
        points.append(at)
        colours.append(rgba if id(cell) in glyphs else (*(per_cell.get(id(cell)) or (0.7, 0.7, 0.7)), 1.0))
        sizes.append(w * unit if id(cell) in glyphs else width)
        symbols.append(symbol if id(cell) in glyphs else "disc")

    root = world.root
    # (cell, corner of its square (top-left), side, depth, index of the parent's region)
    stack = [(root, np.array([0.0, _natural(root), 0.0]), float(_natural(root)), 0, -1)]
    with world.observe(t):
        while stack:
            c, corner, side, depth, parent = stack.pop()
            sub = c.sub
            if sub is None:
                continue
            z = corner[2] + _LAYER_Z * side
            kids = [ch for ch in sub if ch.sub is not None] if not isinstance(sub, GridPool) or sub.vector is None \
                else []
            plain = [ch for ch in sub if ch.sub is None] if isinstance(sub, ListPool) else []
            regions.append(Region(c.name, (float(corner[0]), float(corner[1]), float(corner[2])), side, depth,
                                  sub.kind, not isinstance(sub, GridPool) and not _wraps(c, kids, plain, depth), parent))
            me = len(regions) - 1
            if isinstance(sub, GridPool):
                n = max(sub.width, sub.height)
                cs = side / n
                rgb = _grid_rgb(world, sub, t, per_cell)
                grids.append(GridLayer(c.name, np.rint(np.clip(rgb, 0, 1) * 255).astype(np.uint8),
                                       (float(corner[0]), float(corner[1]), float(z)), cs, depth))
                for k, child in enumerate(() if sub.vector is not None else sub.sites):  # arrays: no systems
                    if child is not None and child.sub is not None:
                        y, x = divmod(k, sub.width)
                        stack.append((child, np.array([corner[0] + x * cs, corner[1] - y * cs, z]), cs, depth + 1, me))
            elif isinstance(sub, SpatialPool):
                glyphs.update(id(ch) for ch in sub)
                unit = side / _natural(c)
                centre = np.array([corner[0] + side / 2, corner[1] - side / 2, z])
                at = {id(ch): centre + np.asarray(SpatialPool.position(ch), float) * unit for ch in sub}
                for child in sub:
                    dot(at[id(child)], child, 0.0, unit)
                for child, (x0, y0, s) in zip(kids, _spatial_squares([at[id(k)] for k in kids], corner, side),
                                              strict=True):
                    stack.append((child, np.array([x0, y0, z]), s, depth + 1, me))
            elif isinstance(sub, ListPool):
                total = sum(_natural(ch) for ch in kids) * 1.1 or 1.0
                room = side * (1.0 - _STRIP) if plain else side  # the strip of plain cells kept free
                scale = room / total
                sides = [_natural(ch) * scale for ch in kids]
                used = sum(sides) + 0.1 * sum(sides[:-1])  # the row of squares, a tenth of each between
                x = corner[0] + (side - used) / 2  # centred in the room above the strip
                top = corner[1] - (room - max(sides, default=0.0)) / 2
                for ch, s in zip(kids, sides, strict=True):
                    stack.append((ch, np.array([x, top, z]), s, depth + 1, me))
                    x += s * 1.1
                if plain:  # the list's plain cells: a row of dots along the bottom strip of the square
                    band = _STRIP * side
                    step = side / len(plain)
                    for k, ch in enumerate(plain):
                        dot(np.array([corner[0] + (k + 0.5) * step, corner[1] - side + band / 2, z]), ch,
                            min(0.8 * band, 0.8 * step), 1.0)
    cmds = [c for c in cmds if id(c[0]) not in glyphs]  # a spatial pool's cells draw as glyphs, not turtles
    geometry = None
    if cmds:
        word, ids = cell_word(world, t, cmds=cmds)
        if turtle is None:
            turtle = Turtle(settings)
        geometry = turtle.interpret(word, ids=ids)
    pts = PointLayer(np.array(points, float).reshape(-1, 3), np.array(colours, float).reshape(-1, 4),
                     np.array(sizes, float), tuple(symbols)) if points else None
    return CellScene(float(t), geometry, tuple(reversed(grids)), pts, tuple(regions))


def _wraps(cell, kids: list, plain: list, depth: int) -> bool:
    """Whether a system only wraps one other (the root, or a system around a grid system): not outlined."""
    if len(kids) != 1 or plain or len(cell.sub) != 1:
        return False
    return depth == 0 or isinstance(kids[0].sub, GridPool)


def _spatial_squares(centres: list, corner: np.ndarray, side: float) -> list[tuple[float, float, float]]:
    """(x0, y0 top, side) of the squares the systems of a spatial pool own, centred at their positions:
    at most :data:`_SPATIAL_CHILD` of the parent's side, small enough that no two overlap (the
    Chebyshev distance of distinct positions bounds them), moved inside the parent's square; systems at
    one position share its square, side by side in a row."""
    if not centres:
        return []
    p = np.array(centres, float)[:, :2]
    spots, which = np.unique(np.round(p, 9), axis=0, return_inverse=True)
    which = which.reshape(-1)
    s = _SPATIAL_CHILD * side
    if len(spots) > 1:
        d = np.max(np.abs(spots[:, None, :] - spots[None, :, :]), axis=2)
        np.fill_diagonal(d, np.inf)
        s = min(s, 0.9 * float(d.min()))
    s = max(s, 1e-6 * side)
    x0 = np.clip(spots[:, 0] - s / 2, corner[0], corner[0] + side - s)
    y0 = np.clip(spots[:, 1] + s / 2, corner[1] - side + s, corner[1])
    out = []
    for k, spot in enumerate(which):
        group = np.flatnonzero(which == spot)
        m, i = len(group), int(np.searchsorted(group, k))
        w = s / m  # the spot's square split into a row of m squares
        out.append((float(x0[spot] + i * w), float(y0[spot] - (s - w) / 2), w * (0.9 if m > 1 else 1.0)))
    return out


def _natural(cell) -> float:
    """The side a system's square has when nothing shrinks it: its grid's larger dimension, its list
    pool's systems side by side, its spatial pool's cells' extent, 1 for anything else."""
    sub = cell.sub
    if isinstance(sub, GridPool):
        return float(max(sub.width, sub.height))
    if isinstance(sub, ListPool):
        kids = [_natural(ch) for ch in sub if ch.sub is not None]
        return sum(kids) * 1.1 if kids else 1.0
    if isinstance(sub, SpatialPool):  # room round the farthest cell for its own square (or glyph)
        reach = max((float(np.max(np.abs(SpatialPool.position(ch)))) for ch in sub), default=0.5)
        return max(1.0, 2.0 * reach / (1.0 - _SPATIAL_CHILD))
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
