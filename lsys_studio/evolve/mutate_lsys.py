"""Mutation and crossover of ``.lsys`` genotypes (thesis 10.3): successors (A.1-A.4), the production set
(B.1-B.4, with the probability redistribution formulas), conditions (C.1-C.2), expressions (D.1-D.5),
and ages and development functions of timed modules (10.3.3).

Mutants are made on the immutable model (``dataclasses.replace``), printed with ``LSystem.to_text()`` and
parsed back, so every mutant is a valid program; the printed text must parse to a model that prints the
same text. A seeded ``random.Random`` makes every run repeatable.
"""

from __future__ import annotations

import math
import random
from collections import Counter
from collections.abc import Collection, Sequence
from dataclasses import dataclass, replace

from lsys_studio.errors import LSysError
from lsys_studio.evolve.mutant import Mutant, RoundTripError, first_valid
from lsys_studio.evolve.operators import (
    Mutator,
    balance,
    make_num,
    mutate_expr,
    mutate_sequence,
    negate_comparison,
    numbers_in,
    random_comparison,
    random_operand,
    rename_vars,
)
from lsys_studio.evolve.probabilities import OPERATORS, Probabilities
from lsys_studio.lang.expr import Expr, Var, evaluate, expr_text, is_constant
from lsys_studio.lang.functions import CONSTANTS
from lsys_studio.lang.lsys_parser import parse_lsys, split_run
from lsys_studio.lang.lsystem_model import LSystem, ModuleTemplate, Pattern, Production, word_text
from lsys_studio.music.commands import BY_NAME

__all__ = ["mutate_lsystem", "crossover_lsystems", "validated",
           "program_text",
           "split_production", "delete_production", "change_probability", "sigma_interval", "alphabet_of",
           "MAX_SUCCESSOR", "MAX_PRODUCTIONS"]

MAX_SUCCESSOR = 64  # A.2/A.4 never grow a successor beyond this many modules
MAX_PRODUCTIONS = 64  # B.1/B.2/C.1 never grow a production set beyond this
NEW_PARAMS_LIMIT = 2  # a module from psi never seen before gets 0..this many parameters (10.3.2)
_WEIGHT_DIGITS = 6  # weights are printed rounded; the rounding residue goes to the largest weight
_MIN_WEIGHT = 1e-3  # B.4 keeps every probability at least this far from 0
_BRACKETS = {"[": ("[", True), "]": ("[", False), "(": ("(", True), ")": ("(", False)}
_CLOSER = {"[": "]", "(": ")"}


# ---------------------------------------------------------------- validation

def program_text(model: LSystem) -> str:
    """``model.to_text()`` without re-declaring the names of ``equiv`` statements in ``module`` (the parser
    declares those itself, and ``module`` cannot name a note such as ``F#2``)."""
    return _printable(model).to_text()


def _printable(model: LSystem) -> LSystem:
    aliases = {n for base, names in model.equiv for n in (base, *names)}
    declared = tuple(n for n in model.declared if n not in aliases)
    systems = tuple((k, _printable(v)) for k, v in model.systems)
    return replace(model, declared=declared, systems=systems)


def validated(model: LSystem) -> tuple[LSystem, str]:
    """Print, parse back and print again: the parsed model and its text (the two prints must agree)."""
    text = program_text(model)
    parsed = parse_lsys(text, model.name, model.folder)
    again = program_text(parsed)
    if again != text:
        raise RoundTripError(f"printed program does not survive a round trip:\n--- printed\n{text}"
                             f"--- parsed and printed again\n{again}")
    return parsed, text


# ---------------------------------------------------------------- the alphabet of a system

@dataclass(frozen=True)
class _Alphabet:
    symbols: tuple[str, ...]  # V in order of first appearance
    arity: dict[str, int]
    constants: tuple[float, ...]


def alphabet_of(model: LSystem) -> tuple[str, ...]:
    """V: every symbol of the system (axiom, predecessors, contexts, successors, declarations)."""
    return _alphabet(model).symbols


