"""Mutation of cell programs: rule predicates (K.1), state constants (K.2), successor lists (K.3), geom
parameters (K.4), and crossover; every mutant parses and passes the cell checker."""

from __future__ import annotations

import random

from lsys_studio.evolve import Probabilities, crossover_cells, mutate_cell
from lsys_studio.lang.cell_model import Decl, ModuleDef, cells_text, structure
from lsys_studio.lang.cell_parser import parse_cell
from lsys_studio.lang.expr import expr_text, is_boolean


def _modules(program):
    return {d.name: d for _path, d in program.walk() if isinstance(d, ModuleDef)}


def _kids(program, keys, n=40, value=0.5, seed=2):
    rng = random.Random(seed)
    return [mutate_cell(program, rng, Probabilities.only(*keys, value=value)) for _ in range(n)]


def test_k1_rule_predicates_mutate_and_stay_conditions(chords_cell):
    before = [expr_text(r.predicate) for r in _modules(chords_cell)["triad"].rules]
    changed = 0
    for k in _kids(chords_cell, ["K.1"]):
        rules = _modules(k.model)["triad"].rules
        assert all(is_boolean(r.predicate) for r in rules)
        changed += [expr_text(r.predicate) for r in rules] != before
        assert structure([r.calcs for r in rules]) == structure([r.calcs for r in _modules(chords_cell)["triad"].rules])
    assert changed > 10


def test_k2_state_constants_move_by_a_random_amount(chords_cell):
    def inits(program):
        return {(m, b.name): expr_text(b.init) for m, d in _modules(program).items() for b in d.body
                if isinstance(b, Decl) and b.init is not None}

    parent = inits(chords_cell)
    seen = set()
    for k in _kids(chords_cell, ["K.2"], value=0.5):
        child = inits(k.model)
        assert child.keys() == parent.keys()
        seen.update(key for key in child if child[key] != parent[key])
        assert child[("diminished", "filterf")] == "fm"  # a name, not a constant: untouched
    assert ("triad", "volume") in seen and ("diminished", "volume") in seen


def test_k3_successor_lists_gain_lose_and_change_cells(chords_cell):
    seen = set()
    for k in _kids(chords_cell, ["K.3"], n=60, value=1.0):
        for m, d in _modules(k.model).items():
            for r in d.rules:
                if r.successor is not None:
                    seen.add((m, cells_text(r.successor).split("(")[0].strip()))
        assert all(op.startswith("K.3 (A.") for op in k.operations)
    assert ("triad", "") in seen  # A.1: the triad now dies instead of becoming diminished
    assert ("diminished", "triad") in seen or ("diminished", "diminished") in seen  # A.4 on an empty list


def test_k3_new_cells_get_arguments_for_their_public_state(chords_cell):
    for k in _kids(chords_cell, ["K.3"], n=60, value=1.0):
        for d in _modules(k.model).values():
            for r in d.rules:
                for c in r.successor or ():
                    if c.name == "diminished":
                        assert c.args is not None and len(c.args) == 1


def test_k4_geom_parameters_mutate(chords_cell):
    parent = [expr_text(a) for g in _modules(chords_cell)["triad"].geom for a in g.args or ()]
    changed = sum([expr_text(a) for g in _modules(k.model)["triad"].geom for a in g.args or ()] != parent
                  for k in _kids(chords_cell, ["K.4"], value=0.3))
    assert changed > 10


def test_cell_mutants_parse_back_to_the_same_program(chords_cell):
    rng = random.Random(5)
    for _ in range(100):
        k = mutate_cell(chords_cell, rng)
        assert parse_cell(k.text).to_text() == k.text


def test_cell_crossover_takes_each_module_whole_from_one_parent(chords_cell):
    other = mutate_cell(chords_cell, random.Random(1), Probabilities().scaled(4)).model
    picks = set()
    for seed in range(12):
        cross = crossover_cells(chords_cell, other, random.Random(seed))
        for name, d in _modules(cross.model).items():
            assert structure(d) in (structure(_modules(chords_cell)[name]), structure(_modules(other)[name]))
        picks.update(cross.operations)
    assert {"X: root::piece::triad from A", "X: root::piece::triad from B"} <= picks
