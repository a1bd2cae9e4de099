"""Timed parametric L-systems (thesis 8.2): modules with ages, developing in continuous global time.

A module is ``(A(params), age)``. A production's predecessor names the symbol's *terminal age* beta,
``(A(i), 1) : i > 0 -> (A(-i), 0) (B(i), 0);``, and each successor module its *birth age* alpha (an
expression, 0 when left out), so a module born at global time ``b`` with birth age alpha dies at
``b + beta - alpha`` and is rewritten then (its children are born at that instant). A symbol that no
timed production names never dies. A module whose productions' conditions all fail at its terminal age
dies without successor (as the implementation of Figure 8-32 drops it).

Untimed modules (symbols whose productions give no terminal age) rewrite at integer derivation steps
(8.5.2.2): steps happen at global times 0, 1, 2, ...; an untimed module is rewritten at the first step
not before its birth (the axiom's at t = 0), and one rewritten by a step is next rewritten one step later
(a module whose conditions all fail is kept). So a structural ``bar -> (K, 0) ...`` costs no time.

:meth:`TimedSystem.word_at` is the derivation function D(word, t) of 8.2 applied to the axiom: a module
is replaced by D of its successor when ``t`` is past its death (``death < t - epsilon``), so at the exact
instant of a rewrite the old module is still shown, aged beta (rule 2: tau + t <= beta). The incremental
algorithm of 8.5.2 is :class:`~lsys_studio.develop.timed_state.TimedState`; both give the same word at
every time, whatever the sampling (8.6). Stochastic choices and the random functions are keyed to each
module instance (a key derived from the seed and the module's ancestry), so the order in which
modules are rewritten never changes what they become.
"""

from __future__ import annotations

import math
import random
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass

from lsys_studio.develop.budget import WorkBudget
from lsys_studio.develop.context import INTERVALS_SETTING, match_events, sound_token, transpose_name
from lsys_studio.develop.discrete import _diag, _uses_keyed
from lsys_studio.develop.memory import keep_freed_memory
from lsys_studio.develop.timed_state import TimedState
from lsys_studio.develop.timed_word import (
    _MASK,
    EPSILON,
    SHOWN,
    TimedModule,
    TimedWord,
    key_uniform,
    mix_key,
)
from lsys_studio.develop.word import DIGITS, Alphabet, Module
from lsys_studio.errors import EvaluationError, GrowthLimitError
from lsys_studio.lang.expr import (
    Num,
    Var,
    evaluate,
    is_boolean,
    live_code,
    runtime_namespace,
    subexpressions,
    to_python,
)
from lsys_studio.lang.functions import DEFAULT_SEED, RUNTIME_ERRORS, Env
from lsys_studio.lang.lsystem_model import LSystem, Production
from lsys_studio.lang.vector_expr import compile_vector, vectorizable
from lsys_studio.music.live import LiveInputs

__all__ = ["TimedSystem", "TimedWord", "TimedModule", "timed_word_text", "EPSILON", "mix_key"]

@dataclass(slots=True)
class _Member:
    weight: float
    codes: tuple[int, ...]
    arities: tuple[int, ...]
    scalar: object  # f(mkey, *formals) -> (params list, ages list)
    vector: object | None  # f(*formal arrays) -> [param values..., ages...] or None when not vectorisable
    production: Production


@dataclass(slots=True)
class _Unit:
    code: int
    arity: int
    cond: object | None
    cond_vector: object | None
    members: list[_Member]
    cumulative: list[float]
    production: Production
    before: tuple = ()  # tokens of what must have sounded before (timed temporal context)
    strict_token: tuple | None = None
    uses_env: bool = False
    keyed: bool = False

    @property
    def vectorised(self) -> bool:
        """Conditions and successors evaluate for many modules at once (no context, no random draws)."""
        return ((self.cond is None or self.cond_vector is not None) and all(m.vector is not None for m in self.members)
                and not self.before and not self.uses_env and not self.keyed)


