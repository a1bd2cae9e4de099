"""Discrete development of an L-system: parallel rewriting, mu_0 => mu_1 => ... => mu_n (thesis 5.3).

Covers D0L, stochastic (one seeded choice per occurrence), (m,n) context-sensitive with the four
resolution strategies of 5.3.3, and parametric systems with conditions. Productions are compiled
once to Python functions generated from the validated expression AST; a D0L system without
parameters is rewritten with a single ``str.translate`` per step.
"""

from __future__ import annotations

import math
import random
from bisect import bisect_right
from collections import Counter, deque
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from lsys_studio.develop import vectorized as vec
from lsys_studio.develop.budget import WorkBudget, bounded
from lsys_studio.develop.columnar import MAX_WIDTH, Fallback, build_columnar
from lsys_studio.develop.memory import keep_freed_memory
from lsys_studio.develop.parametric_codegen import LimitExceeded, generate_step
from lsys_studio.develop.provenance import Trace
from lsys_studio.develop.word import Alphabet, Module, Word
from lsys_studio.errors import Diagnostic, EvaluationError, GrowthLimitError
from lsys_studio.lang.expr import (
    Call,
    Expr,
    Num,
    children,
    evaluate,
    is_boolean,
    live_code,
    runtime_namespace,
    subexpressions,
    to_python,
)
from lsys_studio.lang.functions import DEFAULT_SEED, FUNCTIONS, RUNTIME_ERRORS, Env
from lsys_studio.lang.lsystem_model import LSystem, Production
from lsys_studio.lang.vector_expr import vectorizable

__all__ = ["CompiledLSystem", "compile_lsystem", "bracket_matches"]

_SMALL_WORD = 200  # below this many modules numpy's fixed costs exceed the interpreter's per-module cost
_COLUMNAR_WORD = 2_000  # parametric words this long are rewritten in columns (develop/columnar.py)
_PREDICTED_STEPS = 10_000  # check_growth looks this far ahead at most (a word growing past it grows slowly)


@dataclass(slots=True)
class _Member:
    weight: float
    codes: str
    length: int
    succ: object  # callable(mkey, *values) -> list of params, or a constant list
    constant: bool
    production: Production


@dataclass(slots=True)
class _Unit:
    """One choice point: a predecessor with its context and condition, and its weighted successors."""

    code: str
    arity: int
    left: tuple[tuple[str, int], ...]
    right: tuple[tuple[str, int], ...]
    cond: object  # callable(mkey, *values) -> truthy, or None
    members: list[_Member]
    cumulative: list[float]
    keyed: bool
    context_length: int
    production: Production
    entry: int = 0  # index of its first member in the successor table of the vectorised path


def bracket_matches(codes: str, open_code: str, close_code: str) -> list[int]:
    """For each bracket position, the position of its partner (-1 elsewhere or when unmatched)."""
    match = [-1] * len(codes)
    stack: list[int] = []
    find = codes.find
    pos = 0
    while True:
        o = find(open_code, pos)
        c = find(close_code, pos)
        if o < 0 and c < 0:
            break
        if c < 0 or (0 <= o < c):
            stack.append(o)
            pos = o + 1
        else:
            if stack:
                j = stack.pop()
                match[j], match[c] = c, j
            pos = c + 1
    return match


def _uses_keyed(expr: Expr) -> bool:
    """Whether a function keyed by the module (``rand`` per module...) is called anywhere in ``expr``."""
    return any(isinstance(e, Call) and FUNCTIONS[e.name].keyed_module for e in subexpressions(expr))


