"""Dynamics: the one table between MIDI velocity and the marks a score writes (ppp ... fff).

Each mark stands for the velocity beside it (the values notation programs play them at); a velocity is
written as the mark whose value is nearest (a tie goes to the softer mark). The loudness the notation
passes read is the note's velocity scaled by the expression controller (CC 11) in force: 100 at
expression 127 is mf, at expression 64 it is p.
"""

from __future__ import annotations

import functools

__all__ = ["DYNAMIC_MARKS", "mark_for", "velocity_for", "loudness"]

#: (mark, velocity), softest first.
DYNAMIC_MARKS: tuple[tuple[str, int], ...] = (
    ("ppp", 16), ("pp", 33), ("p", 49), ("mp", 64), ("mf", 80), ("f", 96), ("ff", 112), ("fff", 127),
)
_VALUES = dict(DYNAMIC_MARKS)


@functools.lru_cache(maxsize=4096)  # a piece has few distinct loudnesses; the notation pass asks for each note
def mark_for(velocity: float) -> str:
    """The mark written for a (possibly expression-scaled) velocity 0-127."""
    return min(DYNAMIC_MARKS, key=lambda m: (abs(m[1] - velocity), m[1]))[0]


def velocity_for(mark: str) -> int:
    """The velocity a mark stands for (``velocity_for("mf") == 80``)."""
    return _VALUES[mark]


def loudness(velocity: int, expression: int = 127) -> float:
    """What a dynamic mark is chosen from: velocity scaled by expression (CC 11, 127 = no change)."""
    return velocity * expression / 127
