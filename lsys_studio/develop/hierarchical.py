"""Hierarchical L-systems (thesis 11.5.5, Figure 11-3): a successor may hold a whole L-system.

A module in an axiom or successor that names an ``lsystem B(x, ...) { ... }`` block of the file is an
*instance* of that grammar: it starts at B's axiom, with B's parameters bound to the values written
(``B(64)``), and from then on develops by B's own productions, independently of the grammar around it,
at B's own rate (``set rate = 2;`` inside the block: two of B's steps per step of the system holding it;
``1/2``: one every other step). An instance may itself instantiate blocks, passing them parameters, to
any depth. No production may rewrite a block's name, so an instance lives as long as the word holding
it keeps it (copied from step to step).

The word a player hears is the *flattened* word: each instance replaced, in place, by its own current
word (recursively). Every random draw comes from the top system's generator, and each word carries the
whole tree of instances (:class:`HierarchicalWord`), so a step depends on the word alone.
:meth:`HierarchicalLSystem.step_traced` also says which production of which block made each module of
the flattened word (:mod:`.provenance`).

Bad hierarchies stop with a located error, never a bare exception: blocks whose axioms hold each other
(they could never finish starting; :func:`~lsys_studio.lang.development_syntax.axiom_cycle`) when the
file is checked, and again at compile time; instances nested deeper than :data:`MAX_NESTING`,
or more than :data:`MAX_INNER_STEPS` instance steps in one step of the top system (a runaway ``rate``),
with :class:`~lsys_studio.errors.GrowthLimitError`; arithmetic failing in a bound block's axiom with
:class:`~lsys_studio.errors.EvaluationError`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, replace

from lsys_studio.develop.budget import HIERARCHICAL_MODULE_COST, WorkBudget, bounded
from lsys_studio.develop.context import compile_with_context
from lsys_studio.develop.discrete import _diag, compile_lsystem
from lsys_studio.develop.provenance import Maker, Trace
from lsys_studio.develop.word import Alphabet, Word
from lsys_studio.errors import EvaluationError, GrowthLimitError, SourceError
from lsys_studio.lang.development_syntax import axiom_cycle
from lsys_studio.lang.expr import Num, evaluate
from lsys_studio.lang.functions import RUNTIME_ERRORS
from lsys_studio.lang.lsystem_model import LSystem, ModuleTemplate

__all__ = ["HierarchicalLSystem", "HierarchicalWord", "Instance", "compile_hierarchical", "RATE_SETTING",
           "MAX_NESTING", "MAX_INNER_STEPS"]

RATE_SETTING = "rate"
MAX_NESTING = 64  # instances inside instances, at most this deep
MAX_INNER_STEPS = 100_000  # rewriting steps of all instances together in one step of the top system
_ID = "\x00instance"  # hidden first parameter of an instance module: its id in the holder's table


@dataclass(frozen=True, slots=True)
class Instance:
    """One running copy of a block: its name, bound parameters, current word and how far it has got."""

    name: str
    args: tuple[float, ...]
    word: HierarchicalWord
    steps: int = 0
    born_at: int = 0  # the holder's step at which it appeared


class HierarchicalWord(Word):
    """The flattened word, plus ``own`` (the holder's word, instances as id-carrying modules) and
    ``instances`` (id -> :class:`Instance`)."""

    __slots__ = ("own", "instances", "level_steps")

    def __init__(self, alphabet, codes, params=None, own: Word | None = None, instances=None, level_steps: int = 0):
        super().__init__(alphabet, codes, params)
        self.own = own
        self.instances: dict[int, Instance] = instances or {}
        self.level_steps = level_steps


def _tag(t: ModuleTemplate, names: set[str]) -> ModuleTemplate:
    if t.name not in names:
        return t
    return replace(t, args=(Num(t.line, t.column, -1.0), *(t.args or ())))


def _with_ids(model: LSystem, names: set[str]) -> LSystem:
    """The model with each block module given a hidden first parameter (-1 until it is an instance)."""
    def pats(ps):
        return tuple(replace(p, params=(_ID, *(p.params or ()))) if p.name in names else p for p in ps)

    prods = []
    for p in model.productions:
        prods.append(replace(p, successor=tuple(_tag(t, names) for t in p.successor), left=pats(p.left),
                             right=pats(p.right)))
    return model.with_changes(axiom=tuple(_tag(t, names) for t in model.axiom), productions=tuple(prods),
                              subsystems=())


def _all_names(model: LSystem) -> list[str]:
    names = [t.name for t in model.axiom]
    for p in model.productions:
        names += [q.name for q in (*p.left, p.strict, *p.right, *p.chord)]
        names += [t.name for t in p.successor]
    for base, aliases in model.equiv:
        names += [base, *aliases]
    return names


def _templates(model: LSystem) -> list[ModuleTemplate]:
    return [*model.axiom, *(t for p in model.productions for t in p.successor)]


class _Level:
    """A grammar ready to run as a holder of instances (the top system, or one bound block). ``origin``
    maps each engine production (written with hidden ids) to its maker: the production as written, or
    the block's :class:`Maker` for it (``makers``: id of the written production -> Maker)."""

    def __init__(self, model: LSystem, names: set[str], size_limit: int, makers: dict[int, Maker] | None = None):
        self.model = model
        ided = _with_ids(model, names)
        # a level holds no blocks of its own (_with_ids drops them): context or core rewriting
        self.engine = (compile_with_context(ided, size_limit) if ided.has_music_context
                       else compile_lsystem(ided, size_limit))
        rate = model.settings_dict.get(RATE_SETTING, 1.0)
        self.rate = float(rate)
        self.origin = {id(q): makers[id(p)] if makers else p
                       for q, p in zip(ided.productions, model.productions, strict=True)}
        self.block_codes = frozenset(self.engine.alphabet.code(n) for n in names if n in self.engine.alphabet)


class HierarchicalLSystem:
    """Same interface as :class:`~lsys_studio.develop.discrete.CompiledLSystem`: ``axiom_word``, ``step``,
    ``derivation``, ``derive``, ``env``; words are :class:`HierarchicalWord` (flattened for playing)."""

    def __init__(self, model: LSystem, size_limit: int | None = None, work_limit: int | None = None):
        self.work_limit = work_limit  # the derivation budget (develop/budget.py); None: its default
        self.model = model
        self.size_limit = size_limit if size_limit is not None else model.size_limit
        self.blocks = dict(model.subsystems)
        self.block_names = set(self.blocks)
        # per block: the Maker of its axiom, and of each production (by the written production's id)
        self._makers = {name: (Maker(name, block, None), {id(p): Maker(name, block, p) for p in block.productions})
                        for name, block in self.blocks.items()}
        self.top = _Level(model, self.block_names, self.size_limit)
        self.env = self.top.engine.env
        names = ["[", "]", "(", ")", *_all_names(model)]
        for block in self.blocks.values():
            names += _all_names(block)
        self.alphabet = Alphabet([n for n in names if n not in self.block_names])
        self._levels: dict[tuple[str, tuple[float, ...]], _Level] = {}
        for name, block in self.blocks.items():
            rate = block.settings_dict.get(RATE_SETTING, 1.0)
            if not (math.isfinite(rate) and rate >= 0):
                raise GrowthLimitError(_diag(block, f"lsystem '{name}': rate must be a number >= 0, not {rate:g}"))
        cycle = axiom_cycle(self.blocks)  # checked by the parser too; a model built in code meets it here
        if cycle is not None:
            message, t = cycle
            raise SourceError(_diag(model, message, t.line, t.column))
        self._depth = 0  # instances being started or stepped inside each other just now
        self._inner_steps = 0  # instance steps taken in the current step of the top system

    def _where(self, name: str, blocks_first: bool = False) -> tuple[int, int]:
        """The first place the program writes an instance of block ``name`` (in the blocks first, if asked)."""
        owners = (*self.blocks.values(), self.model) if blocks_first else (self.model, *self.blocks.values())
        for owner in owners:
            for t in _templates(owner):
                if t.name == name:
                    return t.line, t.column
        return 0, 0

    def _enter(self, name: str) -> None:
        self._depth += 1
        if self._depth > MAX_NESTING:
            raise GrowthLimitError(_diag(self.model, f"more than {MAX_NESTING} lsystem instances nest inside each "
                                         f"other (the deepest an instance of '{name}')", *self._where(name, True)))

    # ---- levels
    def _level(self, name: str, args: tuple[float, ...]) -> _Level:
        key = (name, args)
        level = self._levels.get(key)
        if level is None:
            block = self.blocks[name]
            bound = block.with_changes(settings=(*block.settings, *zip(block.formals, args, strict=True)))
            level = _Level(bound, self.block_names, self.size_limit, self._makers[name][1])
            if not bound.has_music_context:  # context engines keep nothing between steps either, but stay apart
                self._levels[key] = level
        level.engine.env.rng = self.env.rng
        level.engine.env.seed = self.env.seed
        level.engine.env.live = self.env.live  # bound live names read the top system's inputs
        return level

    def _adopt(self, level: _Level, own: Word, instances: dict[int, Instance], at: int) -> Word:
        """Give every new block module (id -1) in ``own`` an id and start its instance."""
        if own.params is None:
            return own
        params = list(own.params)
        code = {level.engine.alphabet.code(n) for n in self.block_names if n in level.engine.alphabet}
        next_id = max(instances, default=-1) + 1
        changed = False
        for i, c in enumerate(own.codes):
            if c in code and params[i] is not None and params[i][0] == -1.0:
                name = level.engine.alphabet.name(c)
                args = tuple(params[i][1:])
                child = self._level(name, args)
                self._enter(name)
                try:
                    instances[next_id] = Instance(name, args, self._start(child, name, args), 0, at)
                finally:
                    self._depth -= 1
                params[i] = (float(next_id), *args)
                next_id += 1
                changed = True
        return Word(own.alphabet, own.codes, params) if changed else own

    def _start(self, level: _Level, name: str | None = None, args: tuple[float, ...] = ()) -> HierarchicalWord:
        try:
            own = level.engine.axiom_word()
        except RUNTIME_ERRORS as exc:
            raise self._axiom_error(level, name, args, exc) from None
        except EvaluationError as exc:  # the engine's located axiom error: a bound block's names its instance
            if name is None:
                raise
            raise self._axiom_error(level, name, args, exc) from None
        instances: dict[int, Instance] = {}
        own = self._adopt(level, own, instances, 0)
        return self._flatten(own, instances, 0)

    def _axiom_error(self, level: _Level, name: str | None, args: tuple[float, ...], exc: Exception):
        """A located error for an axiom argument of a bound block that cannot be evaluated."""
        what = ("division by zero" if isinstance(exc, ZeroDivisionError)
                else exc.message.removesuffix(" (in the axiom)") if isinstance(exc, EvaluationError) else str(exc))
        line, column = self._where(name) if name else (0, 0)
        for t in level.model.axiom:
            for a in t.args or ():
                try:
                    evaluate(a, level.model.settings_dict, level.engine.env)
                except RUNTIME_ERRORS:
                    line, column = a.line, a.column
                    break
            else:
                continue
            break
        given = ", ".join(f"{v:g}" for v in args)
        return EvaluationError(_diag(self.model, f"{what} in the axiom of lsystem '{name}' (started as "
                                     f"{name}({given}))", line, column))

    def _step_level(self, level: _Level, word: HierarchicalWord, step: int,
                    traced: bool = False) -> tuple[HierarchicalWord, Trace | None]:
        """One step of a level; with ``traced``, also the :class:`Trace` of its flattened word (the engines'
        traced steps make the same words and draws as their plain ones, so tracing changes nothing)."""
        own, own_trace = level.engine.step_traced(word.own, step) if traced else (level.engine.step(word.own, step), None)
        done = word.level_steps + 1
        instances = dict(word.instances)
        traces: dict[int, Trace] | None = {} if traced else None
        for key, inst in word.instances.items():
            instances[key] = self._advance(inst, done, traces, key)
        own = self._adopt(level, own, instances, done)
        live = {int(p[0]) for c, p in zip(own.codes, own.params or (), strict=False)
                if p is not None and level.engine.alphabet.name(c) in self.block_names}
        instances = {k: v for k, v in instances.items() if k in live}
        new = self._flatten(own, instances, done)
        return new, None if own_trace is None else self._flat_trace(level, word, new, own_trace, traces)

    def _flat_trace(self, level: _Level, old: HierarchicalWord, new: HierarchicalWord, own_trace: Trace,
                    traces: dict[int, Trace]) -> Trace:
        """The trace of ``old`` => ``new`` as flattened words, from the trace of the holder's own word and those
        of the instances that stepped. An instance born in this step was made by its block's axiom."""
        blocks = level.block_codes
        starts, at = [], 0  # where each module of old.own begins in the flattened old word
        params = old.own.params
        for i, c in enumerate(old.own.codes):
            starts.append(at)
            at += len(old.instances[int(params[i][0])].word) if c in blocks and params[i] is not None else 1
        parents: list[int] = []
        makers: list = []
        origin = level.origin
        params = new.own.params
        for i, c in enumerate(new.own.codes):
            at = starts[own_trace.parents[i]]
            p = params[i] if params is not None else None
            if c not in blocks or p is None:
                parents.append(at)
                made = own_trace.productions[i]
                makers.append(None if made is None else origin[id(made)])
                continue
            key = int(p[0])
            inst = new.instances[key]
            if key not in old.instances:
                sub = self._origins(inst.word, self._makers[inst.name][0])
                parents.extend([at] * len(sub))
                makers.extend(sub)
            elif key in traces:
                parents.extend([at + q for q in traces[key].parents])
                makers.extend(traces[key].productions)
            else:  # it did not step: copied whole
                parents.extend(range(at, at + len(inst.word)))
                makers.extend([None] * len(inst.word))
        return Trace(parents, makers)

    def _origins(self, word: HierarchicalWord, axiom: Maker | None) -> list[Maker | None]:
        """Makers of a word no step has touched yet: its own modules by ``axiom``, its instances' by theirs."""
        out: list[Maker | None] = []
        for name, p in word.own:
            if name in self.block_names and p is not None:
                inst = word.instances[int(p[0])]
                out.extend(self._origins(inst.word, self._makers[inst.name][0]))
            else:
                out.append(axiom)
        return out

    def _advance(self, inst: Instance, holder_steps: int, traces: dict[int, Trace] | None = None,
                 key: int = 0) -> Instance:
        """``inst`` caught up with its holder's step; with ``traces``, its trace (if it stepped) goes to traces[key]."""
        level = self._level(inst.name, inst.args)
        due = math.floor((holder_steps - inst.born_at) * level.rate + 1e-9)
        word, steps = inst.word, inst.steps
        while steps < due:
            steps += 1
            self._inner_steps += 1
            if self._inner_steps > MAX_INNER_STEPS:
                raise GrowthLimitError(_diag(
                    self.model, f"lsystem '{inst.name}' (rate {level.rate:g}) and the instances around it would "
                    f"take more than {MAX_INNER_STEPS:,} steps in one step of the top system", *self._where(inst.name)))
            self._enter(inst.name)
            try:
                word, trace = self._step_level(level, word, steps, traces is not None)
            finally:
                self._depth -= 1
            if trace is not None:
                traces[key] = traces[key].then(trace) if key in traces else trace
        return replace(inst, word=word, steps=steps) if steps != inst.steps else inst

    def _flatten(self, own: Word, instances: dict[int, Instance], level_steps: int) -> HierarchicalWord:
        modules: list = []
        names = own.alphabet.names
        params = own.params
        for i, c in enumerate(own.codes):
            name = names[ord(c)]
            p = params[i] if params is not None else None
            if name in self.block_names and p is not None:
                modules.extend(instances[int(p[0])].word)
                if len(modules) > self.size_limit:
                    raise GrowthLimitError(_diag(self.model, f"the flattened hierarchical word would hold more "
                                                 f"than {self.size_limit:,} modules"))
            else:
                modules.append((name, p))
        flat = Word.from_modules(self.alphabet, modules)
        return HierarchicalWord(self.alphabet, flat.codes, flat.params, own, instances, level_steps)

    # ---- the CompiledLSystem interface
    def axiom_word(self) -> HierarchicalWord:
        self.top.engine.env.rng = self.env.rng
        self._depth = 0
        return self._start(self.top)

    def step(self, word: HierarchicalWord, step: int = 0) -> HierarchicalWord:
        if not isinstance(word, HierarchicalWord):
            raise TypeError("a hierarchical system steps the words it made (HierarchicalWord)")
        self._depth, self._inner_steps = 0, 0
        return self._step_level(self.top, word, step)[0]

    def step_traced(self, word: HierarchicalWord, step: int = 0) -> tuple[HierarchicalWord, Trace]:
        """:meth:`step` that also says, for each module of the new flattened word, its parent in ``word`` and
        its maker: a production of the top system, a :class:`Maker` of a block, or None (copied)."""
        if not isinstance(word, HierarchicalWord):
            raise TypeError("a hierarchical system steps the words it made (HierarchicalWord)")
        self._depth, self._inner_steps = 0, 0
        return self._step_level(self.top, word, step, True)

    def origins(self, word: HierarchicalWord) -> list[Maker | None]:
        """The makers of mu_0's flattened modules: the top axiom (None), or the axioms of the blocks it holds."""
        return self._origins(word, None)

    def derivation(self, n: int, seed: int | None = None) -> Iterator[HierarchicalWord]:
        """Yield mu_0 ... mu_n (flattened), within the derivation budget (a count of steps beyond it is
        refused at once)."""
        return bounded(self._derivation(n, seed),
                       WorkBudget(self.model, n, self.work_limit, HIERARCHICAL_MODULE_COST))

    def _derivation(self, n: int, seed: int | None) -> Iterator[HierarchicalWord]:
        gen = self.top.engine.derivation(0, seed)  # seeds the generator every level draws from
        next(gen)
        gen.close()
        word = self.axiom_word()
        yield word
        for k in range(1, n + 1):
            word = self.step(word, k)
            yield word

    def derive(self, n: int, seed: int | None = None) -> HierarchicalWord:
        return deque(self.derivation(n, seed), maxlen=1)[0]

    def table(self, n: int, seed: int | None = None) -> list[list[str]]:
        """Figure 11-3's picture: for each step of the top system, its flattened word followed by the words of
        each instance it holds (one column per top-level step, instances' own iterations running down)."""
        out = []
        for w in self.derivation(n, seed):
            column = [str(w)]
            for key in sorted(w.instances):
                inst = w.instances[key]
                column.append(f"{inst.name}{list(inst.args)} step {inst.steps}: {inst.word}")
            out.append(column)
        return out


def compile_hierarchical(model: LSystem, size_limit: int | None = None,
                         work_limit: int | None = None) -> HierarchicalLSystem:
    return HierarchicalLSystem(model, size_limit, work_limit)

