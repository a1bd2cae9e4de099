"""Branch structure of a bracketed sequence, and vectorised scans along each element's root path.

The turtle's state after a module composes the effects of the modules on its *path*: those before it
that are not inside a branch already closed. Here elements are stably sorted by bracket level (a
radix sort); at one level each branch's own elements are then contiguous (a "segment", which starts
with a marker standing for its '['). A segmented scan gives each element's value relative to the start
of its segment, and one vectorised pass per level composes segment starts with the value at their
'['. The work is O(n) numpy operations; Python loops run once per bracket level, never per element.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["BracketTree", "PathValues", "UnbalancedBracket", "segmented_scan",
           "quat_mul", "vec_add", "mat3_mul", "right_wins"]

Components = tuple[np.ndarray, ...]
Op = Callable[[Components, Components], Components]


class UnbalancedBracket(ValueError):
    """A ']' without its '['; ``index`` is the element's position."""

    def __init__(self, index: int):
        super().__init__(f"']' at element {index} closes no '['")
        self.index = index


# ---- monoid operations on component tuples (each returns fresh arrays)

def quat_mul(a: Components, b: Components) -> Components:
    """Hamilton product a*b of quaternions (w, x, y, z): rotation b applied in a's frame."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def vec_add(a: Components, b: Components) -> Components:
    return tuple(x + y for x, y in zip(a, b, strict=True))


def mat3_mul(a: Components, b: Components) -> Components:
    """Row-major 3x3 matrices as 9 components: a @ b."""
    return tuple(a[3 * i] * b[k] + a[3 * i + 1] * b[3 + k] + a[3 * i + 2] * b[6 + k]
                 for i in range(3) for k in range(3))


def right_wins(a: Components, b: Components) -> Components:
    """The later value unless it is negative ("no event"): the monoid of 'last setter wins'."""
    return (np.where(b[0] >= 0, b[0], a[0]),)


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
        for oc, rc, ec in zip(out, r, ev, strict=True):
            if fe.any():
                np.copyto(rc, ec, where=fe)
            oc[2::2] = rc
    return out


class BracketTree:
    """The branch structure of ``n`` elements given which are '[' and which are ']'."""

    def __init__(self, is_open: np.ndarray, is_close: np.ndarray):
        n = len(is_open)
        self.n = n
        it = np.int32 if 2 * n < 2**31 else np.int64  # index type: half the memory traffic of int64
        self.index_type = it
        o = is_open.astype(it)
        c = is_close.astype(it)
        co, cc = np.cumsum(o, dtype=it), np.cumsum(c, dtype=it)
        if n and (co - cc).min() < 0:
            raise UnbalancedBracket(int(np.argmax(co - cc < 0)))
        level = (co - o) - (cc - c)
        rep = 1 + o
        first = np.cumsum(rep, dtype=it) - rep  # entry of each element's own copy; a '[' gets a marker after it
        m = int(rep.sum())
        elem = np.repeat(np.arange(n, dtype=it), rep)
        lev = np.repeat(level, rep)
        marker = np.zeros(m, bool)
        marker[first[is_open.astype(bool)] + 1] = True
        lev[marker] += 1
        top = int(lev.max()) if m else 0
        key = lev.astype(np.uint16 if top < 65535 else np.int64)
        order = np.argsort(key, kind="stable")
        inv = np.empty(m, it)
        inv[order] = np.arange(m, dtype=it)
        self.sorted_elem = elem[order]
        self.sorted_marker = marker[order]
        start = self.sorted_marker.copy()
        if m:
            start[0] = True
        self.sorted_start = start
        self.seg = np.cumsum(start, dtype=it) - 1
        self.seg_first = np.flatnonzero(start)
        #: sorted position of the '[' that opens each segment after the root
        self.seg_parent = inv[first[self.sorted_elem[self.seg_first[1:]]]]
        seg_level = key[order][self.seg_first].astype(np.int64)
        bounds = np.flatnonzero(np.diff(seg_level)) + 1
        edges = [0, *bounds.tolist(), len(seg_level)]
        self.level_ranges = [(edges[i], edges[i + 1]) for i in range(len(edges) - 1)][1:]
        #: sorted position of each element's own entry
        self.elem_pos = inv[first]
        self.level = level

    @property
    def depth(self) -> int:
        """The deepest bracket nesting."""
        return len(self.level_ranges)

    def scan(self, events: np.ndarray, values: Components, op: Op, identity: Sequence[float],
             initial: Sequence[float], resets: np.ndarray | None = None) -> PathValues:
        """Compose the values of ``events`` (ascending element indices) along every root path.

        ``resets`` (a mask over ``events``) marks events whose value replaces the state instead of
        composing with it (the turtle's '%' frames, the transformation reset 'RT').
        """
        return PathValues(self, events, values, op, identity, initial, resets)


class PathValues:
    """Result of :meth:`BracketTree.scan`: query the state after or before any element."""

    def __init__(self, tree: BracketTree, events, values, op, identity, initial, resets):
        self.tree, self.op = tree, op
        n = tree.n
        dtype = values[0].dtype if values else np.float64
        is_event = np.zeros(n, bool)
        is_event[events] = True
        it = tree.index_type
        rank_of_event = np.full(n, -1, it)
        rank_of_event[events] = np.arange(len(events), dtype=it)
        se = tree.sorted_elem
        ev_sorted = is_event[se] & ~tree.sorted_marker
        in_sub = tree.sorted_start | ev_sorted
        sub_pos = np.flatnonzero(in_sub)
        self.rank = np.cumsum(in_sub, dtype=it) - 1  # per sorted position: the last sub entry at or before it
        sub_is_event = ev_sorted[sub_pos]
        er = rank_of_event[se[sub_pos[sub_is_event]]]
        vals = []
        for comp, ident in zip(values, identity, strict=True):
            v = np.full(len(sub_pos), ident, dtype=dtype)
            v[sub_is_event] = comp[er]
            vals.append(v)
        reset_sub = np.zeros(len(sub_pos), bool)
        if resets is not None and resets.any():
            reset_sub[np.flatnonzero(sub_is_event)[resets[er]]] = True
        flags = tree.sorted_start[sub_pos] | reset_sub
        self.local = segmented_scan(tuple(vals), flags, op)
        self.sub_seg = tree.seg[sub_pos]
        if reset_sub.any():
            cs = np.cumsum(reset_sub)
            start_rank = self.rank[tree.seg_first]
            before = cs[start_rank] - reset_sub[start_rank]
            self.has_reset = (cs - before[self.sub_seg]) > 0
        else:
            self.has_reset = None
        nseg = len(tree.seg_first)
        self.entry = tuple(np.full(nseg, v, dtype=dtype) for v in initial)
        self.initial = tuple(initial)
        for a, b in tree.level_ranges:
            got = self._at_sorted(tree.seg_parent[a - 1:b - 1])
            for ec, gc in zip(self.entry, got, strict=True):
                ec[a:b] = gc

    def _at_sorted(self, pos: np.ndarray) -> Components:
        r = self.rank[pos]
        seg = self.sub_seg[r]
        local = tuple(c[r] for c in self.local)
        out = self.op(tuple(c[seg] for c in self.entry), local)
        if self.has_reset is not None:
            hr = self.has_reset[r]
            if hr.any():
                for oc, lc in zip(out, local, strict=True):
                    np.copyto(oc, lc, where=hr)
        return out

    def after(self, elements: np.ndarray) -> Components:
        """The composed value on each element's path, including the element itself."""
        return self._at_sorted(self.tree.elem_pos[elements])

    def before(self, elements: np.ndarray) -> Components:
        """The composed value on each element's path, excluding the element itself."""
        pos = self.tree.elem_pos[elements] - 1
        at_root = pos < 0
        if not at_root.any():
            return self._at_sorted(pos)
        out = self._at_sorted(np.maximum(pos, 0))
        for oc, init in zip(out, self.initial, strict=True):
            oc[at_root] = init
        return out
