"""Whole-word operations in numpy: bracket matching, bracket-aware neighbours, non-parametric steps.

A word's codes become an integer array; context matching then compares shifted code arrays
instead of walking the word module by module, and a rewriting step gathers successor codes
with one ``np.repeat``. Used for every system without parameters (D0L, stochastic, (m,n)
context); parametric systems use these neighbour arrays from compiled Python.
"""

from __future__ import annotations

import numpy as np

__all__ = ["codes_to_array", "array_to_codes", "bracket_match", "neighbours", "Neighbours", "gather_successors"]


def codes_to_array(codes: str, alphabet_size: int) -> np.ndarray:
    if alphabet_size <= 256:
        return np.frombuffer(codes.encode("latin-1"), dtype=np.uint8)
    return np.frombuffer(codes.encode("utf-32-le"), dtype=np.uint32).astype(np.int32)


def array_to_codes(arr: np.ndarray, alphabet_size: int) -> str:
    if alphabet_size <= 256:
        return arr.astype(np.uint8).tobytes().decode("latin-1")
    return arr.astype(np.uint32).tobytes().decode("utf-32-le")


def bracket_match(arr: np.ndarray, lb: int, rb: int) -> np.ndarray:
    """Position of each bracket's partner (-1 for other modules); the word must be balanced."""
    n = len(arr)
    match = np.full(n, -1, dtype=np.int64)
    is_o = arr == lb
    bpos = np.flatnonzero(is_o | (arr == rb))
    if len(bpos) == 0:
        return match
    opens = is_o[bpos]
    depth_after = np.cumsum(np.where(opens, 1, -1))
    level = np.where(opens, depth_after, depth_after + 1)
    p = bpos[np.argsort(level, kind="stable")]  # per level, in position order: open, close, open, close
    match[p[0::2]] = p[1::2]
    match[p[1::2]] = p[0::2]
    return match


def _member(arr: np.ndarray, codes: list[int]) -> np.ndarray:
    """``np.isin(arr, codes)`` for small non-negative codes, by table lookup."""
    table = np.zeros(max(int(arr.max(initial=0)), *codes) + 1, dtype=bool)
    table[codes] = True
    return table.take(arr)


def _jump(ptr: np.ndarray, moving: np.ndarray) -> np.ndarray:
    """Follow pointers until they land on a position that does not move (pointer jumping, in place, on the
    positions still moving only: most of a word lands at once)."""
    active = np.flatnonzero(moving.take(ptr))
    while len(active):
        ptr[active] = ptr.take(ptr.take(active))
        active = active[moving.take(ptr.take(active))]
    return ptr


