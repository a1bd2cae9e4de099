"""Branch structure of a bracketed sequence, and vectorised scans along each element's root path.

The turtle's state after a module composes the effects of the modules on its *path*: those before it
that are not inside a branch already closed. Here elements are stably sorted by bracket level (a
radix sort; a '[' and its ']' count as part of the branch they delimit). At one level each branch's
elements are then contiguous: a *segment*, which starts at its '['. A scan within segments gives each
element's value relative to its branch's start, and one vectorised pass per level composes each
branch start with the value just before its '[' (its parent's state). The work is O(n) numpy
operations; Python loops run once per bracket level, never per element.

Three scans: sums (positions, angles about one axis), 'last event wins' (colour, width...) and
products of any associative operation (quaternions, matrices). *Resets* are events whose value
replaces the state instead of composing with it (the turtle's '%' frames, 'RT').
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["BracketTree", "PathValues", "UnbalancedBracket", "segmented_scan",
           "quat_mul", "mat3_mul"]

Components = tuple[np.ndarray, ...]
Op = Callable[[Components, Components], Components]


class UnbalancedBracket(ValueError):
    """A ']' without its '['; ``index`` is the element's position."""

    def __init__(self, index: int):
        super().__init__(f"']' at element {index} closes no '['")
        self.index = index


# ---- associative operations on component tuples (each returns fresh arrays)

