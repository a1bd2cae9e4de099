"""Words of modules, stored compactly: one character per module plus a parallel parameter list.

Each symbol of an L-system's (closed) alphabet gets one character code, so a 10-million-module
D0L word is a 10 MB ``str`` and a derivation step is ``str.translate``. Parameters live in a list
beside it (``None`` for a module without parentheses); a word with no parameters at all has
``params is None``.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import NamedTuple

__all__ = ["Alphabet", "Module", "Word", "format_number", "DIGITS", "MAX_DIGITS"]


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


class Word:
    """An immutable-by-convention sequence of modules; ``str()`` is the canonical text."""

    __slots__ = ("alphabet", "codes", "params")

    def __init__(self, alphabet: Alphabet, codes: str, params: list | None = None):
        self.alphabet = alphabet
        self.codes = codes
        self.params = params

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
        return len(self.codes)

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
