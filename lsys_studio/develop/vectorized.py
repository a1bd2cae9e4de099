"""Whole-word operations in numpy: bracket matching, bracket-aware neighbours, non-parametric steps.

A word's codes become an integer array; context matching then compares shifted code arrays
instead of walking the word module by module, and a rewriting step gathers successor codes
with one ``np.repeat``. Used for every system without parameters (D0L, stochastic, (m,n)
context); parametric systems use these neighbour arrays from compiled Python.
"""

from __future__ import annotations

import numpy as np

__all__ = ["codes_to_array", "array_to_codes", "bracket_match", "neighbours", "gather_successors"]


def codes_to_array(codes: str, alphabet_size: int) -> np.ndarray:
    if alphabet_size <= 256:
        return np.frombuffer(codes.encode("latin-1"), dtype=np.uint8).astype(np.int32)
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
    is_c = arr == rb
    pos_o = np.flatnonzero(is_o)
    if len(pos_o) == 0:
        return match
    pos_c = np.flatnonzero(is_c)
    depth_after = np.cumsum(is_o.astype(np.int64) - is_c.astype(np.int64))
    level = np.concatenate([depth_after[pos_o], depth_after[pos_c] + 1])
    pos = np.concatenate([pos_o, pos_c])
    order = np.lexsort((pos, level))  # by level, then position: open, close, open, close ... per level
    p = pos[order]
    opens, closes = p[0::2], p[1::2]
    match[opens] = closes
    match[closes] = opens
    return match


def _jump(ptr: np.ndarray, moving: np.ndarray) -> np.ndarray:
    """Follow pointers until they land on a position that does not move (pointer jumping)."""
    while True:
        still = moving[ptr]
        if not still.any():
            return ptr
        ptr = np.where(still, ptr[ptr], ptr)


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
        skip[:n] = np.isin(arr, ignored)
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
    left_of = np.empty(n + 1, dtype=np.int64)
    left_of[0] = n
    left_of[1:n] = left[:n - 1]
    left_of[n] = n
    right_of = np.empty(n + 1, dtype=np.int64)
    right_of[:n] = right[1:n + 1]
    right_of[n] = n
    return left_of, right_of


def gather_successors(entry: np.ndarray, flat: np.ndarray, starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenate, for every position, the table entry it chose (entries are slices of ``flat``)."""
    lens = lengths[entry]
    total = int(lens.sum())
    if total == 0:
        return np.empty(0, dtype=flat.dtype)
    ends = np.cumsum(lens)
    offset = np.repeat(starts[entry] - (ends - lens), lens)
    return flat[offset + np.arange(total)]