def _alphabet(model: LSystem) -> _Alphabet:
    names: list[str] = []
    arities: dict[str, Counter] = {}

    def see(name: str, arity: int) -> None:
        names.append(name)
        arities.setdefault(name, Counter())[arity] += 1

    exprs: list[Expr] = []
    for t in model.axiom:
        see(t.name, len(t.args) if t.args is not None else 0)
        exprs.extend(t.args or ())
    for p in model.productions:
        for pat in (*p.left, p.strict, *p.right):
            see(pat.name, pat.arity)
        for t in p.successor:
            see(t.name, len(t.args) if t.args is not None else 0)
            exprs.extend(t.args or ())
        if p.condition is not None:
            exprs.append(p.condition)
    for name in model.declared:
        names.append(name)
    for base, aliases in model.equiv:
        names.extend((base, *aliases))
    arity = {n: c.most_common(1)[0][0] for n, c in arities.items()}
    consts = tuple(sorted({abs(v) for v in numbers_in(exprs) if math.isfinite(v)})) or (1.0,)
    return _Alphabet(tuple(dict.fromkeys(names)), arity, consts)


def _declare(model: LSystem, names: Collection[str]) -> LSystem:
    """Add ``module`` declarations for the multi-character names from psi a mutation introduced."""
    declared = list(model.declared)
    for name in sorted(names):
        if len(name) < 2 or not name[0].isalpha() or name in declared:
            continue
        try:
            single = split_run(name, set(declared)) == [(name, 0)]
        except ValueError:
            single = False
        if not single:
            declared.append(name)
    return model if declared == list(model.declared) else replace(model, declared=tuple(declared))


# ---------------------------------------------------------------- the thesis's probability formulas

def _group(prods: Sequence[Production], index: int) -> list[int]:
    key = prods[index].group_key()
    return [i for i, p in enumerate(prods) if p.group_key() == key]


def _tidy_weights(prods: list[Production], members: list[int]) -> None:
    """Round the group's weights for printing and give the rounding residue to the largest one."""
    if not members or prods[members[0]].weight is None:
        return
    ws = [round(prods[i].weight, _WEIGHT_DIGITS) for i in members]
    big = max(range(len(ws)), key=ws.__getitem__)
    ws[big] = round(ws[big] + (1.0 - math.fsum(ws)), _WEIGHT_DIGITS + 3)
    for i, w in zip(members, ws, strict=True):
        prods[i] = replace(prods[i], weight=w)


def split_production(prods: Sequence[Production], index: int, fraction: float,
                     successor: Sequence[ModuleTemplate]) -> tuple[Production, ...]:
    """B.1: p_n becomes p'_n (same successor, probability ``fraction`` * pi(p_n)) followed by p'*_n
    (``successor``, the rest of pi(p_n)); a deterministic production counts as pi = 1."""
    if not 0 < fraction < 1:
        raise ValueError("the split fraction must be in (0, 1)")
    p = prods[index]
    pi = p.weight if p.weight is not None else 1.0
    first = replace(p, weight=pi * fraction)
    second = replace(p, successor=tuple(successor), weight=pi - pi * fraction)
    out = [*prods[:index], first, second, *prods[index + 1:]]
    _tidy_weights(out, _group(out, index))
    return tuple(out)


def delete_production(prods: Sequence[Production], index: int) -> tuple[Production, ...]:
    """B.3: remove p_n; each remaining production of its stochastic group Q gains pi(p_n)/|Q|."""
    p = prods[index]
    members = [i for i in _group(prods, index) if i != index]
    out = list(prods)
    if p.weight is not None and members:
        share = p.weight / len(members)
        for i in members:
            out[i] = replace(out[i], weight=out[i].weight + share)
    del out[index]
    if members:
        _tidy_weights(out, _group(out, members[0] - (members[0] > index)))
    return tuple(out)


