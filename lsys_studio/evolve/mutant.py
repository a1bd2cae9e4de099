"""A mutant and the one retry-until-valid loop every mutation and crossover runs (thesis 10.3, 10.7.3).

An operator draws a child; the child is printed and parsed back (the parser and checker decide whether it
is a valid program); a child that does not parse, or (for a mutation) equals its parent, is thrown away and
another drawn, up to a bounded number of attempts.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from lsys_studio.errors import LSysError, SourceError

__all__ = ["Mutant", "MutationError", "RoundTripError", "first_valid"]


class MutationError(LSysError):
    """No valid mutant could be made (every attempt gave a program that does not parse)."""


class RoundTripError(LSysError):
    """A model's printed text does not parse back to a model printing the same text (a printer bug)."""


@dataclass(frozen=True)
class Mutant:
    """A valid child genotype: the re-parsed model, its canonical text, and what was done to make it."""

    model: object
    text: str
    operations: tuple[str, ...]
    attempts: int = 1


def first_valid(draw: Callable[[], tuple[Any, Sequence[str]]], validate: Callable[[Any], tuple[object, str]], *,
                attempts: int, failure: str, parent_text: str | None = None) -> Mutant:
    """The first child from ``draw()`` (a child and the log of what made it) that ``validate`` (print, parse
    back, print again) accepts; with ``parent_text`` a child printing as its parent does not count.

    A printer bug (:class:`RoundTripError`) is raised at once; after ``attempts`` rejected children a
    :class:`MutationError` says ``failure`` (for a mutation, with the three commonest reasons)."""
    reasons: Counter[str] = Counter()
    for attempt in range(1, attempts + 1):
        child, log = draw()
        try:
            parsed, text = validate(child)
        except RoundTripError:
            raise
        except SourceError as exc:
            reasons[exc.message] += 1
            continue
        if parent_text is not None and text == parent_text:
            reasons["no change"] += 1
            continue
        return Mutant(parsed, text, tuple(log), attempt)
    detail = "; ".join(f"{n}x {r}" for r, n in reasons.most_common(3))
    raise MutationError(f"{failure} in {attempts} attempts" + (f" ({detail})" if parent_text is not None else ""))
