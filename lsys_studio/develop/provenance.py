"""Provenance of modules: which production (or the axiom) made each module of a derived word, and when.

A traced rewriting step (:meth:`CompiledLSystem.step_traced`) gives a :class:`Trace`: for each module of
the new word its parent's index in the old word and the production that rewrote the parent (None when
the parent was copied unchanged). :class:`Provenance` chains traces over a derivation, so a module
copied through several steps still names the production that first made it. Inside a hierarchical
L-system (11.5.5) a module made by one of an ``lsystem`` block's productions (or its axiom) is made by a
:class:`Maker`, so its note names the block too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lsys_studio.lang.lsystem_model import LSystem, Production, word_text

__all__ = ["Trace", "Maker", "Provenance", "made_text"]


@dataclass(frozen=True, slots=True, eq=False)
class Maker:
    """A production of the ``lsystem`` block ``system`` (its axiom when ``production`` is None); one object
    per block and production, since provenance tells makers apart by identity."""

    system: str
    model: LSystem = field(repr=False)
    production: Production | None


@dataclass(frozen=True, slots=True)
class Trace:
    """One step's origins, parallel to the new word: parent index and production (None: copied)."""

    parents: list[int]
    productions: list[Production | Maker | None]

    def then(self, later: Trace) -> Trace:
        """The trace of this step followed by ``later``: parents in this step's old word, and the latest maker."""
        parents, made_by = self.parents, self.productions
        return Trace([parents[p] for p in later.parents],
                     [made_by[p] if m is None else m for p, m in zip(later.parents, later.productions, strict=True)])


def made_text(model: LSystem, production: Production | None, made_step: int, step: int) -> str:
    """A note's ``source``: ``"B(x) -> A(x + 1) B(x) · line 7 · step 3"``; the axiom is ``"axiom: … · line 2 ·
    step 3"``; ``(made at step j)`` is added when the module was made before the word being played."""
    return _made(model, production) + _when(made_step, step)


def _made(model: LSystem, production: Production | Maker | None) -> str:
    if isinstance(production, Maker):
        return f"{production.system}: {_made(production.model, production.production)}"
    if production is None:
        first = model.axiom[0] if model.axiom else None
        what, line = f"axiom: {word_text(model.axiom)}", first.line if first is not None else 0
    else:
        what, line = production.to_text().rstrip(";").rstrip(), production.line
    return f"{what} · line {line}" if line else what


def _when(made_step: int, step: int) -> str:
    return f" · step {step}" + (f" (made at step {made_step})" if made_step != step else "")


class Provenance:
    """For each module of the current word, the index of its maker in :attr:`makers`: (production or None
    for the axiom, the step that made it). ``start`` gives mu_0's makers when they are not all the axiom
    (a hierarchical axiom holds blocks' axioms)."""

    __slots__ = ("model", "ids", "makers", "_index", "_texts")

    def __init__(self, model: LSystem, length: int, start: list[Maker | None] | None = None):
        self.model = model
        self.makers: list[tuple[Production | Maker | None, int]] = [(None, 0)]
        self._index: dict[tuple[int, int], int] = {(id(None), 0): 0}
        self.ids: list[int] = [0] * length
        self._texts: dict[int, str] = {}  # id(production) -> what and line
        if start is not None:
            self.advance(Trace(list(range(length)), start), 0)

    def advance(self, trace: Trace, step: int) -> None:
        """Follow one traced step ``step`` (mu_(step-1) => mu_step)."""
        old = self.ids
        index, makers = self._index, self.makers
        by_production: dict[int, int] = {}  # id(production) -> maker index, for this step
        ids = []
        append = ids.append
        for parent, production in zip(trace.parents, trace.productions, strict=True):
            if production is None:
                append(old[parent])
                continue
            k = by_production.get(id(production))
            if k is None:
                key = (id(production), step)
                k = index.get(key)
                if k is None:
                    k = index[key] = len(makers)
                    makers.append((production, step))
                by_production[id(production)] = k
            append(k)
        self.ids = ids

    def sources(self, step: int) -> list[str]:
        """One ``source`` text per module of the current word, played as derivation step ``step``."""
        texts = {}
        for k in dict.fromkeys(self.ids):
            production, made = self.makers[k]
            what = self._texts.get(id(production))
            if what is None:
                what = self._texts[id(production)] = _made(self.model, production)
            texts[k] = what + _when(made, step)
        return [texts[k] for k in self.ids]

    def copy(self) -> Provenance:
        new = Provenance.__new__(Provenance)
        new.model, new.ids, new.makers, new._index = self.model, list(self.ids), list(self.makers), dict(self._index)
        new._texts = self._texts
        return new