def quat_mul(a: Components, b: Components) -> Components:
    """Hamilton product a*b of quaternions (w, x, y, z): rotation b applied in a's frame."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def mat3_mul(a: Components, b: Components) -> Components:
    """Row-major 3x3 matrices as 9 components: a @ b."""
    return tuple(a[3 * i] * b[k] + a[3 * i + 1] * b[3 + k] + a[3 * i + 2] * b[6 + k]
                 for i in range(3) for k in range(3))


def _add(a: Components, b: Components) -> Components:
    return tuple(x + y for x, y in zip(a, b, strict=True))


def segmented_scan(x: Components, flag: np.ndarray, op: Op) -> Components:
    """Inclusive scan of ``op`` over ``x`` that restarts wherever ``flag`` is True (work-efficient)."""
    m = len(flag)
    if m <= 1:
        return tuple(c.copy() for c in x)
    h = m // 2
    a = tuple(c[0:2 * h:2] for c in x)
    b = tuple(c[1:2 * h:2] for c in x)
    fb = flag[1:2 * h:2]
    pair = op(a, b)
    if fb.any():
        for pc, bc in zip(pair, b, strict=True):
            np.copyto(pc, bc, where=fb)
    s = segmented_scan(pair, flag[0:2 * h:2] | fb, op)
    out = tuple(np.empty_like(c) for c in x)
    for oc, xc, sc in zip(out, x, s, strict=True):
        oc[1:2 * h:2] = sc
        oc[0] = xc[0]
    if m > 2:
        ev = tuple(c[2::2] for c in x)
        k = len(ev[0])
        r = op(tuple(c[:k] for c in s), ev)
        fe = flag[2::2]
        any_fe = fe.any()
        for oc, rc, ec in zip(out, r, ev, strict=True):
            if any_fe:
                np.copyto(rc, ec, where=fe)
            oc[2::2] = rc
    return out


class BracketTree:
    """The branch structure of ``n`` elements given which are '[' and which are ']'."""

    def __init__(self, is_open: np.ndarray, is_close: np.ndarray):
        n = self.n = len(is_open)
        it = self.index_type = np.int32 if n < 2**31 - 2 else np.int64
        #: bracket depth after each element: a '[' belongs to the branch it opens, a ']' to the one it returns to
        self.level = level = np.cumsum(is_open.view(np.int8) - is_close.view(np.int8), dtype=it)
        if n and level.min() < 0:
            raise UnbalancedBracket(int(np.argmax(level < 0)))
        top = int(level.max()) if n else 0
        key = level.astype(np.uint8 if top < 256 else np.uint16) if top < 65536 else level  # radix-sortable
        order = np.argsort(key, kind="stable").astype(it)
        inv = np.empty(n, it)
        inv[order] = np.arange(n, dtype=it)
        start = is_open[order]
        if n:
            start[0] = True
        self.order, self.inv, self.start = order, inv, start
        self.seg = np.cumsum(start, dtype=it) - 1  # segment of each sorted position
        self.seg_first = np.flatnonzero(start).astype(it)
        first_elem = order[self.seg_first]
        # a branch starts from the state after the element before its '[' (that element is on the
        # parent's level: a ']' there already stands for the state its branch returned to)
        self.seg_parent = np.where(is_open[first_elem], first_elem.astype(np.int64) - 1, -1)
        seg_level = level[first_elem]
        edges = [0, *(np.flatnonzero(np.diff(seg_level)) + 1).tolist(), len(seg_level)]
        self.level_ranges = [(edges[i], edges[i + 1]) for i in range(len(edges) - 1)]
        self._seg_start_pos = None
        self._located: list[tuple] = []

    def locate(self, elements: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(sorted positions, segments) of elements; remembered for the last few arrays asked about."""
        for arr, pos, seg in self._located:
            if arr is elements:
                return pos, seg
        pos = self.inv[elements]
        seg = self.seg[pos]
        self._located = [(elements, pos, seg), *self._located[:3]]
        return pos, seg

    @property
    def seg_start_pos(self) -> np.ndarray:
        """Per sorted position: its segment's first position."""
        if self._seg_start_pos is None:
            self._seg_start_pos = self.seg_first[self.seg]
        return self._seg_start_pos

    # ---- scans
    def _restarts(self, resets_sorted: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
        """Per sorted position: the last position at or before it where its value restarted
        (its segment's start or a reset), and whether that was a reset (None: no resets)."""
        if resets_sorted is None:
            return self.seg_start_pos, None
        pos = np.arange(self.n, dtype=self.index_type)
        last = np.maximum.accumulate(np.where(self.start | resets_sorted, pos, 0))
        return last, resets_sorted[last]

    def _sorted(self, elements: np.ndarray, values: Sequence[np.ndarray]):
        at = self.inv[elements]
        out = []
        for v in values:
            s = np.zeros(self.n)
            s[at] = v
            out.append(s)
        return at, out

    def sums(self, elements: np.ndarray, values: Sequence[np.ndarray], initial: Sequence[float],
             resets: np.ndarray | None = None) -> PathValues:
        """Sums along paths of ``values`` given at ``elements`` (``resets``: mask over them)."""
        at, vals = self._sorted(elements, values)
        rs = None
        if resets is not None and resets.any():
            rs = np.zeros(self.n, bool)
            rs[at[resets]] = True
        last, from_reset = self._restarts(rs) if rs is not None else (None, None)
        local, base = [], []
        for v in vals:
            c = np.cumsum(v)
            if rs is None:  # restarts are segment starts: their offsets go into the segments' entries
                base.append(c[self.seg_first] - v[self.seg_first])
            else:
                c -= c[last] - v[last]
            local.append(c)
        return PathValues(self, tuple(local), None, from_reset, _add, initial, tuple(base) if base else None)

    def last(self, events: np.ndarray) -> PathValues:
        """For each element, the index in ``events`` of the last of them on its path (-1: none)."""
        at = self.inv[events]
        pos = np.where(self.start, np.arange(self.n, dtype=self.index_type), 0)
        pos[at] = at
        last = np.maximum.accumulate(pos)
        rank = np.full(self.n, -1.0)
        rank[at] = np.arange(len(events), dtype=np.float64)
        return PathValues(self, (rank[last],), None, None, _right_wins, (-1.0,))

    def product(self, events: np.ndarray, values: Sequence[np.ndarray], op: Op, identity: Sequence[float],
                initial: Sequence[float], resets: np.ndarray | None = None) -> PathValues:
        """Products of ``op`` along paths, of ``values`` given at ``events`` (ascending element indices)."""
        in_sub = self.start.copy()
        at = self.inv[events]
        in_sub[at] = True
        sub_pos = np.flatnonzero(in_sub)
        rank = np.cumsum(in_sub, dtype=self.index_type) - 1  # per sorted position: the last sub entry <= it
        vals = []
        for comp, ident in zip(values, identity, strict=True):
            v = np.full(len(sub_pos), ident, dtype=np.float64)
            v[rank[at]] = comp
            vals.append(v)
        flags = self.start[sub_pos]
        from_reset = None
        if resets is not None and resets.any():
            rs = np.zeros(self.n, bool)
            rs[at[resets]] = True
            flags = flags | rs[sub_pos]
            from_reset = self._restarts(rs)[1]
        local = segmented_scan(tuple(vals), flags, op)
        return PathValues(self, local, rank, from_reset, op, initial)


def _right_wins(a: Components, b: Components) -> Components:
    """The later value unless it is negative ("no event"): 'last setter wins'."""
    return (np.where(b[0] >= 0, b[0], a[0]),)


class PathValues:
    """A scan's result: the value on any element's path after or before the element.

    Internally value = entry[segment] (op) local[position]; for sums ``local`` may be a plain running
    total, its offset at each segment's start folded into the entries (``base``)."""

    def __init__(self, tree: BracketTree, local: Components, rank: np.ndarray | None,
                 from_reset: np.ndarray | None, op: Op, initial: Sequence[float], base: Components | None = None):
        self.tree, self.local, self.rank, self.from_reset, self.op = tree, local, rank, from_reset, op
        self.initial = tuple(initial)
        nseg = len(tree.seg_first)
        self.entry = tuple(np.full(nseg, v, dtype=np.float64) for v in initial)
        if base is not None:
            for ec, bc in zip(self.entry, base, strict=True):
                ec -= bc
        for a, b in tree.level_ranges:
            parent = tree.seg_parent[a:b]
            has = parent >= 0
            if not has.any():
                continue
            pos = tree.inv[parent[has]]
            got = self._at(pos, tree.seg[pos])
            for k, (ec, gc) in enumerate(zip(self.entry, got, strict=True)):
                ec[a:b][has] = gc if base is None else gc - base[k][a:b][has]

    def _at(self, pos: np.ndarray, seg: np.ndarray) -> Components:
        r = pos if self.rank is None else self.rank[pos]
        local = tuple(c[r] for c in self.local)
        out = self.op(tuple(c[seg] for c in self.entry), local)
        if self.from_reset is not None:
            fr = self.from_reset[pos]
            if fr.any():
                for oc, lc in zip(out, local, strict=True):
                    np.copyto(oc, lc, where=fr)
        return out

    def after(self, elements: np.ndarray) -> Components:
        """The composed value on each element's path, including the element itself."""
        return self._at(*self.tree.locate(elements))

    def before(self, elements: np.ndarray) -> Components:
        """The composed value on each element's path, excluding the element itself (which must not
        start a branch: not a '[')."""
        pos, seg = self.tree.locate(elements)
        prev = pos - 1
        at_root = prev < 0
        if at_root.any():
            prev = np.maximum(prev, 0)
        out = self._at(prev, seg)
        if at_root.any():
            for oc, init in zip(out, self.initial, strict=True):
                oc[at_root] = init
        return out
