"""Instance cells (thesis 9.2.1-9.2.2): a master, its own state, and the status lifecycle.

A cell's status only moves forward, dormant -> birth -> alive -> dead; it ages only while alive
(``age`` is the time since birth, frozen at death). A system cell also owns a pool and the
``chain`` that maps each enclosing system's path to that system's state, which is what the cells
inside it read as their enclosing scope.
"""

from __future__ import annotations

from copy import deepcopy
from enum import IntEnum
from operator import attrgetter

__all__ = ["Status", "Cell", "StatusError"]


class Status(IntEnum):
    DORMANT = 1
    BIRTH = 2
    ALIVE = 3
    DEAD = 4


class StatusError(RuntimeError):
    """A status may only move forward (dormant -> birth -> alive -> dead)."""


class Cell:
    """One instance: ``master`` (its module, system or command), state ``s`` (a list of slots), birth and
    death times, the pool it lives in and its index there, the enclosing systems' state ``E``."""

    __slots__ = ("master", "s", "birth", "death", "status", "uid", "pool", "index", "E", "K", "rates",
                 "sub", "chain", "parent", "history")

    def __init__(self, master, uid: int, parent=None):
        self.master = master
        self.uid = uid
        self.s: list = []
        self.birth = 0.0
        self.death: float | None = None
        self.status = Status.DORMANT
        self.pool = None
        self.index = 0
        self.E: tuple = ()
        self.K: tuple = ()
        self.rates: list = []
        self.sub = None  # a system's own pool
        self.chain: dict | None = None
        self.parent = parent  # the system cell whose pool holds this cell
        self.history: list | None = None  # statuses, when a test asks for them

    def set_status(self, status: Status) -> None:
        if status <= self.status:
            raise StatusError(f"cell {self.name} cannot go from {self.status.name.lower()} to "
                              f"{status.name.lower()}")
        self.status = status
        if self.history is not None:
            self.history.append(status)

    @property
    def name(self) -> str:
        return self.master.display

    @property
    def alive(self) -> bool:
        return self.status == Status.ALIVE

    def age_at(self, t: float) -> float:
        """Age at time ``t``: 0 before birth, growing while alive, frozen from death."""
        if self.status < Status.BIRTH:
            return 0.0
        end = self.death if self.death is not None else t
        return max(0.0, min(t, end) - self.birth)

    def params(self) -> tuple:
        """Public parameter values (vectors as triples), as the cell was written with them."""
        m = self.master
        if m.is_command:
            return tuple(self.s)
        out = []
        for _name, slots in m.param_slots:
            vals = [self.s[i] for i in slots]
            out.append(tuple(vals) if len(vals) > 1 else vals[0])
        return tuple(out)

    def state(self) -> dict:
        """Every named state variable and its value (vectors as triples)."""
        m = self.master
        if m.is_command:
            return {f"{i}": v for i, v in enumerate(self.s)}
        out = {}
        for name, typ in m.types.items():
            if typ == "vector":
                out[name] = tuple(self.s[m.slots[f"{name}.{c}"]] for c in "xyz")
            else:
                out[name] = self.s[m.slots[name]]
        return out

    def __repr__(self) -> str:
        return f"<cell {self.name}#{self.uid} {self.status.name.lower()}>"

    def __deepcopy__(self, memo):
        """A world's snapshot copies every cell (16 384 in a 128 x 128 grid): its slots are copied by
        :func:`_copy` (the same result as ``deepcopy``, memo included, without its general machinery for
        the plain numbers and lists most slots hold); the master is shared."""
        new = Cell.__new__(Cell)
        memo[id(self)] = new
        new.master = self.master
        for k, v in zip(_COPIED, _values(self), strict=True):
            setattr(new, k, v if type(v) in _ATOMIC else _copy(v, memo))
        return new


_ATOMIC = frozenset({int, float, bool, str, type(None), Status})  # what deepcopy returns as itself
_COPIED = tuple(k for k in Cell.__slots__ if k != "master")
_values = attrgetter(*_COPIED)  # every copied slot's value in one call


def _copy(v, memo: dict):
    """``deepcopy(v, memo)``, quicker for numbers and lists and tuples (a list is entered in the memo
    before its items are copied, a tuple whose items are all their own copies is itself, as deepcopy
    does); anything else goes to deepcopy. The originals outlive the copy (they are the world being
    snapshotted), so deepcopy's keep-alive list is not needed for them."""
    t = type(v)
    if t in _ATOMIC:
        return v
    if t is list:
        y = memo.get(id(v))
        if y is None:
            y = memo[id(v)] = []
            y.extend([x if type(x) in _ATOMIC else _copy(x, memo) for x in v])
        return y
    if t is tuple:
        y = memo.get(id(v))
        if y is None:
            items = [x if type(x) in _ATOMIC else _copy(x, memo) for x in v]
            y = v if all(a is b for a, b in zip(items, v, strict=True)) else tuple(items)
            if y is not v:
                memo[id(v)] = y
        return y
    return deepcopy(v, memo)
