"""Words of modules, stored compactly: one character per module plus a parallel parameter list.

Each symbol of an L-system's (closed) alphabet gets one character code, so a 10-million-module
D0L word is a 10 MB ``str`` and a derivation step is ``str.translate``. Parameters live in a list
beside it (``None`` for a module without parentheses); a word with no parameters at all has
``params is None``.

A large parametric word may instead be held in columns (:class:`Columns`: a code array, an arity array
and one float column per parameter slot), as the vectorised parametric step makes it; ``codes`` and
``params`` are then built from the columns the first time they are read, so a word that is only
rewritten again, or measured, never holds one tuple per module.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import NamedTuple

import numpy as np

__all__ = ["Alphabet", "Columns", "Module", "Word", "format_number", "DIGITS", "MAX_DIGITS"]


DIGITS = 6  # significant digits of printed parameters unless asked for more (``derive --digits``)
MAX_DIGITS = 17  # enough to print any float exactly


def format_number(v: float, digits: int = DIGITS) -> str:
    """Canonical parameter text: up to ``digits`` significant digits, integers without a point."""
    if v == 0:
        return "0"
    return format(v, f".{digits}g")


class Module(NamedTuple):
    name: str
    params: tuple[float, ...] | None = None

    def __str__(self) -> str:
        return self.text()

    def text(self, digits: int = DIGITS) -> str:
        """The module as printed, its parameters to ``digits`` significant digits."""
        if self.params is None:
            return self.name
        return f"{self.name}({','.join(format_number(p, digits) for p in self.params)})"


class Alphabet:
    """Names of an L-system's symbols and their one-character codes."""

    __slots__ = ("names", "index", "_text_table")

    def __init__(self, names: Sequence[str]):
        self.names: tuple[str, ...] = tuple(dict.fromkeys(names))
        self.index: dict[str, int] = {n: i for i, n in enumerate(self.names)}
        self._text_table: dict[int, str] | None = None

    def code(self, name: str) -> str:
        return chr(self.index[name])

    def name(self, code: str) -> str:
        return self.names[ord(code)]

    def __contains__(self, name: str) -> bool:
        return name in self.index

    def __len__(self) -> int:
        return len(self.names)

    def text_table(self) -> dict[int, str]:
        if self._text_table is None:
            self._text_table = {i: n + " " for i, n in enumerate(self.names)}
        return self._text_table


class Columns(NamedTuple):
    """A parametric word as arrays: ``codes[i]`` (the alphabet index), ``arity[i]`` (-1 for a module
    written without parentheses) and ``values[:arity[i], i]`` (float64, one contiguous row per parameter
    slot; slots past a module's arity are unused)."""

    codes: np.ndarray
    arity: np.ndarray
    values: np.ndarray


def columns_from_lists(codes: str, params: list | None, width: int, alphabet_size: int) -> Columns:
    """The columns of a word held as a code string and a parameter list (``width`` slots a module)."""
    n = len(codes)
    arr = (np.frombuffer(codes.encode("latin-1"), dtype=np.uint8) if alphabet_size <= 256
           else np.frombuffer(codes.encode("utf-32-le"), dtype=np.uint32).astype(np.int32))
    values = np.zeros((width, n), dtype=np.float64)
    if params is None:
        return Columns(arr, np.full(n, -1, dtype=np.int8), values)
    arity = np.fromiter((-1 if p is None else len(p) for p in params), dtype=np.int8, count=n)
    widest = int(arity.max(initial=0))
    if widest > width:
        width = widest
        values = np.zeros((width, n), dtype=np.float64)
    if width:
        for k in range(1, width + 1):
            rows = np.flatnonzero(arity == k)
            if len(rows):
                values[:k, rows] = np.array([params[i] for i in rows.tolist()], dtype=np.float64).reshape(-1, k).T
    return Columns(arr, arity, values)


