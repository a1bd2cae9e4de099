"""Mutation and crossover of ``.cell`` genotypes (chapter 10's operators carried over to the cell programs
of chapter 9): rule predicates (K.1), state constants (K.2), successor lists and axioms (K.3, with the
successor operations of A.1-A.4 and bracket balancing), geom parameters (K.4), calculations and cell
arguments (K.5). Each of these expressions mutates as a whole, at one node, with the D.1-D.5 changes.

Variables swapped or introduced are the numeric state a cell can see (its own public and private state,
its systems' state, ``age``); a new cell in a successor gets as many arguments as its definition has public
state. Mutants are printed with ``CellProgram.to_text()`` and parsed back (the checker runs), so every mutant
is a valid program.
"""

from __future__ import annotations

import random
from collections.abc import Collection, Sequence
from dataclasses import replace

from lsys_studio.evolve.mutant import Mutant, RoundTripError, first_valid
from lsys_studio.evolve.mutate_lsys import MAX_SUCCESSOR
from lsys_studio.evolve.operators import (
    Mutator,
    balance,
    mutate_expr,
    numbers_in,
    random_operand,
    sequence_op,
)
from lsys_studio.evolve.probabilities import Probabilities
from lsys_studio.lang.cell_check import BUILTINS, Resolver, scope_vars
from lsys_studio.lang.cell_model import ROOT, CellProgram, CellRef, Decl, Init, ModuleDef, Rule, SystemDef
from lsys_studio.lang.cell_parser import parse_cell
from lsys_studio.lang.expr import Expr

__all__ = ["mutate_cell", "crossover_cells", "validated_cell"]

_NUMERIC = ("real", "integer")
_BRACKETS = {"[": ("[", True), "]": ("[", False), "(": ("(", True), ")": ("(", False)}
_CLOSER = {"[": "]", "(": ")"}


def validated_cell(program: CellProgram) -> tuple[CellProgram, str]:
    """Print, parse (and check) back, print again: the parsed program and its text (the prints must agree)."""
    text = program.to_text()
    parsed = parse_cell(text, program.name, program.folder, system=program.top)
    again = parsed.to_text()
    if again != text:
        raise RoundTripError(f"printed cell program does not survive a round trip:\n--- printed\n{text}"
                             f"--- parsed and printed again\n{again}")
    return parsed, text


def _own_numeric(d: ModuleDef | SystemDef) -> list[str]:
    names = [p.name for p in d.params if p.type in _NUMERIC]
    names += [b.name for b in d.body if isinstance(b, Decl) and b.type in _NUMERIC]
    return names


