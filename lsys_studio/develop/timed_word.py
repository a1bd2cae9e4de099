"""The word of a timed L-system at one time (thesis 8.2), and the keys that make its stochastic choices.

Shared by the derivation function (:mod:`.timed`) and the incremental development (:mod:`.timed_state`):
a :class:`TimedWord` is ``(code, params, birth, age0, death, key, flags)`` rows read through its system's
alphabet and terminal ages.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

from lsys_studio.develop.word import DIGITS, Word, format_number
from lsys_studio.lang.functions import FunctionError

if TYPE_CHECKING:
    from lsys_studio.develop.timed import TimedSystem

__all__ = ["TimedWord", "TimedModule", "EPSILON", "SHOWN", "BY_STEP", "mix_key", "key_uniform"]

EPSILON = 1e-9  # MIN_CHANGE_EPSILON (8.5.2.8): changes this close together happen in parallel
_MASK = (1 << 64) - 1
_RUNTIME_ERRORS = (ZeroDivisionError, FunctionError, OverflowError, ValueError, TypeError)
SHOWN, BY_STEP = 1, 2  # module flags: print with its age; born by an untimed derivation step


def mix_key(x: int) -> int:
    """splitmix64 finaliser: a module instance's key from its parent's (same in numpy, see timed_state)."""
    x = (x + 0x9E3779B97F4A7C15) & _MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK
    return x ^ (x >> 31)


def key_uniform(key: int) -> float:
    """A uniform number in [0, 1) drawn from a key (the module's stochastic choice)."""
    return (mix_key(key ^ 0x5DEECE66D) >> 11) * (1.0 / 9007199254740992.0)


class TimedModule(NamedTuple):
    """A module of the word at some time: symbol, parameters, current age, terminal age (inf: never dies)."""

    name: str
    params: tuple[float, ...] | None
    age: float
    terminal: float
    birth: float
    timed: bool

    def __str__(self) -> str:
        return self.text()

    def text(self, digits: int = DIGITS) -> str:
        """The module as printed, parameters and age to ``digits`` significant digits."""
        body = self.name if self.params is None else \
            f"{self.name}({','.join(format_number(p, digits) for p in self.params)})"
        return f"({body}, {format_number(self.age, digits)})" if self.timed else body


class TimedWord:
    """The word at global time ``t``: modules with their ages; ``str`` prints ``(A(-1), 0.5) (B(1), 0.5)``."""

    def __init__(self, system: TimedSystem, modules: list, t: float):
        self.system = system
        self.raw = modules  # (code, params, birth, age0, death, key, flags)
        self.t = t

    def __len__(self) -> int:
        return len(self.raw)

    def __iter__(self):
        names = self.system.alphabet.names
        terminal = self.system.terminal_age
        t = self.t
        for code, params, birth, age0, _death, _key, flags in self.raw:
            yield TimedModule(names[code], params, age0 + (t - birth),
                              terminal(code, len(params) if params else 0), birth, bool(flags & SHOWN))

    def modules(self) -> list[TimedModule]:
        return list(self)

    def __str__(self) -> str:
        return self.text()

    def text(self, digits: int = DIGITS) -> str:
        """The word as printed, numbers to ``digits`` significant digits (``str()``: 6)."""
        return " ".join(m.text(digits) for m in self)

    def __eq__(self, other) -> bool:
        return str(self) == str(other) if isinstance(other, TimedWord | str) else NotImplemented

    def __repr__(self) -> str:
        text = str(self)
        return f"TimedWord(t={self.t:g}, {text[:60]!r}{'...' if len(text) > 60 else ''})"

    def word(self) -> Word:
        """The plain word (no ages), for players and the discrete tools."""
        return Word.from_modules(self.system.alphabet, [(m.name, m.params) for m in self])