def lists_from_columns(cols: Columns, alphabet_size: int) -> tuple[str, list]:
    """The code string and parameter list (tuples of Python floats, None) of a columnar word."""
    arr, arity, values = cols
    codes = (arr.astype(np.uint8).tobytes().decode("latin-1") if alphabet_size <= 256
             else arr.astype(np.uint32).tobytes().decode("utf-32-le"))
    n = len(arr)
    params: list = [None] * n
    for k in range(0, values.shape[0] + 1):
        rows = np.flatnonzero(arity == k)
        if not len(rows):
            continue
        if k == 0:
            for i in rows.tolist():
                params[i] = ()
            continue
        if k == 1:
            for i, v in zip(rows.tolist(), values[0, rows].tolist(), strict=True):
                params[i] = (v,)
            continue
        for i, row in zip(rows.tolist(), values[:k, rows].T.tolist(), strict=True):
            params[i] = tuple(row)
    return codes, params


class Word:
    """An immutable-by-convention sequence of modules; ``str()`` is the canonical text."""

    __slots__ = ("alphabet", "_codes", "_params", "_columns")

    def __init__(self, alphabet: Alphabet, codes: str | None, params: list | None = None,
                 columns: Columns | None = None):
        self.alphabet = alphabet
        self._codes = codes
        self._params = params
        self._columns = columns

    @classmethod
    def from_columns(cls, alphabet: Alphabet, columns: Columns) -> Word:
        """A parametric word held in columns (codes and parameters are made when first read)."""
        return cls(alphabet, None, None, columns)

    @property
    def codes(self) -> str:
        if self._codes is None:
            self._codes, self._params = lists_from_columns(self._columns, len(self.alphabet))
        return self._codes

    @property
    def params(self) -> list | None:
        if self._codes is None:
            self._codes, self._params = lists_from_columns(self._columns, len(self.alphabet))
        return self._params

    def columns(self, width: int) -> Columns:
        """This word's columns with at least ``width`` parameter slots (made once and kept)."""
        cols = self._columns
        if cols is None or cols.values.shape[0] < width:
            cols = columns_from_lists(self.codes, self._params, width, len(self.alphabet))
            self._columns = cols
        return cols

    @classmethod
    def from_modules(cls, alphabet: Alphabet, modules) -> Word:
        codes, params, any_params = [], [], False
        for m in modules:
            name, p = (m, None) if isinstance(m, str) else (m[0], m[1] if len(m) > 1 else None)
            codes.append(alphabet.code(name))
            params.append(tuple(p) if p is not None else None)
            any_params = any_params or p is not None
        return cls(alphabet, "".join(codes), params if any_params else None)

    def __len__(self) -> int:
        return len(self._codes) if self._codes is not None else len(self._columns.codes)

    def __getitem__(self, i: int) -> Module:
        return Module(self.alphabet.names[ord(self.codes[i])], self.params[i] if self.params is not None else None)

    def __iter__(self) -> Iterator[Module]:
        names = self.alphabet.names
        if self.params is None:
            for c in self.codes:
                yield Module(names[ord(c)])
        else:
            for c, p in zip(self.codes, self.params, strict=True):
                yield Module(names[ord(c)], p)

    def names(self) -> list[str]:
        names = self.alphabet.names
        return [names[ord(c)] for c in self.codes]

    def __eq__(self, other) -> bool:
        if isinstance(other, Word):
            return str(self) == str(other)
        if isinstance(other, str):
            return str(self) == other
        return NotImplemented

    def __hash__(self) -> int:
        return hash(str(self))

    def __str__(self) -> str:
        return self.text()

    def text(self, digits: int = DIGITS) -> str:
        """The canonical text with parameters to ``digits`` significant digits (``str()``: 6)."""
        if self.params is None:
            return self.codes.translate(self.alphabet.text_table())[:-1]
        return " ".join(m.text(digits) for m in self)

    def __repr__(self) -> str:
        text = str(self)
        return f"Word({text[:60]!r}{'...' if len(text) > 60 else ''}, {len(self)} modules)"

    def compact(self) -> str:
        """Modules joined without spaces (how the thesis prints short words: ``CGC``)."""
        return "".join(str(m) for m in self)
