"""The one choice of rewriting engine for an ``.lsys`` model, in plain code.

Models are data (:mod:`lsys_studio.lang`) and know no engine; this module decides which engine develops
one: hierarchical (11.5.5) when a successor or the axiom instantiates a block, music context (11.6.3)
when a production matches what sounds or was played, else the core parallel rewriter (chapter 5).
Timed models (8.2) develop in continuous time through :func:`timed_system`.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Iterator
from typing import Protocol

from lsys_studio.develop.context import ContextLSystem, compile_with_context
from lsys_studio.develop.discrete import CompiledLSystem, compile_lsystem
from lsys_studio.develop.hierarchical import HierarchicalLSystem, compile_hierarchical
from lsys_studio.develop.timed import TimedSystem
from lsys_studio.develop.word import Word
from lsys_studio.lang.lsystem_model import LSystem

__all__ = ["RewritingSystem", "compile_model", "derive", "derivation", "timed_system"]


class RewritingSystem(Protocol):
    """What every compiled discrete engine offers: mu_n and the sequence mu_0 ... mu_n."""

    def derive(self, n: int, seed: int | None = None) -> Word: ...

    def derivation(self, n: int, seed: int | None = None) -> Iterator[Word]: ...


#: A compiled discrete engine: what :func:`compile_model` returns.
Engine = CompiledLSystem | ContextLSystem | HierarchicalLSystem


def compile_model(model: LSystem, size_limit: int | None = None, work_limit: int | None = None) -> Engine:
    """The discrete rewriting engine that develops ``model`` (see the module docstring for the order).
    ``size_limit`` bounds one word (modules), ``work_limit`` a whole derivation (:mod:`.budget`)."""
    if model.is_hierarchical:
        return compile_hierarchical(model, size_limit, work_limit)
    if model.has_music_context:
        return compile_with_context(model, size_limit, work_limit)
    return compile_lsystem(model, size_limit, work_limit)


def timed_system(model: LSystem, size_limit: int | None = None, work_limit: int | None = None) -> TimedSystem:
    """The timed system (thesis 8.2, 8.5): the word at any time ``t`` and incremental development."""
    return TimedSystem(model, size_limit, work_limit=work_limit)


_COMPILED: OrderedDict[tuple[int, int | None, int | None], tuple[LSystem, Engine]] = OrderedDict()
_LOCK = threading.RLock()
_KEEP = 4  # compiled engines kept for derive() (models are frozen data: the same object, the same engine)


def _compiled(model: LSystem, size_limit: int | None, work_limit: int | None) -> Engine:
    """The engine compiled for this very model object and limits, kept for the last few models."""
    key = (id(model), size_limit, work_limit)
    hit = _COMPILED.get(key)
    if hit is not None and hit[0] is model:
        _COMPILED.move_to_end(key)
        return hit[1]
    engine = compile_model(model, size_limit, work_limit)
    _COMPILED[key] = (model, engine)
    while len(_COMPILED) > _KEEP:
        _COMPILED.popitem(last=False)
    return engine


def derive(model: LSystem, n: int, seed: int | None = None, size_limit: int | None = None,
           work_limit: int | None = None) -> Word:
    """The word mu_n after ``n`` parallel rewriting steps from the axiom. Called again on the same model,
    it reuses the compiled engine (and what that engine keeps: the axiom word, the last word derived)."""
    with _LOCK:  # a kept engine is shared: one derivation at a time (its generator is its state)
        return _compiled(model, size_limit, work_limit).derive(n, seed)


def derivation(model: LSystem, n: int, seed: int | None = None, size_limit: int | None = None,
               work_limit: int | None = None) -> list[Word]:
    """The developmental sequence mu_0 ... mu_n as a list of words."""
    return list(compile_model(model, size_limit, work_limit).derivation(n, seed))