class TimedSystem:
    """A timed L-system compiled for development; see the module docstring."""

    def __init__(self, model: LSystem, size_limit: int | None = None, epsilon: float = EPSILON,
                 work_limit: int | None = None, live: LiveInputs | None = None):
        keep_freed_memory()  # its states copy and free many small lists a frame: keep the heap, not re-fault it
        self.model = model
        self.work_limit = work_limit  # word_at's budget (develop/budget.py); None: its default
        self.size_limit = size_limit if size_limit is not None else model.size_limit
        self.epsilon = float(epsilon)
        names = ["[", "]", "(", ")", *(t.name for t in model.axiom)]
        for p in model.productions:
            names += [p.strict.name, *(t.name for t in p.successor)]
        if model.settings_dict.get("context_intervals") and model.has_music_context:
            names += [transpose_name(t.name, k) for p in model.productions if p.before for t in p.successor
                      for k in range(1, 12)]
        self.alphabet = Alphabet(names)
        self.code = {n: i for i, n in enumerate(self.alphabet.names)}
        # a bound 'live' name is read where the development is: a module rewritten at time t reads what
        # arrived before t (live.at(t)); offline, or with nothing connected, its default
        self.env = Env(folder=model.folder, live_defaults=model.live_defaults,
                       live=live if live is not None and live.bindings else None)
        self._ns = runtime_namespace(self.env)
        self.settings = {k: v for k, v in model.settings_dict.items() if k not in model.live_defaults}
        self.equivalents = model.equivalents
        self._beta: dict[tuple[int, int], float] = {}
        self.units: dict[tuple[int, int], list[_Unit]] = {}
        self._compile()
        self.rewritten = {key for key in self.units}
        self.has_context = any(u.before for us in self.units.values() for u in us)
        self.development = {self.code[g.symbol]: g for g in model.development if g.symbol in self.code}

    # ---- compilation
    def _fn(self, prod: Production, body, tag: str):
        formals = {name: f"v{i}" for i, name in enumerate(prod.formal_names())}
        names = {k: repr(float(v)) for k, v in self.settings.items()}
        names.update(live_code(self.env.live_defaults))
        names.update(formals)
        src = f"def {tag}({', '.join(['_mkey', *formals.values()])}):\n    return {body(names)}\n"
        ns = dict(self._ns)
        exec(compile(src, f"<production line {prod.line}>", "exec"), ns)  # generated from the validated AST
        return ns[tag]

    def _compile(self) -> None:
        groups: dict[tuple, list[Production]] = {}
        for p in self.model.productions:
            if p.chord:
                raise EvaluationError(_diag(self.model, "a chord predecessor '( ... ) -> ...' needs discrete "
                                            "development; in a timed system notes that sound together are "
                                            "modules born at the same instant", p.line, p.column))
            groups.setdefault(p.group_key(), []).append(p)
        for members in groups.values():
            first = members[0]
            key = (self.code[first.strict.name], first.strict.arity)
            if first.terminal_age is not None:
                self._beta[key] = first.terminal_age
            formals = first.formal_names()
            cond = cond_vec = None
            exprs = [first.condition] if first.condition is not None else []
            if first.condition is not None:
                c = first.condition
                cond = self._fn(first, lambda names, c=c: to_python(c, names), "_cond")
                if vectorizable(c) and not self._reads_live(c):
                    cond_vec = compile_vector([c], formals, self.settings, "_vcond")
            compiled = []
            for p in members:
                compiled.append(self._member(p, formals))
                exprs += [a for t in p.successor for a in (*(t.args or ()), *((t.age,) if t.age else ()))]
            total, cum = 0.0, []
            for m in compiled:
                total += m.weight
                cum.append(total)
            cum[-1] = math.inf
            before = tuple(tuple(sound_token(q.name, self.equivalents) for q in ev) for ev in first.before)
            unit = _Unit(key[0], key[1], cond, cond_vec, compiled, cum, first, before,
                         sound_token(first.strict.name, self.equivalents) if before else None,
                         uses_env=not all(vectorizable(e) for e in exprs) or self._reads_live(*exprs),
                         keyed=any(_uses_keyed(e) for e in exprs))
            self.units.setdefault(key, []).append(unit)
        if self.settings.get("context_intervals"):  # a transposed theme: its note answers for the pattern's
            notes = [c for c, n in enumerate(self.alphabet.names) if sound_token(n, self.equivalents)]
            for key, us in list(self.units.items()):
                for u in us:
                    if u.before and u.strict_token is not None and u.strict_token[0] == "note":
                        for c in notes:
                            if c != key[0] and (c, key[1]) in self._beta:
                                self.units.setdefault((c, key[1]), []).append(u)
        for us in self.units.values():  # what was played before is more specific: tried first (as in 11.6.3)
            us.sort(key=lambda u: not u.before)

    def _member(self, p: Production, formals) -> _Member:
        def body(names):
            parts, ages = [], []
            for t in p.successor:
                if t.args is None:
                    parts.append("None")
                else:
                    items = [f"float({to_python(a, names)})" if is_boolean(a) else to_python(a, names)
                             for a in t.args]
                    parts.append("(" + "".join(x + ", " for x in items) + ")")
                ages.append(to_python(t.age, names) if t.age is not None else "0.0")
            return f"([{', '.join(parts)}], [{', '.join(ages)}])"

        exprs = [a for t in p.successor for a in (t.args or ())] + [t.age for t in p.successor if t.age is not None]
        vector = None
        if all(vectorizable(e) for e in exprs) and not self._reads_live(*exprs):
            flat = [a for t in p.successor for a in (t.args or ())]
            flat += [t.age if t.age is not None else Num(0, 0, 0.0) for t in p.successor]
            vector = compile_vector(flat, formals, self.settings, "_vsucc")
        return _Member(p.weight if p.weight is not None else 1.0, tuple(self.code[t.name] for t in p.successor),
                       tuple(len(t.args) if t.args is not None else -1 for t in p.successor),
                       self._fn(p, body, "_succ"), vector, p)

    def settings_now(self) -> dict[str, float]:
        """The settings, with each bound live name's value where the development is (its default offline)."""
        env = self.env
        return {**self.settings, **{n: env.live_value(n, d) for n, d in env.live_defaults.items()}}

    def _reads_live(self, *exprs) -> bool:
        """Whether any of ``exprs`` reads a bound live name (then it is evaluated module by module, at its time)."""
        live = self.env.live_defaults
        return bool(live) and any(isinstance(e, Var) and e.name in live for e in subexpressions(*exprs))

    # ---- ages and deaths
    def terminal_age(self, code: int, arity: int) -> float:
        """beta of a symbol: its terminal age, 1 step for untimed rewritten symbols' display, inf if it lives on."""
        return self._beta.get((code, arity), math.inf)

    def death(self, code: int, arity: int, birth: float, age0: float, by_step: bool, where=None) -> float:
        beta = self._beta.get((code, arity))
        if beta is not None:
            life = beta - age0
            if life <= self.epsilon:
                raise EvaluationError(_diag(
                    self.model, f"module {self.alphabet.names[code]} is born at age {age0:g}, not below its "
                    f"terminal age {beta:g} (a module must live: birth age < terminal age)",
                    *(where or (0, 0))))
            return birth + life
        if (code, arity) in self.units:
            return birth + 1.0 if by_step else float(math.ceil(birth - self.epsilon))
        return math.inf

    def shown(self, code: int, arity: int, explicit_age: bool) -> int:
        return SHOWN if explicit_age or (code, arity) in self._beta else 0

    # ---- the axiom and one rewrite
    def seed_of(self, seed: int | None) -> int:
        return seed if seed is not None else (self.model.seed if self.model.seed is not None else DEFAULT_SEED)

    def axiom_modules(self, seed: int | None = None) -> list[tuple]:
        """The axiom's modules at global time 0 (8.5.2.1: birth ages evaluated at time 0)."""
        root = mix_key(self.seed_of(seed) & _MASK)
        if self.env.live is not None:
            self.env.live.at(0.0)
        out = []
        for i, t in enumerate(self.model.axiom):
            params = None if t.args is None else tuple(float(evaluate(a, self.settings, self.env)) for a in t.args)
            age0 = float(evaluate(t.age, self.settings, self.env)) if t.age is not None else 0.0
            code = self.code[t.name]
            arity = len(params) if params else 0
            death = self.death(code, arity, 0.0, age0, False, (t.line, t.column))
            out.append((code, params, 0.0, age0, death, mix_key(root ^ (i + 1)), self.shown(code, arity, t.age is not None)))
        return out

    def choose(self, unit: _Unit, key: int) -> _Member:
        if len(unit.members) == 1:
            return unit.members[0]
        return unit.members[bisect_right(unit.cumulative, key_uniform(key))]

    def rewrite(self, m: tuple, before: Sequence[tuple] | None = None) -> list[tuple]:
        """The children of module ``m`` at its death (``before``: the onsets before its birth, newest last)."""
        code, params, birth, age0, death, key, flags = m
        arity = len(params) if params else 0
        vals = params or ()
        t = death
        live = self.env.live
        if live is not None:
            live.at(t)  # its children are born at t: they read what arrived before t
        for u in self.units.get((code, arity), ()):
            if u.uses_env:
                self.env.rng.seed(key)
            mkey = (float(code), *vals) if u.keyed else None
            shift = self._context_shift(u, code, before) if u.before else 0
            if shift is None:
                continue
            try:
                if u.cond is not None and not u.cond(mkey, *vals):
                    continue
                member = self.choose(u, key)
                plist, ages = member.scalar(mkey, *vals)
            except RUNTIME_ERRORS as exc:
                raise self._eval_error(u.production, exc, code, params, t) from None
            by_step = (code, arity) not in self._beta
            children = []
            codes = member.codes if not shift else self._transposed(member.codes, shift)
            for j, (c, p, a) in enumerate(zip(codes, plist, ages, strict=True)):
                a = float(a)
                ar = len(p) if p else 0
                tmpl = member.production.successor[j]
                children.append((c, p, t, a, self.death(c, ar, t, a, by_step, (tmpl.line, tmpl.column)),
                                 mix_key(key ^ (j + 1)), self.shown(c, ar, tmpl.age is not None)))
            return children
        if (code, arity) in self._beta:
            return []
        return [(code, params, birth, age0, death + 1.0, key, flags)]

    def _context_shift(self, u: _Unit, code: int, before: Sequence[tuple] | None) -> int | None:
        """The transposition under which what sounded before matches (0 without the interval option), or None."""
        if before is None or len(before) < len(u.before):
            return None
        pattern, actual = list(u.before), list(before[len(before) - len(u.before):])
        if u.strict_token is not None:
            mine = sound_token(self.alphabet.names[code], self.equivalents)
            if mine is None:
                return None
            pattern.append((u.strict_token,))
            actual.append((mine,))
        return match_events(pattern, actual, bool(self.settings.get(INTERVALS_SETTING, 0)))

    def _transposed(self, codes: tuple[int, ...], shift: int) -> tuple[int, ...]:
        names = self.alphabet.names
        return tuple(self.code[transpose_name(names[c], shift)] for c in codes)

    def _eval_error(self, prod: Production, exc: Exception, code: int, params, t: float) -> EvaluationError:
        what = "division by zero" if isinstance(exc, ZeroDivisionError) else str(exc)
        return EvaluationError(_diag(self.model, f"{what} (rewriting {Module(self.alphabet.names[code], params)} "
                                     f"at time {t:g})", prod.line, prod.column))

    def limit_error(self, size: int, t: float) -> GrowthLimitError:
        return GrowthLimitError(_diag(self.model, f"at time {t:g} the word would hold {size:,} modules, more than "
                                      f"the limit of {self.size_limit:,} (raise it with --max-modules N)"))

    # ---- the derivation function D (8.2) and incremental development (8.5)
    def word_at(self, t: float, seed: int | None = None) -> TimedWord:
        """D(axiom, t): the word at global time ``t`` computed from the axiom."""
        if not (math.isfinite(t) and t >= 0):
            raise ValueError(f"global time must be a finite number >= 0, not {t!r}")
        self.env.rng = random.Random(self.seed_of(seed))
        budget = WorkBudget(self.model, None, self.work_limit)
        if self.has_context:  # what was played before depends on the whole past: develop it in time order
            state = self.state(seed)
            state.advance(t, budget)
            return state.word()
        limit = t - self.epsilon
        out: list[tuple] = []
        stack = list(reversed(self.axiom_modules(seed)))
        work = 0
        while stack:
            m = stack.pop()
            if m[4] < limit:
                children = self.rewrite(m)
                stack.extend(reversed(children))
                work += 1
                if work == 1024:  # the budget counted in batches (a call per rewrite would cost 5 %)
                    budget.spend_rewrites(work, m[4])
                    work = 0
                if len(stack) + len(out) > self.size_limit:
                    raise self.limit_error(len(stack) + len(out), m[4])
            else:
                out.append(m)
        return TimedWord(self, out, t)

    def state(self, seed: int | None = None):
        """Incremental development from the axiom (8.5.2): ``advance(t)`` forward, ``word()`` at any point."""
        return TimedState(self, seed)


def timed_word_text(model: LSystem, t: float, seed: int | None = None, size_limit: int | None = None,
                    digits: int = DIGITS, work_limit: int | None = None) -> str:
    """The text ``lsys-studio derive FILE --time T`` prints: the word at time ``t`` with each timed module's age
    (numbers to ``digits`` significant digits)."""
    return TimedSystem(model, size_limit, work_limit=work_limit).word_at(t, seed).text(digits)