def sigma_interval(prods: Sequence[Production], index: int) -> tuple[float, float]:
    """B.4's range for sigma: (-pi(p_n), 1 - pi(p_n)), narrowed so no sibling's pi(p_k) - sigma/|Q| falls
    to 0 or below (the thesis's interval alone allows that when |Q| > 1)."""
    p = prods[index]
    q = [prods[i].weight for i in _group(prods, index) if i != index]
    if p.weight is None or not q:
        return 0.0, 0.0
    return -p.weight, min(1.0 - p.weight, len(q) * min(q))


def change_probability(prods: Sequence[Production], index: int, sigma: float) -> tuple[Production, ...]:
    """B.4: pi(p_n*) = pi(p_n) + sigma and pi(p_k*) = pi(p_k) - sigma/|Q| for the rest of the group."""
    lo, hi = sigma_interval(prods, index)
    if not lo < sigma < hi:
        raise ValueError(f"sigma {sigma:g} is outside ({lo:g}, {hi:g})")
    members = _group(prods, index)
    q = [i for i in members if i != index]
    out = list(prods)
    out[index] = replace(out[index], weight=out[index].weight + sigma)
    for i in q:
        out[i] = replace(out[i], weight=out[i].weight - sigma / len(q))
    _tidy_weights(out, members)
    return tuple(out)


# ---------------------------------------------------------------- one system

