"""Pools (thesis 9.6.1.4, Figure 9-16): where a system's cells live, and what "neighbour" means there.

:class:`Pool` is the abstract interface the update algorithm uses: iterate the cells in order, match a
context around a cell (returning the matched cells' state, the thesis's ContextReference), and apply
the buffered changes of one update at once. Concrete pools: :class:`ListPool` (one dimension: left and
right), :class:`GridPool` (two dimensions, rows of the context centred on the cell; von Neumann or Moore
neighbourhoods, optionally wrapping round) and :class:`SpatialPool` (a context cell is any cell within a
Euclidean distance).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterator

__all__ = ["Pool", "ListPool", "GridPool", "SpatialPool", "ME", "make_pool", "PoolError"]

#: Stands for the acting cell in a buffered change ("the current cell remains").
ME = object()


class PoolError(ValueError):
    """A change or a context that this kind of pool cannot take (reported with the rule's place)."""


class Pool(ABC):
    """The abstract pool: an ordered collection of cells owned by a system cell."""

    kind = "abstract"
    dims = 1

    def __init__(self, owner, limit: int):
        self.owner = owner
        self.limit = limit
        self.frozen = False  # set when the pool outgrew its limit: its cells stop developing

    @abstractmethod
    def __iter__(self) -> Iterator: ...

    @abstractmethod
    def __len__(self) -> int: ...

    @abstractmethod
    def fill(self, cells: list) -> None:
        """Put the axiom's cells in (at the system's birth)."""

    @abstractmethod
    def match(self, cell, context: tuple) -> tuple | None:
        """The state lists of the cells around ``cell`` that match ``context`` ((dx, dy, master), ...),
        in order, or None when the context does not hold."""

    @abstractmethod
    def size_after(self, changes: dict) -> int:
        """How many cells the pool would hold after ``changes``."""

    @abstractmethod
    def apply(self, changes: dict) -> tuple[list, list]:
        """Apply ``changes`` (cell -> list of new cells and ME) all at once; returns (born, died)."""

    def cells(self) -> list:
        return list(self)


def _same(cell, master) -> bool:
    return cell.master is master


class ListPool(Pool):
    """A one-dimensional pool: context cells are read to the left and right of ``me``."""

    kind = "list"

    def __init__(self, owner, limit: int):
        super().__init__(owner, limit)
        self.items: list = []

    def __iter__(self):
        return iter(self.items)

    def __len__(self) -> int:
        return len(self.items)

    def _index(self) -> None:
        for i, c in enumerate(self.items):
            c.index = i

    def fill(self, cells: list) -> None:
        self.items = list(cells)
        self._index()

    def match(self, cell, context: tuple) -> tuple | None:
        items, i, n = self.items, cell.index, len(self.items)
        out = []
        for dx, dy, master in context:
            if dy:
                raise PoolError("a two-dimensional context cannot be matched in a one-dimensional pool")
            j = i + dx
            if not 0 <= j < n or not _same(items[j], master):
                return None
            out.append(items[j].s)
        return tuple(out)

    def size_after(self, changes: dict) -> int:
        return len(self.items) + sum(len(v) - 1 for v in changes.values())

    def apply(self, changes: dict) -> tuple[list, list]:
        new, born, died = [], [], []
        for c in self.items:
            repl = changes.get(c)
            if repl is None:
                new.append(c)
                continue
            kept = False
            for r in repl:
                if r is ME:
                    new.append(c)
                    kept = True
                else:
                    new.append(r)
                    born.append(r)
            if not kept:
                died.append(c)
        self.items = new
        self._index()
        return born, died


class GridPool(Pool):
    """A two-dimensional pool of ``width`` x ``height`` sites, each empty or holding one cell. Rows of a
    context are centred on ``me`` (y grows downwards); ``wrap`` joins opposite edges (a torus)."""

    kind = "grid"
    dims = 2

    def __init__(self, owner, limit: int, width: int, height: int, wrap: bool = False,
                 neighbourhood: str | None = None):
        super().__init__(owner, limit)
        if width < 1 or height < 1:
            raise PoolError(f"a grid needs a positive width and height, not {width} x {height}")
        self.width, self.height, self.wrap, self.neighbourhood = width, height, wrap, neighbourhood
        self.sites: list = [None] * (width * height)
        self.count = 0
        self.vector = None  # a VectorGrid when the pool runs as arrays

    def __iter__(self):
        if self.vector is not None:
            self.vector.sync()
        return (c for c in self.sites if c is not None)

    def __len__(self) -> int:
        return self.count

    def fill(self, cells: list) -> None:
        if len(cells) > len(self.sites):
            raise PoolError(f"the axiom has {len(cells)} cells; the grid has {len(self.sites)} sites")
        for i, c in enumerate(cells):
            self.sites[i] = c
            c.index = i
        self.count = len(cells)

    def site(self, x: int, y: int) -> int | None:
        if self.wrap:
            return (y % self.height) * self.width + (x % self.width)
        if 0 <= x < self.width and 0 <= y < self.height:
            return y * self.width + x
        return None

    def xy(self, cell) -> tuple[int, int]:
        return cell.index % self.width, cell.index // self.width

    def match(self, cell, context: tuple) -> tuple | None:
        x, y = cell.index % self.width, cell.index // self.width
        out = []
        for dx, dy, master in context:
            k = self.site(x + dx, y + dy)
            c = self.sites[k] if k is not None else None
            if c is None or not _same(c, master):
                return None
            out.append(c.s)
        return tuple(out)

    def size_after(self, changes: dict) -> int:
        n = self.count
        for repl in changes.values():
            if not any(r is ME for r, _dx, _dy in repl):
                n -= 1
            n += sum(1 for r, _dx, _dy in repl if r is not ME)
        return n

    def apply(self, changes: dict) -> tuple[list, list]:
        """``changes``: cell -> [(new cell or ME, dx, dy), ...]; a new cell at (0, 0) replaces the cell,
        others go to empty sites around it (the first in row order wins a contested site)."""
        born, died = [], []
        taken: set[int] = set()
        for c in sorted(changes, key=lambda c: c.index):
            x, y = c.index % self.width, c.index // self.width
            repl = changes[c]
            if not any(r is ME for r, _dx, _dy in repl):
                died.append(c)
                self.sites[c.index] = None
                self.count -= 1
                for r, _dx, _dy in repl[:1]:
                    self._put(r, c.index, born, taken)
                continue
            for r, dx, dy in repl:
                if r is ME:
                    continue
                k = self.site(x + dx, y + dy)
                if k is not None and self.sites[k] is None and k not in taken:
                    self._put(r, k, born, taken)
        return born, died

    def _put(self, cell, k: int, born: list, taken: set[int]) -> None:
        self.sites[k] = cell
        cell.index = k
        self.count += 1
        taken.add(k)
        born.append(cell)


class SpatialPool(Pool):
    """Cells with positions (their ``vector position``); a context cell is a matching cell within
    ``radius`` of ``me`` (the nearest unmatched one for each pattern), whatever its order."""

    kind = "spatial"

    def __init__(self, owner, limit: int, radius: float):
        super().__init__(owner, limit)
        if not radius > 0:
            raise PoolError(f"a spatial pool needs a positive radius, not {radius:g}")
        self.radius = radius
        self.items: list = []

    def __iter__(self):
        return iter(self.items)

    def __len__(self) -> int:
        return len(self.items)

    def fill(self, cells: list) -> None:
        self.items = list(cells)
        for i, c in enumerate(self.items):
            c.index = i

    @staticmethod
    def position(cell) -> tuple[float, float, float]:
        p = getattr(cell.master, "position", None)
        if p is None:
            return (0.0, 0.0, 0.0)
        s = cell.s
        return (s[p[0]], s[p[1]], s[p[2]])

    def match(self, cell, context: tuple) -> tuple | None:
        here = self.position(cell)
        used = {id(cell)}
        out = []
        for _dx, _dy, master in context:
            best, best_d = None, math.inf
            for c in self.items:
                if id(c) in used or not _same(c, master):
                    continue
                d = math.dist(here, self.position(c))
                if d <= self.radius and d < best_d:
                    best, best_d = c, d
            if best is None:
                return None
            used.add(id(best))
            out.append(best.s)
        return tuple(out)

    size_after = ListPool.size_after
    apply = ListPool.apply
    _index = ListPool._index


def make_pool(kind: str, owner, limit: int, args: tuple = (), wrap: bool = False,
              neighbourhood: str | None = None) -> Pool:
    """A pool of the given kind ("list", "grid", "spatial") with its size arguments."""
    if kind == "grid":
        w, h = (int(a) for a in args)
        return GridPool(owner, limit, w, h, wrap, neighbourhood)
    if kind == "spatial":
        return SpatialPool(owner, limit, float(args[0]))
    return ListPool(owner, limit)
