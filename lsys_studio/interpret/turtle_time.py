"""Geometry of a timed L-system at any global time t (thesis 8.2.1 and 8.3), for animated views.

At time t the word is D(axiom, t); each module whose symbol has a development function
``g_A(params, age, T)`` gives the turtle its parameters scaled by g (8.4), and each '%' restores the
position and frame it had at its birth (8.3). The birth frame is found by interpreting the word just
after the '%' was born, so the result at t does not depend on which times were looked at before
(seeking backwards or jumping ahead gives the same picture as playing through).
"""

from __future__ import annotations

import math
from collections.abc import Hashable

import numpy as np

from lsys_studio.develop.engines import timed_system
from lsys_studio.interpret.turtle import Turtle
from lsys_studio.lang.expr import evaluate

__all__ = ["TurtleAnimation", "development_scales"]

_AFTER_BIRTH = 10  # a '%' is read this many development epsilons after its birth: it is in the word by then


def development_scales(system, timed_word) -> np.ndarray | None:
    """One factor g_s per module of ``timed_word`` (1 where the symbol has no development function);
    None when the system has no development functions."""
    if not system.development:
        return None
    names = system.model.settings_dict
    out = np.ones(len(timed_word))
    for i, m in enumerate(timed_word):
        g = system.development.get(system.code[m.name])
        if g is None:
            continue
        bindings = dict(names)
        bindings.update(zip(g.params, m.params or (), strict=False))
        bindings[g.age], bindings[g.terminal] = m.age, m.terminal
        out[i] = float(evaluate(g.expr, bindings, system.env))
    return out


class TurtleAnimation:
    """The turtle geometry of a timed system at any time: ``frame(t)``."""

    def __init__(self, model, turtle: Turtle | None = None, seed: int | None = None,
                 size_limit: int | None = None):
        self.model = model
        self.system = timed_system(model, size_limit)
        self.turtle = turtle or Turtle.for_model(model)
        self.seed = seed
        self._detached: dict[Hashable, tuple] = {}  # '%' instance key -> (position, quaternion) at birth

    def _interpret(self, timed_word, detached: dict, links: bool = False):
        word = timed_word.word()
        keys = [raw[5] for raw in timed_word.raw]
        return self.turtle.interpret(word, scale=development_scales(self.system, timed_word), ids=keys,
                                     detached=detached, links=links)

    def frame(self, t: float, links: bool = False):
        """The geometry at global time ``t`` (``links``: see :meth:`Turtle.interpret`)."""
        tw = self.system.word_at(t, self.seed)
        self._learn_births(tw)
        return self._interpret(tw, self._detached, links)

    def _learn_births(self, tw, before: float = math.inf) -> None:
        """Store the birth frame of every '%' in ``tw`` born before ``before`` that is not known yet,
        oldest first (an older '%' can move everything after it, so it must be known first)."""
        commands = self.turtle.tables(tw.system.alphabet).commands
        pending = sorted({(raw[2], raw[5]) for raw in tw.raw
                          if commands[raw[0]] is not None and commands[raw[0]].action == "detach"
                          and raw[5] not in self._detached and raw[2] < before}, key=lambda bk: bk[0])
        for birth, key in pending:
            if key in self._detached:
                continue
            earlier = self.system.word_at(birth + _AFTER_BIRTH * self.system.epsilon, self.seed)
            self._learn_births(earlier, birth)
            self._interpret(earlier, self._detached)  # stores each '%' it reads for the first time