class _SystemMutation:
    """Mutation of one L-system (the file's main one, or an ``lsystem`` block)."""

    def __init__(self, m: Mutator, model: LSystem, psi: Collection[str] | None):
        self.m = m
        self.model = model
        self.alpha = _alphabet(model)
        pool = self.alpha.symbols if psi is None else list(psi)
        self.psi = tuple(s for s in pool if s not in ("]", ")"))
        self.mutable = set(pool)
        m.constants = self.alpha.constants
        self.introduced: set[str] = set()

    # ---- modules
    def new_template(self, names: Sequence[str]) -> ModuleTemplate | None:
        if not self.psi:
            return None
        name = self.m.rng.choice(self.psi)
        k = self.alpha.arity.get(name)
        if k is None:
            k = self.m.rng.randint(0, NEW_PARAMS_LIMIT) if name[0].isalpha() else 0
            self.introduced.add(name)
        if name in _BRACKETS:
            k = 0
        args = tuple(random_operand(self.m, names) for _ in range(k)) if k else None
        return ModuleTemplate(name, args)

    def word(self, word: Sequence[ModuleTemplate], names: Sequence[str], where: str) -> tuple[ModuleTemplate, ...]:
        m = self.m
        out = mutate_sequence(m, word, name=lambda t: t.name, mutable=self.mutable.__contains__,
                              new_item=lambda: self.new_template(names),
                              limit=max(MAX_SUCCESSOR, len(word)), where=where)
        out = balance(out, m.rng, lambda t: _BRACKETS.get(t.name), lambda k: ModuleTemplate(_CLOSER[k]))
        result = []
        for t in out:
            if t.args:
                args = tuple(mutate_expr(m, a, names, where=f"{where}, {t.name}") for a in t.args)
                t = replace(t, args=_in_command_range(t.name, args) if args != t.args else args)
            age = t.age
            if age is not None and m.chance("T.1"):
                new_age = _mutate_age(m, age, names)
                m.note("T.1", f"birth age of '{t.name}' in {where}: {expr_text(age)} => {expr_text(new_age)}")
                t = replace(t, age=new_age)
            result.append(t)
        return tuple(result)

    # ---- the whole system
    def run(self) -> LSystem:
        model = self.model
        formals = model.formals
        axiom = self.word(model.axiom, formals, "the axiom")
        prods = [self.production_content(i, p) for i, p in enumerate(model.productions)]
        prods = self.conditions(prods)
        prods = self.production_set(prods)
        out = replace(model, axiom=axiom, productions=tuple(prods))
        if model.development:
            out = replace(out, development=tuple(self.development(g) for g in model.development))
        return _declare(out, self.introduced)

    def production_content(self, i: int, p: Production) -> Production:
        where = f"production {i + 1} ({p.strict.name})"
        succ = self.word(p.successor, p.formal_names(), where)
        p = replace(p, successor=succ)
        if p.terminal_age is not None and self.m.chance("T.1"):
            new = _perturb_age(p.terminal_age, self.m.rng, terminal=True)
            self.m.note("T.1", f"terminal age of {where}: {p.terminal_age:g} => {new:g}")
            p = replace(p, terminal_age=new)
        return p

    def development(self, g):
        names = (*g.params, g.age, g.terminal)
        return replace(g, expr=mutate_expr(self.m, g.expr, names, key="T.2", where=f"g_{g.symbol}"))

    def conditions(self, prods: list[Production]) -> list[Production]:
        """C.2: a condition mutates once for its whole stochastic group, so the group stays one group."""
        done: dict[tuple, Expr] = {}
        out = []
        for i, p in enumerate(prods):
            if p.condition is None:
                out.append(p)
                continue
            key = p.group_key()
            if key not in done:
                done[key] = mutate_expr(self.m, p.condition, p.formal_names(), boolean=True, key="C.2",
                                        where=f"condition of production {i + 1}")
            out.append(replace(p, condition=done[key]))
        return out

    def production_set(self, prods: list[Production]) -> list[Production]:
        m, rng = self.m, self.m.rng
        i = 0  # B.3 deletion
        while i < len(prods):
            if m.chance("B.3"):
                m.note("B.3", f"deleted production {prods[i].to_text().rstrip(';')}")
                prods = list(delete_production(prods, i))
            else:
                i += 1
        for i in range(len(prods)):  # B.4 probability change
            lo, hi = sigma_interval(prods, i)
            lo, hi = lo + _MIN_WEIGHT, hi - _MIN_WEIGHT
            if lo < hi and m.chance("B.4"):
                sigma = rng.uniform(lo, hi)
                old = prods[i].weight
                prods = list(change_probability(prods, i, sigma))
                m.note("B.4", f"probability of production {i + 1} ({prods[i].strict.name}) {old:g} => "
                              f"{prods[i].weight:g}")
        i = 0  # B.1 split into two stochastic productions
        while i < len(prods):
            p = prods[i]
            group = _group(prods, i)
            splittable = p.weight is not None or len(group) == 1
            if splittable and len(prods) < MAX_PRODUCTIONS and m.chance("B.1"):
                succ = self.forced_successor(p, f"the split of production {i + 1}")
                frac = rng.uniform(0.2, 0.8)
                prods = list(split_production(prods, i, frac, succ))
                m.note("B.1", f"split production {i + 1} ({p.strict.name}) into weights "
                              f"{prods[i].weight:g} and {prods[i + 1].weight:g}")
                i += 2
                continue
            i += 1
        i = 0  # C.1 split into two conditional productions
        while i < len(prods):
            p = prods[i]
            if (p.condition is None and p.weight is None and p.strict.params and len(prods) < MAX_PRODUCTIONS
                    and m.chance("C.1")):
                names = p.strict.params
                cond = random_comparison(m, names)
                other = negate_comparison(cond) if rng.random() < 0.6 else random_comparison(m, names)
                succ = self.forced_successor(p, f"the conditional split of production {i + 1}")
                prods[i:i + 1] = [replace(p, condition=cond), replace(p, condition=other, successor=succ)]
                m.note("C.1", f"production {i + 1} ({p.strict.name}) split on {expr_text(cond)} / "
                              f"{expr_text(other)}")
                i += 2
                continue
            i += 1
        return self.creation(prods)

    def creation(self, prods: list[Production]) -> list[Production]:
        """B.2: a symbol with only its implicit identity production gets one, its successor drawn from psi."""
        m = self.m
        have = {p.strict.name for p in prods}
        for sym in self.alpha.symbols:
            if sym in have or sym in _BRACKETS or len(prods) >= MAX_PRODUCTIONS or not m.chance("B.2"):
                continue
            k = self.alpha.arity.get(sym, 0)
            taken = {n for n, _ in self.model.settings} | set(CONSTANTS)
            params = tuple(n for n in (f"x{j}" for j in range(1, 3 * k + 8)) if n not in taken)[:k]
            new = self.new_template(params)
            if new is None:
                continue
            if new.name == sym and k:  # the identity production, written out
                new = ModuleTemplate(sym, tuple(Var(0, 0, n) for n in params))
            prods.append(Production(Pattern(sym, params or None), (new,)))
            m.note("B.2", f"created {prods[-1].to_text().rstrip(';')}")
            have.add(sym)
        return prods

    def forced_successor(self, p: Production, where: str) -> tuple[ModuleTemplate, ...]:
        """A successor changed by at least one of A.1-A.4 (the mutated copy of B.1 and C.1)."""
        base = self.m.probabilities
        self.m.probabilities = Probabilities(tuple(
            (op.key, max(base[op.key], 0.25) if op.group == "successor" else base[op.key]) for op in OPERATORS))
        try:
            for _ in range(20):
                mark = len(self.m.log)
                succ = self.word(p.successor, p.formal_names(), where)
                if word_text(succ) != word_text(p.successor):
                    return succ
                del self.m.log[mark:]  # changes that cancelled out are not reported
            return (*p.successor, *((self.new_template(p.formal_names()),) if self.psi else ()))
        finally:
            self.m.probabilities = base