class CompiledLSystem:
    """An LSystem ready to derive; create with :func:`compile_lsystem`."""

    def __init__(self, model: LSystem, size_limit: int | None = None, work_limit: int | None = None):
        self.model = model
        self.work_limit = work_limit  # the derivation budget (develop/budget.py); None: its default
        self._axiom_codes: str | None = None  # mu_0 codes, made once
        self._axiom_word: Word | None = None  # mu_0 itself, when its parameters are pure
        self._last: tuple | None = None  # (seed, n, mu_n, generator state after it) of the last derive()
        self._d0l: tuple | None = None  # the generated D0L step (made the first time a D0L word is derived)
        self.size_limit = size_limit if size_limit is not None else model.size_limit
        names = ["[", "]", "(", ")"]
        names += [m.name for m in model.axiom]
        for p in model.productions:
            names += [q.name for q in (*p.left, p.strict, *p.right)]
            names += [m.name for m in p.successor]
        for base, aliases in model.equiv:
            names += [base, *aliases]
        names += list(model.ignore)
        self.alphabet = Alphabet(names)
        self.env = Env(folder=model.folder, live_defaults=model.live_defaults)
        self.small_word = _SMALL_WORD
        self._ns = runtime_namespace(self.env)
        self._ignore = frozenset(self.alphabet.code(s) for s in model.ignore)
        self._lb, self._rb = self.alphabet.code("["), self.alphabet.code("]")
        self.units: dict[str, list[_Unit]] = {}
        self._compile_units()
        all_units = [u for us in self.units.values() for u in us]
        self.has_context = any(u.left or u.right for u in all_units)
        self.parametric = any(m.args is not None for m in model.axiom) or any(
            t.args is not None for p in model.productions for t in p.successor)
        self.stochastic = any(len(u.members) > 1 for u in all_units)
        simple = all(u.cond is None and not u.left and not u.right and u.arity == 0 for u in all_units)
        self.is_d0l = simple and not self.parametric and not self.stochastic and all(
            len(us) == 1 for us in self.units.values())
        if self.is_d0l:
            self._table = {ord(c): us[0].members[0].codes for c, us in self.units.items()}
            self._growth = {ord(c): us[0].members[0].length - 1 for c, us in self.units.items()}
            self._full_table = {chr(i): self._table.get(i, chr(i)) for i in range(len(self.alphabet))}
        brackets = {self._lb, self._rb}
        self.vectorised = not self.parametric and all(
            u.cond is None and not any(c in brackets for c, _ in (*u.left, *u.right)) for u in all_units)
        if self.vectorised:
            self._build_table(all_units)
        self._generated = None
        if not self.vectorised and self.model.resolve in ("first", "specific"):
            if self.model.resolve == "specific":  # most specific first, declaration order among equals
                for us in self.units.values():
                    us.sort(key=lambda u: -u.context_length)
            self._generated, self.generated_source = generate_step(
                self.units, self.model.settings_dict, self._ns, self.has_context, live_code(self.env.live_defaults))
        self.columnar_word = _COLUMNAR_WORD
        self._columnar = None
        if self._generated is not None and self.parametric and not self.env.live_defaults:  # numpy: no live reads
            self._columnar = build_columnar(self.units, len(self.alphabet), self.model.settings_dict, self._lb,
                                            self._rb, self._ignore, self._width(), self._arities())

    def _arities(self) -> dict[str, set[int]]:
        """The arities (-1: no parentheses) each symbol's modules can have in this system's words."""
        out: dict[str, set[int]] = {}
        for t in (*self.model.axiom, *(t for p in self.model.productions for t in p.successor)):
            out.setdefault(self.alphabet.code(t.name), set()).add(-1 if t.args is None else len(t.args))
        return out

    def _width(self) -> int:
        """The most parameters any module of this system's words can have."""
        model = self.model
        arities = [len(t.args) for t in model.axiom if t.args is not None]
        arities += [len(t.args) for p in model.productions for t in p.successor if t.args is not None]
        arities += [q.arity for p in model.productions for q in (*p.left, p.strict, *p.right)]
        return max(arities, default=0)

    def _build_table(self, all_units: list[_Unit]) -> None:
        """Successor table for the numpy path: entries 0..V-1 are identities, then every member."""
        size = len(self.alphabet)
        pieces = [np.arange(size, dtype=np.int32)]
        starts, lengths = list(range(size)), [1] * size
        offset = size
        self._entry_productions: list[Production | None] = [None] * size  # who makes each entry (traces)
        for u in all_units:
            u.entry = len(starts)
            for m in u.members:
                self._entry_productions.append(m.production)
                arr = np.array([ord(ch) for ch in m.codes], dtype=np.int32)
                pieces.append(arr)
                starts.append(offset)
                lengths.append(len(arr))
                offset += len(arr)
        self._flat = np.concatenate(pieces)
        self._starts = np.array(starts, dtype=np.int64)
        self._lengths = np.array(lengths, dtype=np.int64)

    # ---- compilation
    def _compile_fn(self, prod: Production, body: str, tag: str):
        formals = {name: f"v{i}" for i, name in enumerate(prod.formal_names())}
        names = {k: repr(float(v)) for k, v in self.model.settings}  # `set` constants, inlined
        names.update(live_code(self.env.live_defaults))  # live names read where the development is
        names.update(formals)
        args = ", ".join(["_mkey", *formals.values()])
        src = f"def {tag}({args}):\n    return {body(names)}\n"
        code = compile(src, f"<production line {prod.line}>", "exec")
        ns = dict(self._ns)
        exec(code, ns)  # generated from our validated AST only: no user text reaches here
        return ns[tag]

    def _compile_units(self) -> None:
        groups: dict[tuple, list[Production]] = {}
        for p in self.model.productions:
            groups.setdefault(p.group_key(), []).append(p)
        code_of = self.alphabet.code
        for members in groups.values():
            first = members[0]
            cond = None
            keyed = False
            if first.condition is not None:
                c = first.condition
                keyed = keyed or _uses_keyed(c)
                cond = self._compile_fn(first, lambda names, c=c: to_python(c, names), "_cond")
            compiled: list[_Member] = []
            for p in members:
                codes = "".join(code_of(t.name) for t in p.successor)
                if all(t.args is None for t in p.successor):
                    succ, constant = [None] * len(p.successor), True
                else:
                    def body(names, p=p):
                        parts = []
                        for t in p.successor:
                            if t.args is None:
                                parts.append("None")
                            else:
                                items = [f"float({to_python(a, names)})" if is_boolean(a) else to_python(a, names)
                                         for a in t.args]
                                parts.append("(" + "".join(x + ", " for x in items) + ")")
                        return "[" + ", ".join(parts) + "]"

                    keyed = keyed or any(_uses_keyed(a) for t in p.successor for a in t.args or ())
                    succ, constant = self._compile_fn(p, body, "_succ"), False
                compiled.append(_Member(p.weight if p.weight is not None else 1.0, codes, len(codes), succ,
                                        constant, p))
            total, cum = 0.0, []
            for m in compiled:
                total += m.weight
                cum.append(total)
            cum[-1] = math.inf  # guard against rounding: the last member always catches
            unit = _Unit(code_of(first.strict.name), first.strict.arity,
                         tuple((code_of(q.name), q.arity) for q in first.left),
                         tuple((code_of(q.name), q.arity) for q in first.right),
                         cond, compiled, cum, keyed, first.context_length, first)
            self.units.setdefault(unit.code, []).append(unit)

    # ---- development
    def axiom_word(self) -> Word:
        """mu_0. Made once when its parameters are pure (no random draw, no file read: the word is then
        the same on every call, and words are immutable by convention), else evaluated afresh."""
        if self._axiom_word is not None:
            return self._axiom_word
        axiom = self.model.axiom
        if self._axiom_codes is None:
            index = self.alphabet.index
            self._axiom_codes = "".join([chr(index[t.name]) for t in axiom])
            self._axiom_has_args = any(t.args is not None for t in axiom)
        pure = all(type(a) is Num or vectorizable(a) for t in axiom for a in t.args or ())
        params = None
        if self._axiom_has_args:
            env, settings = self.env, self.model.settings_dict
            try:
                params = [None if t.args is None else tuple(
                    float(a.value) if type(a) is Num else float(evaluate(a, settings, env)) for a in t.args)
                    for t in axiom]
            except RUNTIME_ERRORS as exc:  # at the argument that fails (a data file that cannot be read...)
                where = next((f for t in axiom for a in t.args or () if (f := _failing(a, settings, env, ()))
                              is not None), axiom[0])
                what = "division by zero" if isinstance(exc, ZeroDivisionError) else str(exc)
                raise EvaluationError(_diag(self.model, f"{what} (in the axiom)", where.line, where.column)) from None
        elif self.parametric:
            params = [None] * len(axiom)
        word = Word(self.alphabet, self._axiom_codes, params)
        if pure:
            self._axiom_word = word
        return word

    def derivation(self, n: int, seed: int | None = None) -> Iterator[Word]:
        """Yield mu_0 ... mu_n, within the derivation budget (a count of steps beyond it is refused at once)."""
        if n < 0:
            raise ValueError("the number of derivation steps must be >= 0")
        return bounded(self._derivation(n, seed), WorkBudget(self.model, n, self.work_limit))

    def _derivation(self, n: int, seed: int | None, every: bool = True) -> Iterator[Word]:
        """mu_0 ... mu_n (``every=False``: of a D0L system only mu_0 and mu_n are built)."""
        seed = seed if seed is not None else (self.model.seed if self.model.seed is not None else DEFAULT_SEED)
        self.env.rng = random.Random(seed)
        self.env.seed = seed
        # every step makes its word's strings and arrays anew: glibc then keeps the freed blocks for the next
        # step instead of trimming the heap and page-faulting them in again (a context step: 2x its CPU)
        keep_freed_memory()
        word = self.axiom_word()
        yield word
        if self.is_d0l:
            yield from self._derivation_d0l(word, n, every)
            return
        for step in range(1, n + 1):
            word = self.step(word, step)
            yield word

    def _d0l_code(self):
        """The D0L step on the images of the growing symbols, generated once: ``images(P)`` maps the tuple
        h^k(s) of every symbol s with a production to h^(k+1)(s) (each the concatenation of its
        successor's images, constant runs folded into literals) and ``sizes(L)`` does the same to their
        lengths. Returns (growing codes, images, sizes)."""
        if self._d0l is not None:
            return self._d0l
        growing = sorted(self._table)
        at = {c: i for i, c in enumerate(growing)}
        str_rows, int_rows = [], []
        for c in growing:
            terms: list[str] = []
            run, const, refs = "", 0, []
            for ch in self._table[c]:
                t = ord(ch)
                if t in at:
                    if run:
                        terms.append(repr(run))
                        run = ""
                    terms.append(f"P[{at[t]}]")
                    refs.append(f"L[{at[t]}]")
                else:
                    run += ch
                    const += 1
            if run:
                terms.append(repr(run))
            if not terms:
                str_rows.append("''")
            elif len(terms) <= 2:
                str_rows.append(" + ".join(terms))
            else:  # one copy of the pieces, not one per +
                str_rows.append(f"''.join(({', '.join(terms)}))")
            int_rows.append(" + ".join([*refs, str(const)]))
        src = (f"def images(P):\n    return ({''.join(r + ', ' for r in str_rows)})\n"
               f"def sizes(L):\n    return ({''.join(r + ', ' for r in int_rows)})\n")
        ns: dict = {"__builtins__": {}}
        exec(compile(src, "<D0L step>", "exec"), ns)  # generated from the alphabet's codes only
        self._d0l = (growing, ns["images"], ns["sizes"])
        return self._d0l

    def _derivation_d0l(self, axiom: Word, n: int, every: bool = True) -> Iterator[Word]:
        """mu_k = h^k(axiom) built from h^k of each symbol: h^k(s) = h^(k-1)(successor of s), one
        generated call a step (see :meth:`_d0l_code`).

        Each level costs one memory copy of the strings it builds, so a D0L derivation runs at the
        speed of ``str.join`` on large pieces rather than module by module. ``every=False`` yields only
        mu_n (what :meth:`derive` needs: the words between are never built).
        """
        growing, images, sizes = self._d0l_code()
        at = {c: i for i, c in enumerate(growing)}
        codes = axiom.codes
        counts = [codes.count(chr(c)) for c in growing]
        fixed = len(codes) - sum(counts)  # axiom modules without a production
        single = at.get(ord(codes)) if len(codes) == 1 else None
        powers = tuple(chr(c) for c in growing)
        lengths = (1,) * len(growing)

        def word_of(powers) -> str:
            if single is not None:
                return powers[single]
            table = {chr(c): p for c, p in zip(growing, powers, strict=True)}
            return "".join([table.get(ch, ch) for ch in codes])

        for step in range(1, n + 1):
            new_lengths = sizes(lengths)
            size = fixed + sum([k * m for k, m in zip(counts, new_lengths, strict=True)])
            if size > self.size_limit:  # mu_(step-1), at most the limit, tells which production grows most
                raise self._limit_error(size, step, word_of(powers).count)
            if sum(new_lengths) > 4 * size + 1_000_000:  # memo would dwarf the word: step plainly
                word = Word(self.alphabet, word_of(powers))
                for k in range(step, n + 1):
                    word = self._step_d0l(word, k)
                    if every or k == n:
                        yield word
                return
            powers = images(powers)
            lengths = new_lengths
            if every or step == n:
                yield Word(self.alphabet, word_of(powers))

    def derive(self, n: int, seed: int | None = None) -> Word:
        """mu_n. The last word derived is kept with its seed and the generator's state after it, so deriving
        it again returns it and deriving further with the same seed continues from it (same words and draws
        as a fresh derivation: the generator is the only state a step reads besides the word; the budget
        spent on the way is kept too)."""
        seed = seed if seed is not None else (self.model.seed if self.model.seed is not None else DEFAULT_SEED)
        last = self._last
        budget = WorkBudget(self.model, n, self.work_limit)
        if last is not None and last[0] == seed and (last[1] == n or (last[1] < n and not self.is_d0l)):
            _, done, word, state, budget.spent = last
            self.env.rng = random.Random()
            self.env.rng.setstate(state)
            self.env.seed = seed
            for step in range(done + 1, n + 1):
                word = self.step(word, step)
                budget.spend_step(step, len(word))
        else:
            if n < 0:
                raise ValueError("the number of derivation steps must be >= 0")
            # a D0L system builds only mu_n (its steps were refused above if too many; mu_n is spent once)
            word = deque(bounded(self._derivation(n, seed, every=False), budget), maxlen=1)[0]
        self._last = (seed, n, word, self.env.rng.getstate(), budget.spent)
        return word

    def step(self, word: Word, step: int = 0) -> Word:
        """One parallel rewriting step mu_i => mu_(i+1)."""
        if self.is_d0l:
            return self._step_d0l(word, step)
        if self.vectorised and len(word) >= self.small_word:
            return self._step_vector(word, step)
        if self._columnar is not None and len(word) >= self.columnar_word:
            cols = word.columns(self._columnar.width)
            if cols.values.shape[0] <= MAX_WIDTH:
                state = self.env.rng.getstate() if self.stochastic else None
                try:
                    out = self._columnar.step(cols, self.env.rng, self.size_limit)
                    return Word.from_columns(self.alphabet, out)
                except Fallback:  # the generated step below gives Python's exact result or the located error,
                    if state is not None:  # drawing what the columnar step drew
                        self.env.rng.setstate(state)
        if self._generated is not None:
            return self._step_generated(word, step)
        return self._step_general(word, step)

    def step_traced(self, word: Word, step: int = 0) -> tuple[Word, Trace]:
        """:meth:`step` that also says, for each new module, which module of ``word`` and which production
        (None: copied unchanged) made it. The new word and the random draws are those of :meth:`step`:
        the numpy path is traced where :meth:`step` takes it; elsewhere the interpreter draws as the
        generated code does (one draw per stochastic choice, in module order)."""
        if self.vectorised and not self.is_d0l and len(word) >= self.small_word:
            entry = self._vector_entries(word, step)
            counts = self._lengths[entry]
            out = vec.gather_successors(entry, self._flat, self._starts, self._lengths)
            made_by = self._entry_productions
            productions = [made_by[e] for e in np.repeat(entry, counts).tolist()]
            parents = np.repeat(np.arange(len(word)), counts).tolist()
            return Word(self.alphabet, vec.array_to_codes(out, len(self.alphabet))), Trace(parents, productions)
        trace = Trace([], [])
        return self._step_general(word, step, trace), trace

    def _step_generated(self, word: Word, step: int) -> Word:
        codes = word.codes
        n = len(codes)
        params = word.params if word.params is not None else [None] * n
        left = right = None
        if self.has_context:
            size = len(self.alphabet)
            left, right = vec.neighbours(vec.codes_to_array(codes, size), ord(self._lb), ord(self._rb),
                                         [ord(c) for c in self._ignore])
            left, right = left.tolist(), right.tolist()
            codes = codes + chr(size)  # sentinel position n: "no neighbour"
            params = [*params, None]
        try:
            out_c, out_p = self._generated(codes, params, left, right, self.size_limit, self.env.rng.random, n)
        except LimitExceeded as exc:
            raise self._limit_error(exc.args[0], step, word.codes.count) from None
        except RUNTIME_ERRORS as exc:
            self._step_general(word, step)  # raises the error with the production and module named
            # the interpreter did not fail where the generated step did: still a clean error, never a traceback
            raise EvaluationError(_diag(self.model, f"{exc} (in derivation step {step})", 0, 0)) from None
        return Word(self.alphabet, "".join(out_c), out_p if self.parametric else None)

    def _limit_error(self, size: int, step: int, count=None) -> GrowthLimitError:
        """The size limit's error, at the production adding most modules (``count(code)``: occurrences of
        a symbol in the word being rewritten). The Python keyword is ``size_limit=``; users read the CLI's."""
        growth = [((m.length - 1) * (count(c) if count else 1), m.production)
                  for c, us in self.units.items() for u in us for m in u.members]
        grows, prod = max(growth, key=lambda g: g[0], default=(0, None))
        line, column = (prod.line, prod.column) if prod is not None and grows > 0 else (0, 0)
        return GrowthLimitError(_diag(
            self.model, f"derivation step {step} would make a word of {size:,} modules, more than the limit of "
            f"{self.size_limit:,} (raise it with --max-modules N)", line, column))

    def check_growth(self, n: int) -> None:
        """Raise at once the GrowthLimitError that deriving ``n`` steps would raise, where sizes are known
        without rewriting (D0L: symbol counts, a vector per step); other systems are not checked."""
        if not self.is_d0l:
            return
        succ = {chr(c): Counter(codes) for c, codes in self._table.items()}
        counts, seen = Counter(self.axiom_word().codes), set()
        for step in range(1, min(n, _PREDICTED_STEPS) + 1):
            new: Counter = Counter()
            for c, k in counts.items():
                for t, j in succ.get(c, {c: 1}).items():
                    new[t] += k * j
            size = sum(new.values())
            if size > self.size_limit:
                raise self._limit_error(size, step, counts.__getitem__)
            state = frozenset(new.items())
            if state in seen:  # the counts cycle: the sizes never grow beyond those already seen
                return
            seen.add(state)
            counts = new

    def _step_d0l(self, word: Word, step: int) -> Word:
        codes = word.codes
        size = len(codes) + sum(codes.count(chr(c)) * g for c, g in self._growth.items() if g)
        if size > self.size_limit:
            raise self._limit_error(size, step, codes.count)
        table = self._full_table
        return Word(self.alphabet, "".join(map(table.__getitem__, codes)))

    def _step_vector(self, word: Word, step: int) -> Word:
        """A non-parametric step on the whole word at once (context and stochastic choice in numpy)."""
        entry = self._vector_entries(word, step)
        out = vec.gather_successors(entry, self._flat, self._starts, self._lengths)
        return Word(self.alphabet, vec.array_to_codes(out, len(self.alphabet)))

    def _vector_entries(self, word: Word, step: int) -> np.ndarray:
        """Each module's entry in the successor table (its identity when no production applies)."""
        size = len(self.alphabet)
        arr = vec.codes_to_array(word.codes, size)
        entry = arr.astype(np.int64)  # identity unless a production applies
        rng = np.random.default_rng(self.env.rng.getrandbits(64))
        finder = None
        if self.has_context:
            finder = vec.Neighbours(arr, ord(self._lb), ord(self._rb), [ord(c) for c in self._ignore])
            ext = finder.ext
        strategy = self.model.resolve
        for code, units in self.units.items():
            pos = np.flatnonzero(arr == ord(code))
            if len(pos) == 0:
                continue
            masks = []
            for u in units:
                ok = np.ones(len(pos), dtype=bool)
                if u.left:
                    j = pos
                    for want, _ in reversed(u.left):
                        j = finder.left(j)
                        ok &= ext[j] == ord(want)
                if u.right:
                    j = pos
                    for want, _ in u.right:
                        j = finder.right(j)
                        ok &= ext[j] == ord(want)
                masks.append(ok)
            chosen = np.full(len(pos), -1, dtype=np.int64)
            if strategy == "first":
                for k in range(len(units) - 1, -1, -1):
                    chosen[masks[k]] = k
            else:
                mat = np.array(masks)
                if strategy.startswith("specific"):
                    lens = np.array([u.context_length for u in units])[:, None]
                    best = np.where(mat, lens, -1).max(axis=0)
                    mat &= lens == best
                if strategy == "specific":
                    first = np.argmax(mat, axis=0)
                    chosen = np.where(mat.any(axis=0), first, -1)
                else:
                    count = mat.sum(axis=0)
                    pick = (rng.random(len(pos)) * count).astype(np.int64)
                    rank = np.cumsum(mat, axis=0) - 1
                    hit = mat & (rank == pick)
                    chosen = np.where(count > 0, np.argmax(hit, axis=0), -1)
            for k, u in enumerate(units):
                sel = pos[chosen == k]
                if len(sel) == 0:
                    continue
                if len(u.members) == 1:
                    entry[sel] = u.entry
                else:
                    cum = np.array(u.cumulative[:-1])
                    entry[sel] = u.entry + np.searchsorted(cum, rng.random(len(sel)), side="right")
        total = int(self._lengths[entry].sum())
        if total > self.size_limit:
            raise self._limit_error(total, step, word.codes.count)
        return entry

    def _step_general(self, word: Word, step: int, trace: Trace | None = None) -> Word:
        """The reference interpreter, module by module; with ``trace``, fills in each new module's origin."""
        codes = word.codes
        n = len(codes)
        params = word.params if word.params is not None else [None] * n
        parametric = self.parametric
        units_by = self.units
        match = bracket_matches(codes, self._lb, self._rb) if self.has_context else None
        strategy = self.model.resolve
        rng = self.env.rng
        limit = self.size_limit
        out_codes: list[str] = []
        out_params: list = []
        append_c = out_codes.append
        append_p = out_params.append
        extend_p = out_params.extend
        size = 0
        tracing = trace is not None
        if tracing:
            parents, made_by = trace.parents, trace.productions
        for i in range(n):
            c = codes[i]
            units = units_by.get(c)
            if units is None:
                append_c(c)
                if parametric:
                    append_p(params[i])
                if tracing:
                    parents.append(i)
                    made_by.append(None)
                size += 1
                continue
            p = params[i]
            arity = len(p) if p is not None else 0
            chosen = None
            values: tuple = ()
            candidates = None
            for u in units:
                if u.arity != arity:
                    continue
                if u.left or u.right:
                    ctx = self._context(codes, params, match, i, u)
                    if ctx is None:
                        continue
                    vals = ctx
                else:
                    vals = p if p is not None else ()
                if u.cond is not None:
                    try:
                        ok = u.cond((float(ord(c)), *p) if u.keyed and p else None, *vals)
                    except RUNTIME_ERRORS as exc:
                        raise self._eval_error(u.production, exc, c, p, step, vals) from None
                    if not ok:
                        continue
                if strategy == "first":
                    chosen, values = u, vals
                    break
                if candidates is None:
                    candidates = []
                candidates.append((u, vals))
            if candidates:
                if strategy in ("specific", "specific-random"):
                    best = max(u.context_length for u, _ in candidates)
                    candidates = [cv for cv in candidates if cv[0].context_length == best]
                    chosen, values = candidates[0] if strategy == "specific" or len(candidates) == 1 \
                        else candidates[int(rng.random() * len(candidates))]
                else:  # random
                    chosen, values = candidates[int(rng.random() * len(candidates))] if len(candidates) > 1 \
                        else candidates[0]
            if chosen is None:
                append_c(c)
                if parametric:
                    append_p(p)
                if tracing:
                    parents.append(i)
                    made_by.append(None)
                size += 1
                continue
            members = chosen.members
            if len(members) == 1:
                m = members[0]
            else:
                m = members[bisect_right(chosen.cumulative, rng.random())]
            append_c(m.codes)
            if tracing:
                parents.extend([i] * m.length)
                made_by.extend([m.production] * m.length)
            size += m.length
            if size > limit:
                raise self._limit_error(size, step, codes.count)
            if parametric:
                if m.constant:
                    extend_p(m.succ)
                else:
                    try:
                        extend_p(m.succ((float(ord(c)), *p) if chosen.keyed and p else None, *values))
                    except RUNTIME_ERRORS as exc:
                        raise self._eval_error(m.production, exc, c, p, step, values) from None
        return Word(self.alphabet, "".join(out_codes), out_params if parametric else None)

    def _context(self, codes: str, params: list, match: list[int], i: int, u: _Unit) -> tuple | None:
        """Parameter values of left context, strict predecessor and right context, or None if no match.

        Bracket-aware (cpfg/L-Py): looking left, a whole branch ``[...]`` is skipped and a ``[`` is
        stepped over to the parent; looking right, a branch is skipped and a ``]`` ends the search.
        """
        ignore, lb, rb = self._ignore, self._lb, self._rb
        left_vals: list = []
        if u.left:
            j = i - 1
            k = len(u.left) - 1
            while k >= 0:
                if j < 0:
                    return None
                cj = codes[j]
                if cj in ignore:
                    j -= 1
                    continue
                want, arity = u.left[k]
                if cj == rb and want != rb:
                    j = match[j] - 1 if match[j] >= 0 else j - 1
                    continue
                if cj == lb and want != lb:
                    j -= 1
                    continue
                pj = params[j]
                if cj != want or (len(pj) if pj is not None else 0) != arity:
                    return None
                if pj:
                    left_vals.append(pj)
                k -= 1
                j -= 1
            left_vals.reverse()
        right_vals: list = []
        if u.right:
            j = i + 1
            n = len(codes)
            for want, arity in u.right:
                while True:
                    if j >= n:
                        return None
                    cj = codes[j]
                    if cj in ignore:
                        j += 1
                        continue
                    if cj == lb and want != lb:
                        j = match[j] + 1 if match[j] >= 0 else j + 1
                        continue
                    break
                if cj == rb and want != rb:
                    return None
                pj = params[j]
                if cj != want or (len(pj) if pj is not None else 0) != arity:
                    return None
                if pj:
                    right_vals.append(pj)
                j += 1
        p = params[i]
        vals: list = []
        for t in left_vals:
            vals.extend(t)
        if p:
            vals.extend(p)
        for t in right_vals:
            vals.extend(t)
        return tuple(vals)

    def _eval_error(self, prod: Production, exc: Exception, code: str, p, step: int,
                    values: tuple = ()) -> EvaluationError:
        """An arithmetic failure, with its caret on the innermost failing sub-expression (``x/0``) when
        walking the production's expressions with the module's ``values`` finds it, else on the production."""
        what = "division by zero" if isinstance(exc, ZeroDivisionError) else str(exc)
        module = Module(self.alphabet.name(code), p)
        bindings = {**self.model.settings_dict, **dict(zip(prod.formal_names(), values, strict=False))}
        key = (float(ord(code)), *p) if p else ()
        exprs = [*([prod.condition] if prod.condition is not None else []),
                 *(a for t in prod.successor for a in t.args or ())]
        where = next((f for f in (_failing(e, bindings, self.env, key) for e in exprs) if f is not None), prod)
        return EvaluationError(_diag(self.model, f"{what} (rewriting {module} at derivation step {step})",
                                     where.line, where.column))


def _failing(expr, bindings: dict, env: Env, key: tuple):
    """The innermost sub-expression of ``expr`` whose evaluation fails (None when ``expr`` evaluates)."""
    try:
        evaluate(expr, bindings, env, key)
        return None
    except (*RUNTIME_ERRORS, KeyError):
        pass
    return next((f for f in (_failing(c, bindings, env, key) for c in children(expr)) if f is not None), expr)


def _diag(model: LSystem, message: str, line: int = 0, column: int = 0):
    lines = model.source_text.splitlines()
    source_line = lines[line - 1] if 1 <= line <= len(lines) else ""
    return Diagnostic(message, model.name, max(1, line), max(1, column), source_line)


def compile_lsystem(model: LSystem, size_limit: int | None = None, work_limit: int | None = None) -> CompiledLSystem:
    return CompiledLSystem(model, size_limit, work_limit)
