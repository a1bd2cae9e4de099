"""Hearing a population by pointing at it (thesis 11.8): each child's share of the mix grows as the pointer
nears its icon, and only that child is heard when the pointer is on it.

:func:`proximity_weights` turns a pointer position and the icons' rectangles into shares; :class:`AuditionMix`
is a :class:`~lsys_studio.develop.protocol.Development` that loops every child's notes together, each note's
velocity scaled by its child's share relative to the largest share at the moment it is played (shares may
change at any time, from any thread). Children whose share falls below ``floor`` of the largest are silent.
Only notes are mixed; tempo is the first child's.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from collections.abc import Sequence
from dataclasses import replace

from lsys_studio.errors import UsageError
from lsys_studio.music.events import Note, Performance, PlayerInfo

__all__ = ["proximity_weights", "AuditionMix", "DEFAULT_REACH"]

DEFAULT_REACH = 1.5  # beyond this many icon sizes from an icon, a child is not heard at all


def _distance(px: float, py: float, rect: tuple[float, float, float, float]) -> float:
    x, y, w, h = rect
    dx = max(x - px, 0.0, px - (x + w))
    dy = max(y - py, 0.0, py - (y + h))
    return math.hypot(dx, dy)


def proximity_weights(pointer: tuple[float, float], rects: Sequence[tuple[float, float, float, float]], *,
                      reach: float = DEFAULT_REACH, power: float = 2.0) -> list[float]:
    """Shares (summing to 1, or all 0 when no icon is within reach) of the children whose icons are ``rects``
    ``(x, y, width, height)``: the icon under the pointer takes everything; otherwise a share falls off as
    ``(1 - d / reach) ** power / d ** power`` with the distance ``d`` to the icon's edge in icon sizes."""
    px, py = pointer
    if not rects:
        return []
    for i, r in enumerate(rects):
        if _distance(px, py, r) == 0.0:
            return [1.0 if j == i else 0.0 for j in range(len(rects))]
    raw = []
    for r in rects:
        size = max(math.sqrt(max(r[2], 1e-9) * max(r[3], 1e-9)), 1e-9)
        d = _distance(px, py, r) / size
        raw.append(0.0 if d >= reach else ((1.0 - d / reach) / d) ** power)
    total = math.fsum(raw)
    return [w / total for w in raw] if total > 0 else [0.0] * len(rects)


class AuditionMix:
    """Every child's notes looping together, weighted by :meth:`set_weights` (a Development for the Conductor).

    ``loop_beats`` defaults to the longest child's length rounded up to a whole beat."""

    def __init__(self, performances: Sequence[Performance], *, loop_beats: float | None = None,
                 floor: float = 0.1):
        if not performances:
            raise UsageError("nothing to audition: no children")
        self.performances = tuple(performances)
        self._notes = [sorted(p.notes(), key=lambda n: n.start_beats) for p in self.performances]
        self._starts = [[n.start_beats for n in notes] for notes in self._notes]
        longest = max((p.end_beats for p in self.performances), default=0.0)
        self.loop_beats = float(loop_beats) if loop_beats else max(1.0, math.ceil(longest - 1e-9))
        self.floor = floor
        self._weights: tuple[float, ...] = tuple(1.0 / len(performances) for _ in performances)
        self._now = 0.0

    # ---- the mix
    @property
    def weights(self) -> tuple[float, ...]:
        return self._weights

    def set_weights(self, weights: Sequence[float]) -> None:
        """New shares (one per child); takes effect for the notes played from now on."""
        if len(weights) != len(self.performances):
            raise UsageError(f"{len(self.performances)} children, {len(weights)} weights")
        self._weights = tuple(float(w) for w in weights)  # one assignment: safe across threads

    def solo(self, index: int) -> None:
        self.set_weights([1.0 if i == index else 0.0 for i in range(len(self.performances))])

    # ---- the Development protocol
    def reset(self) -> None:
        self._now = 0.0

    def advance(self, t_beats: float) -> list:
        start, end = self._now, float(t_beats)
        self._now = max(self._now, end)
        if end <= start:
            return []
        weights = self._weights
        top = max(weights, default=0.0)
        if top <= 0:
            return []
        gains = [w / top if w / top >= self.floor else 0.0 for w in weights]
        L = self.loop_beats
        out: list[Note] = []
        for k in range(int(start // L), int(math.ceil(end / L))):
            base = k * L
            lo, hi = max(start - base, 0.0), min(end - base, L)
            if lo >= hi:
                continue
            for notes, starts, gain in zip(self._notes, self._starts, gains, strict=True):
                if gain <= 0:
                    continue
                for n in notes[bisect_left(starts, lo):bisect_left(starts, hi)]:
                    velocity = max(1, min(127, round(n.velocity * gain)))
                    out.append(replace(n, start_beats=n.start_beats + base, velocity=velocity))
        out.sort(key=lambda n: n.start_beats)
        return out

    @property
    def now_beats(self) -> float:
        return self._now

    @property
    def end_beats(self) -> None:
        return None  # loops until stopped

    def players(self) -> tuple[PlayerInfo, ...]:
        seen: dict[str, PlayerInfo] = {}
        for p in self.performances:
            for info in p.players:
                seen.setdefault(info.name, info)
        return tuple(seen.values())

    def snapshot(self):
        return self._now

    def restore(self, snapshot) -> None:
        self._now = float(snapshot)