def _mutate_age(m: Mutator, age: Expr, names: Sequence[str]) -> Expr:
    """A constant birth age moves by a random amount proportional to it (10.3.3); an expression mutates."""
    if not is_constant(age):
        return mutate_expr(m, age, names)
    try:
        value = float(evaluate(age, {}))
    except (ArithmeticError, ValueError, LSysError):
        return age
    return make_num(_perturb_age(value, m.rng, terminal=False))


def _in_command_range(name: str, args: tuple[Expr, ...]) -> tuple[Expr, ...]:
    """A music command's constant arguments kept inside the range its table row gives (a mutated volume
    stays in 0..1, a controller number in 0..127, a count whole): the player would clamp them anyway, and
    the child's text then says what it plays."""
    command = BY_NAME.get(name)
    if command is None or not command.params:
        return args
    out = []
    for k, a in enumerate(args):
        param = command.params[min(k, len(command.params) - 1)] if command.variadic or k < len(command.params) \
            else None
        if param is None or not is_constant(a):
            out.append(a)
            continue
        try:
            value = float(evaluate(a, {}, None))
        except (LSysError, ArithmeticError, ValueError):
            out.append(a)
            continue
        clamped = min(max(value, param.low if param.low is not None else value),
                      param.high if param.high is not None else value)
        if param.integer:
            clamped = float(round(clamped))
        out.append(a if clamped == value else make_num(clamped))
    return tuple(out)


def _perturb_age(value: float, rng: random.Random, *, terminal: bool) -> float:
    """An age plus a random amount of up to half its size (a quarter beat for an age of 0); a terminal age
    stays above a quarter of its old value, so a mutation never makes a module live for no time at all."""
    scale = max(abs(value), 0.25)
    new = float(f"{value + rng.uniform(-0.5, 0.5) * scale:.3g}")
    if terminal:
        return max(new, value / 4 if value > 0 else 0.0625)
    return abs(new)


# ---------------------------------------------------------------- whole genotypes

def mutate_lsystem(model: LSystem, rng: random.Random, probabilities: Probabilities | None = None,
                   psi: Collection[str] | None = None, *, attempts: int = 50) -> Mutant:
    """A child of ``model``: each system's axiom and productions mutated with the given probabilities.

    ``psi`` is the mutable subset of the alphabet (10.3.1; default: all of V). A mutant that does not
    parse (e.g. a constant folded to a division by zero) or equals its parent is discarded and another
    one drawn, up to ``attempts`` times."""
    probabilities = probabilities or Probabilities()

    def draw() -> tuple[LSystem, list[str]]:
        m = Mutator(rng, probabilities)
        return _mutate_once(m, model, psi), m.log

    return first_valid(draw, validated, attempts=attempts, failure=f"no valid mutant of {model.name}",
                       parent_text=program_text(model))