class _CellMutation:
    def __init__(self, m: Mutator, program: CellProgram, psi: Collection[str] | None):
        self.m = m
        self.program = program
        self.resolver = Resolver(program)
        self.psi = set(psi) if psi is not None else None
        exprs: list[Expr] = []
        for d in (program.root, *(d for _path, d in program.walk())):
            for b in d.body:
                e = b.init if isinstance(b, Decl) else b.expr
                if e is not None:
                    exprs.append(e)
        m.constants = tuple(sorted({abs(v) for v in numbers_in(exprs)})) or (1.0,)

    # ---- scope
    def names(self, path: tuple[str, ...], d: ModuleDef | SystemDef) -> list[str]:
        """Numeric state a definition at ``path`` (its own path) can read. ``age`` and ``time`` are left to
        predicates (K.1): both are 0 at birth, so swapped into a calculation or a geom they mostly divide by
        zero."""
        system = path if isinstance(d, SystemDef) else path[:-1]
        outer = [n for n, (t, _o) in scope_vars(self.resolver, self.resolver.system_path(system)).items()
                 if t in _NUMERIC]
        own = _own_numeric(d)
        return list(dict.fromkeys([*own, *outer]))

    def cells(self, scope: tuple[str, ...]) -> list[str]:
        """Cells a successor in the system at ``scope`` may name (only those with numeric public state)."""
        out = []
        for name in self.resolver.visible_cells(scope):
            t = self.resolver.lookup(name, scope)
            if t is not None and t.defn is not None and all(p.type in _NUMERIC for p in t.defn.params):
                if self.psi is None or name in self.psi:
                    out.append(name)
        return list(dict.fromkeys(out))

    def new_cell(self, scope: tuple[str, ...], names: Sequence[str]) -> CellRef | None:
        options = self.cells(scope)
        if not options:
            return None
        name = self.m.rng.choice(options)
        d = self.resolver.lookup(name, scope).defn
        if not d.params:
            return CellRef(name, () if d.has_parens else None)
        return CellRef(name, tuple(random_operand(self.m, names) for _ in d.params))

    # ---- pieces
    def cell_list(self, cells: tuple[CellRef, ...], scope, names, where: str) -> tuple[CellRef, ...]:
        """K.3: one of A.1-A.4 on a successor list or axiom, then brackets balanced; arguments mutate (D)."""
        m = self.m
        out = list(cells)
        if m.chance("K.3") and len(out) < MAX_SUCCESSOR:
            op = m.rng.choice(("A.1", "A.2", "A.3", "A.4"))
            mark = len(m.log)
            out = sequence_op(m, out, op, name=lambda c: c.name, new_item=lambda: self.new_cell(scope, names),
                              where=where)
            m.log[mark:] = [f"K.3 ({e})" for e in m.log[mark:]]
            out = balance(out, m.rng, lambda c: _BRACKETS.get(c.name), lambda k: CellRef(_CLOSER[k]))
        return tuple(replace(c, args=tuple(mutate_expr(m, a, names, key="K.5", where=f"{where}, {c.name}")
                                           for a in c.args)) if c.args else c for c in out)

    def body(self, items, names, where: str):
        out = []
        for b in items:
            if isinstance(b, Decl) and b.init is not None and b.type in _NUMERIC:
                b = replace(b, init=mutate_expr(self.m, b.init, names, key="K.2", kinds=("D.2",),
                                                where=f"{where}, {b.name}"))
            elif isinstance(b, Init):
                b = replace(b, expr=mutate_expr(self.m, b.expr, names, key="K.2", kinds=("D.2",),
                                                where=f"{where}, {'='.join(b.targets)}"))
            out.append(b)
        return tuple(out)

    def rule(self, r: Rule, scope, names, where: str) -> Rule:
        m = self.m
        bound = [n for p in (r.context.patterns() if r.context is not None else ()) for n in (p.params or ())]
        rnames = [*names, *bound]
        pred = r.predicate
        if pred is not None:
            pred = mutate_expr(m, pred, [*rnames, *BUILTINS[:2]], boolean=True, key="K.1",
                               where=f"predicate of {where}")
        calcs = tuple(replace(c, expr=mutate_expr(m, c.expr, rnames, key="K.5", where=f"{where}, {c.target}"))
                      for c in r.calcs)
        succ = r.successor
        if succ is not None:
            succ = self.cell_list(succ, scope, rnames, f"successor of {where}")
        return replace(r, predicate=pred, calcs=calcs, successor=succ)

    def definition(self, path: tuple[str, ...], d):
        names = self.names(path, d)
        label = "::".join(p for p in path[1:]) or d.name
        if isinstance(d, ModuleDef):
            scope = self.resolver.system_path(path[:-1])
            rules = tuple(self.rule(r, scope, names, f"rule {i + 1} of {label}") for i, r in enumerate(d.rules))
            return replace(d, body=self.body(d.body, names, label), rules=rules, geom=self.geom(d.geom, names, label))
        items = []
        for item in d.items:
            if isinstance(item, ModuleDef | SystemDef):
                item = self.definition((*path, item.name), item)
            items.append(item)
        body = iter(self.body([i for i in items if isinstance(i, Decl | Init)], names, label))
        items = [next(body) if isinstance(i, Decl | Init) else i for i in items]
        axiom = self.cell_list(d.axiom, path, names, f"axiom of {label}") if d.axiom else d.axiom
        return replace(d, items=tuple(items), geom=self.geom(d.geom, names, label), axiom=axiom)

    def geom(self, geom, names, where: str):
        return tuple(replace(g, args=tuple(mutate_expr(self.m, a, names, key="K.4", where=f"geom of {where}, {g.name}")
                                           for a in g.args)) if g.args else g for g in geom)

    def run(self) -> CellProgram:
        return replace(self.program, root=self.definition((ROOT,), self.program.root))


def mutate_cell(program: CellProgram, rng: random.Random, probabilities: Probabilities | None = None,
                psi: Collection[str] | None = None, *, attempts: int = 50) -> Mutant:
    """A valid child of a cell program (``psi``: the cells successors may gain; default all)."""
    probabilities = probabilities or Probabilities()

    def draw() -> tuple[CellProgram, list[str]]:
        m = Mutator(rng, probabilities)
        return _CellMutation(m, program, psi).run(), m.log

    return first_valid(draw, validated_cell, attempts=attempts, failure=f"no valid mutant of {program.name}",
                       parent_text=program.to_text())


def crossover_cells(a: CellProgram, b: CellProgram, rng: random.Random, *, attempts: int = 20) -> Mutant:
    """A child of two cell programs: each definition both parents have (by scope path) comes whole from one
    of them, chosen at random (systems are crossed recursively); everything else comes from ``a``."""
    def draw() -> tuple[CellProgram, list[str]]:
        log: list[str] = []
        return replace(a, root=_cross_system(a.root, b.root, rng, log, "root")), log

    return first_valid(draw, validated_cell, attempts=attempts,
                       failure=f"no valid crossover of {a.name} and {b.name}")


def _cross_system(sa: SystemDef, sb: SystemDef, rng: random.Random, log: list[str], where: str) -> SystemDef:
    items = []
    for item in sa.items:
        other = sb.find(item.name) if isinstance(item, ModuleDef | SystemDef) else None
        if other is None or other.kind != item.kind:
            items.append(item)
        elif isinstance(item, SystemDef):
            items.append(_cross_system(item, other, rng, log, f"{where}::{item.name}"))
        else:
            pick = rng.choice(("A", "B"))
            items.append(item if pick == "A" else other)
            log.append(f"X: {where}::{item.name} from {pick}")
    return replace(sa, items=tuple(items))