def neighbours(arr: np.ndarray, lb: int, rb: int, ignored: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Left and right context neighbour of every position, bracket-aware (cpfg / L-Py rules).

    Arrays have length n + 1; index n is the sentinel "no neighbour" (and maps to itself).
    Looking left, ``]`` jumps over its whole branch and ``[`` is stepped over to the parent;
    looking right, ``[`` jumps over its branch and ``]`` ends the search. Ignored symbols are skipped.
    """
    n = len(arr)
    idx = np.arange(n + 1, dtype=np.int64)
    is_o = np.zeros(n + 1, dtype=bool)
    is_c = np.zeros(n + 1, dtype=bool)
    is_o[:n] = arr == lb
    is_c[:n] = arr == rb
    skip = np.zeros(n + 1, dtype=bool)
    if ignored:
        skip[:n] = _member(arr, ignored)
    match = np.full(n + 1, n, dtype=np.int64)
    m = bracket_match(arr, lb, rb)
    has = m >= 0
    match[:n][has] = m[has]
    # looking left from position k
    left = idx.copy()
    step_back = np.where(idx > 0, idx - 1, n)
    left = np.where(skip | is_o, step_back, left)
    left = np.where(is_c, np.where(match > 0, match - 1, n), left)
    left[n] = n
    moving_l = skip | is_o | is_c
    moving_l[n] = False
    left = _jump(left, moving_l)
    # looking right from position k
    right = idx.copy()
    step_fwd = np.minimum(idx + 1, n)
    right = np.where(skip, step_fwd, right)
    right = np.where(is_o, np.minimum(match + 1, n), right)
    right = np.where(is_c, n, right)
    right[n] = n
    moving_r = skip | is_o
    moving_r[n] = False
    right = _jump(right, moving_r)
    right = np.where(is_c[right], n, right)  # a search that reaches a ']' has left its branch: none
    left_of = np.empty(n + 1, dtype=np.int64)
    left_of[0] = n
    left_of[1:n] = left[:n - 1]
    left_of[n] = n
    right_of = np.empty(n + 1, dtype=np.int64)
    right_of[:n] = right[1:n + 1]
    right_of[n] = n
    return left_of, right_of


class Neighbours:
    """Bracket-aware context neighbours of chosen positions only (same rules as :func:`neighbours`).

    Walks all queried positions one module at a time in parallel; chains of brackets and ignored
    symbols are short in practice, and a long chain falls back to the whole-word pointer jumping.
    """

    _MAX_WALK = 12

    def __init__(self, arr: np.ndarray, lb: int, rb: int, ignored: list[int]):
        self.arr, self.lb, self.rb, self.ignored = arr, lb, rb, ignored
        self.n = len(arr)
        self.ext = np.empty(self.n + 1, dtype=np.int32)
        self.ext[:self.n] = arr
        self.ext[self.n] = -1
        self.skip = np.zeros(self.n + 1, dtype=bool)
        if ignored:
            self.skip[:self.n] = np.isin(arr, ignored)
        self._match = None
        self._full = None

    @property
    def match(self) -> np.ndarray:
        if self._match is None:
            m = np.full(self.n + 1, self.n, dtype=np.int64)
            bm = bracket_match(self.arr, self.lb, self.rb)
            has = bm >= 0
            m[:self.n][has] = bm[has]
            self._match = m
        return self._match

    def _whole(self) -> tuple[np.ndarray, np.ndarray]:
        if self._full is None:
            self._full = neighbours(self.arr, self.lb, self.rb, self.ignored)
        return self._full

    def left(self, pos: np.ndarray) -> np.ndarray:
        n, ext = self.n, self.ext
        q = np.where((pos > 0) & (pos < n), pos - 1, n)
        for _ in range(self._MAX_WALK):
            c = ext[q]
            opens = (c == self.lb) | self.skip[q]
            closes = c == self.rb
            if not (opens.any() or closes.any()):
                return q
            q = np.where(opens, np.where(q > 0, q - 1, n), q)
            if closes.any():
                m = self.match[q[closes]]
                q[closes] = np.where(m > 0, m - 1, n)
        return self._whole()[0][pos]

    def right(self, pos: np.ndarray) -> np.ndarray:
        n, ext = self.n, self.ext
        q = np.minimum(pos + 1, n)
        for _ in range(self._MAX_WALK):
            c = ext[q]
            skips = self.skip[q]
            opens = c == self.lb
            closes = c == self.rb
            if not (skips.any() or opens.any() or closes.any()):
                return q
            q = np.where(skips, np.minimum(q + 1, n), q)
            q = np.where(closes, n, q)
            if opens.any():
                q[opens] = np.minimum(self.match[q[opens]] + 1, n)
        return self._whole()[1][pos]


def gather_successors(entry: np.ndarray, flat: np.ndarray, starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenate, for every position, the table entry it chose (entries are slices of ``flat``)."""
    lens = lengths[entry]
    total = int(lens.sum())
    if total == 0:
        return np.empty(0, dtype=flat.dtype)
    ends = np.cumsum(lens)
    offset = np.repeat(starts[entry] - (ends - lens), lens)
    return flat[offset + np.arange(total)]