def _mutate_once(m: Mutator, model: LSystem, psi) -> LSystem:
    main = _SystemMutation(m, model, psi).run()
    if not model.systems:
        return main
    blocks = []
    for key, block in model.systems:
        mark = len(m.log)
        new = _SystemMutation(m, block, psi).run()
        m.log[mark:] = [f"{entry} (lsystem {key})" for entry in m.log[mark:]]
        blocks.append((key, new))
    return replace(main, systems=tuple(blocks))


# ---------------------------------------------------------------- crossover (10.7.3)

def crossover_lsystems(a: LSystem, b: LSystem, rng: random.Random, *, attempts: int = 20) -> Mutant:
    """A child of two parents: each stochastic group of productions (all alternatives for one predecessor,
    context and condition, so weights still sum to 1) and the axiom come whole from one parent; a group
    both parents have may instead join the two successors at a point outside any bracket."""
    def draw() -> tuple[LSystem, list[str]]:
        log: list[str] = []
        child = _cross(a, b, rng, log)
        if a.systems or b.systems:
            blocks = dict(a.systems)
            for key, block in b.systems:
                blocks[key] = _cross(blocks[key], block, rng, log) if key in blocks else block
            child = replace(child, systems=tuple(blocks.items()))
        return child, log

    return first_valid(draw, validated, attempts=attempts, failure=f"no valid crossover of {a.name} and {b.name}")


def _groups(model: LSystem) -> dict[tuple, list[Production]]:
    out: dict[tuple, list[Production]] = {}
    for p in model.productions:
        out.setdefault(p.group_key(), []).append(p)
    return out


def _top_level_cuts(word: Sequence[ModuleTemplate]) -> list[int]:
    depth, cuts = 0, [0]
    for i, t in enumerate(word):
        b = _BRACKETS.get(t.name)
        if b is not None:
            depth += 1 if b[1] else -1
        if depth == 0:
            cuts.append(i + 1)
    return cuts


def _cross(a: LSystem, b: LSystem, rng: random.Random, log: list[str]) -> LSystem:
    ga, gb = _groups(a), _groups(b)
    keys = list(dict.fromkeys([*ga, *gb]))
    prods: list[Production] = []
    for key in keys:
        name = key[1][0]
        if key in ga and key in gb:
            pa, pb = ga[key], gb[key]
            if (len(pa) == len(pb) == 1 and pa[0].weight is None and (pa[0].successor or pb[0].successor)
                    and rng.random() < 0.5):
                mapping = dict(zip(pb[0].formal_names(), pa[0].formal_names(), strict=False))
                sb = [replace(t, args=tuple(rename_vars(x, mapping) for x in t.args) if t.args else t.args,
                              age=rename_vars(t.age, mapping) if t.age is not None else None)
                      for t in pb[0].successor]
                i, j = rng.choice(_top_level_cuts(pa[0].successor)), rng.choice(_top_level_cuts(sb))
                prods.append(replace(pa[0], successor=(*pa[0].successor[:i], *sb[j:])))
                log.append(f"X: joined the successors of '{name}' (first {i} modules of A, B's from {j})")
                continue
            pick = rng.choice(("A", "B"))
            prods.extend(pa if pick == "A" else pb)
            log.append(f"X: productions of '{name}' from {pick}")
        elif key in ga:
            if rng.random() < 0.5:
                prods.extend(ga[key])
                log.append(f"X: productions of '{name}' from A")
        elif rng.random() < 0.5:
            prods.extend(gb[key])
            log.append(f"X: productions of '{name}' from B")
    pick = rng.choice(("A", "B"))
    axiom = a.axiom if pick == "A" else b.axiom
    log.append(f"X: axiom from {pick}")
    settings = dict(b.settings)
    settings.update(a.settings)
    development = {g.symbol: g for g in b.development}
    development.update({g.symbol: g for g in a.development})
    child = replace(a, axiom=axiom, productions=tuple(prods), settings=tuple(settings.items()),
                    declared=tuple(dict.fromkeys([*a.declared, *b.declared])))
    if development:
        child = replace(child, development=tuple(development.values()))
    return child

