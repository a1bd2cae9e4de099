"""Performances packed into columns for the trip from a worker process to the caller.

Pickling tens of thousands of event objects costs more than developing them, so a worker sends each event
type as columns (numbers as numpy arrays, repeated strings as a table and indices) and the caller rebuilds
the :class:`~lsys_studio.music.events.Performance` only when it is asked for; a piano-roll thumbnail reads
the note columns directly. Unpacking gives back exactly the events that were packed, in the same order.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from lsys_studio.music.events import Note, Performance

__all__ = ["PackedPerformance", "pack_performance", "roll_of", "ROLL_DTYPE"]

#: One row per note: what a piano-roll thumbnail draws.
ROLL_DTYPE = np.dtype([("start", "f8"), ("duration", "f8"), ("pitch", "i2"), ("velocity", "i2"), ("channel", "i2")])


def _column(values: list):
    kinds = {type(v) for v in values}
    if kinds == {float}:
        return ("f", np.array(values, dtype=np.float64))
    if kinds == {int}:
        return ("i", np.array(values, dtype=np.int64))
    if kinds <= {str, type(None)}:
        table = list(dict.fromkeys(values))
        index = {v: i for i, v in enumerate(table)}
        return ("s", table, np.array([index[v] for v in values], dtype=np.int32))
    return ("o", values)


def _values(col) -> list:
    if col[0] in ("f", "i"):
        return col[1].tolist()
    if col[0] == "s":
        table = col[1]
        return [table[i] for i in col[2].tolist()]
    return col[1]


@dataclass(frozen=True)
class PackedPerformance:
    """A Performance as columns: per event type, its positions in the event order and one column per field."""

    title: str
    players: tuple
    composer: str
    count: int
    groups: tuple  # (event class, field names, positions array, columns)

    def unpack(self) -> Performance:
        events: list = [None] * self.count
        for cls, names, positions, columns in self.groups:
            rows = zip(*(_values(c) for c in columns), strict=True)
            for pos, row in zip(positions.tolist(), rows, strict=True):
                events[pos] = cls(**dict(zip(names, row, strict=True)))
        return Performance(tuple(events), self.title, self.players, self.composer)

    def roll(self) -> np.ndarray:
        """The notes as a :data:`ROLL_DTYPE` array, without rebuilding any event object."""
        for cls, names, _positions, columns in self.groups:
            if cls is Note:
                col = dict(zip(names, columns, strict=True))
                out = np.zeros(len(col["pitch"][1]), ROLL_DTYPE)
                for key, name in (("start", "start_beats"), ("duration", "duration_beats"), ("pitch", "pitch"),
                                  ("velocity", "velocity"), ("channel", "channel")):
                    out[key] = _values(col[name])
                return out
        return np.zeros(0, ROLL_DTYPE)


def pack_performance(perf: Performance) -> PackedPerformance:
    by_type: dict[type, list[int]] = {}
    for i, e in enumerate(perf.events):
        by_type.setdefault(type(e), []).append(i)
    groups = []
    for cls, positions in by_type.items():
        names = tuple(f.name for f in fields(cls) if f.init)
        columns = tuple(_column([getattr(perf.events[i], n) for i in positions]) for n in names)
        groups.append((cls, names, np.array(positions, dtype=np.int64), columns))
    return PackedPerformance(perf.title, tuple(perf.players), perf.composer, len(perf.events), tuple(groups))


def roll_of(perf: Performance) -> np.ndarray:
    """The notes of an unpacked Performance as a :data:`ROLL_DTYPE` array."""
    notes = perf.notes()
    out = np.zeros(len(notes), ROLL_DTYPE)
    if notes:
        out["start"] = [n.start_beats for n in notes]
        out["duration"] = [n.duration_beats for n in notes]
        out["pitch"] = [n.pitch for n in notes]
        out["velocity"] = [n.velocity for n in notes]
        out["channel"] = [n.channel for n in notes]
    return out

