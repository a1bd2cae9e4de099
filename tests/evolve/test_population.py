"""Populations (thesis 10.4, 10.7.3, 11.8): generations of ~16 children rendered in worker processes,
selection, mating, undo, saving with lineage, and children dropped at the time and size limits."""

from __future__ import annotations

import json

import pytest

from lsys_studio.errors import UsageError
from lsys_studio.evolve import PARENT, Population, Probabilities, RenderOptions, RenderPool, RenderTask
from lsys_studio.lang.loader import load

OPTIONS = RenderOptions(time_limit=3.0, size_limit=50_000)


@pytest.fixture(scope="module")
def pool():
    with RenderPool(2) as p:
        yield p


def _pop(helpers, pool, name="eq_11_2_melody.lsys", **kw):
    kw.setdefault("seed", 3)
    kw.setdefault("options", OPTIONS)
    return Population(helpers.grammars / name, pool=pool, **kw)


def test_a_generation_is_a_parent_and_sixteen_rendered_children(helpers, pool):
    gen = _pop(helpers, pool).breed()
    assert gen.number == 1 and gen.parent.id == "g000" and gen.parent.ok
    kids = (*gen.children, *gen.dropped)
    assert sorted(c.id for c in kids) == [f"g001-c{k:02d}" for k in range(1, 17)]
    for c in gen.children:
        assert c.genotype.parents == ("g000",) and c.genotype.operations
        assert c.phenotype.performance is not None and c.phenotype.notes == len(c.phenotype.performance.notes())
    assert "generation 1: parent g000" in gen.listing()


def test_a_seed_makes_a_run_repeatable(helpers, pool):
    def run(seed):
        pop = _pop(helpers, pool, seed=seed)
        pop.breed()
        gen = pop.select(2)
        return [c.genotype.text for c in (*gen.children, *gen.dropped)]

    assert run(11) == run(11)
    assert run(11) != run(12)


def test_select_breeds_from_the_chosen_child_and_parent_breeds_again(helpers, pool):
    pop = _pop(helpers, pool)
    first = pop.breed()
    chosen = first.children[4]
    second = pop.select(4)
    assert second.number == 2 and second.parent.id == chosen.id
    assert all(c.genotype.parents == (chosen.id,) for c in second.children)
    third = pop.select(PARENT)  # more mutations of the same parent (10.4)
    assert third.parent.id == chosen.id and third.number == 3
    assert {c.genotype.text for c in third.children} != {c.genotype.text for c in second.children}


def test_mating_two_children_crosses_them_then_mutates(helpers, pool):
    pop = _pop(helpers, pool, name="markov_11_5_3.lsys", options=RenderOptions(steps=12, time_limit=3.0))
    gen = pop.breed()
    a, b = gen.children[0], gen.children[1]
    mated = pop.mate(0, 1)
    assert mated.parent.id == a.id and mated.mate.id == b.id
    for c in (*mated.children, *mated.dropped):
        assert c.genotype.parents == (a.id, b.id)
        assert any(op.startswith("X:") for op in c.genotype.operations)
    assert f"mated with {b.id}" in mated.listing()
    with pytest.raises(UsageError, match="two different children"):
        pop.mate(1, 1)


def test_undo_goes_back_a_generation(helpers, pool):
    pop = _pop(helpers, pool)
    first = pop.breed()
    pop.select(0)
    assert pop.undo() is first and pop.current is first
    assert pop.undo() is None and pop.current is None
    again = pop.breed()
    assert [c.genotype.text for c in again.children] == [c.genotype.text for c in first.children]
    with pytest.raises(UsageError):
        Population(helpers.grammars / "default.lsys", pool=pool).undo()


def test_probabilities_can_change_between_generations(helpers, pool):
    pop = _pop(helpers, pool)
    pop.breed()
    pop.probabilities = Probabilities.only("A.2", value=0.5)
    gen = pop.select(0)
    ops = {op.split(":")[0] for c in (*gen.children, *gen.dropped) for op in c.genotype.operations}
    assert ops == {"A.2"}


def test_children_that_outgrow_the_size_limit_are_dropped_with_the_reason(helpers, pool, tmp_path):
    germ = tmp_path / "grow.lsys"
    germ.write_text("set steps = 40;\naxiom: F;\nF -> F;\n")
    pop = Population(germ, pool=pool, seed=1, probabilities=Probabilities.only("A.2", value=0.6),
                     options=RenderOptions(time_limit=3.0, size_limit=10_000))
    gen = pop.breed()
    assert gen.dropped and all(c.reason.startswith("size limit: ") for c in gen.dropped)
    assert "10,000" in gen.dropped[0].reason
    assert "dropped  size limit" in gen.listing()


def test_a_germinal_genotype_that_does_not_develop_is_refused(tmp_path, pool):
    germ = tmp_path / "big.lsys"
    germ.write_text("set steps = 30;\naxiom: F;\nF -> F F;\n")
    with pytest.raises(UsageError, match="does not develop: size limit"):
        Population(germ, pool=pool, options=RenderOptions(size_limit=1000)).breed()


# 90 000 steps of 100 parametric modules: within the derivation budget, far beyond 0.3 s of CPU
SLOW = RenderTask("set steps = 90000;\naxiom: " + "A(0) " * 100 + ";\nA(x) -> A(x + 1);\n", name="slow.lsys")
# one derivation step of four million parametric modules: seconds of work without a step boundary
HUGE = RenderTask("set steps = 1;\naxiom: " + "A(0) " * 1000 + ";\nA(x) -> " + "A(x + 1) " * 4000 + ";\n",
                  name="huge.lsys")
HUGER = RenderTask("set steps = 1;\naxiom: " + "A(0) " * 2000 + ";\nA(x) -> " + "A(x + 1) " * 4000 + ";\n",
                   name="huger.lsys")


def test_a_runaway_child_is_stopped_at_the_time_limit(pool):
    [r] = pool.map([SLOW], RenderOptions(time_limit=0.3, music=False))
    assert not r.ok and r.reason == "time limit: still developing after 0.3 s"  # it stopped itself
    assert r.seconds < 0.3 + 0.5  # CPU seconds: the limit is CPU time, so a busy machine stops it no sooner


def test_in_a_worker_the_time_limit_stops_a_child_even_inside_one_long_step(pool):
    killed = pool.killed
    [r] = pool.map([HUGE], RenderOptions(time_limit=0.3, size_limit=10_000_000, music=False, form=False))
    assert r.reason == "time limit: still developing after 0.3 s"
    assert pool.killed == killed  # stopped by the worker's own alarm: no new worker needed


def test_a_worker_that_does_not_stop_is_killed_and_replaced():
    ok = RenderTask("axiom: C E G;\n", name="ok.lsys")
    with RenderPool(1, grace_seconds=0.1, wall_factor=1) as p:
        p.map([ok], RenderOptions())  # started and warm: only the child's own time counts below
        # without its alarm the worker notices the limit only after the long step: the pool kills it
        # its one step (8 M modules) alone takes about 0.45 s here, well past the kill at 0.1 + 0.1 s
        out = p.map([HUGER, ok], RenderOptions(time_limit=0.1, size_limit=10_000_000, music=False, form=False,
                                                 alarm=False))
        assert p.killed == 1 and out[0].reason == "time limit: stopped after 0.1 s (the worker was killed)"
        assert out[0].seconds < 0.1 + 0.1 + 1.0  # wall seconds: killed at the limit (wall_factor=1) + grace
        assert out[1].ok  # the next child ran in a fresh worker


def test_a_saved_genotype_is_an_ordinary_program_with_its_lineage(helpers, pool, tmp_path):
    pop = _pop(helpers, pool)
    pop.breed()
    chosen = pop.current.children[3]
    gen = pop.select(3)
    child = gen.children[0]
    path = pop.save(child, tmp_path)
    assert path.name == f"{child.id}.lsys"
    text = path.read_text()
    assert text.startswith(f"// Evolved with LSys Studio (thesis chapter 10): {child.id}, generation 2\n")
    assert f"// parent {chosen.id}; seed 3\n" in text
    assert load(path).to_text() == load(child.genotype.text).to_text()
    lineage = json.loads((tmp_path / "lineage.json").read_text())
    assert set(lineage["individuals"]) == {"g000", chosen.id, child.id}
    assert lineage["individuals"][child.id]["parents"] == [chosen.id]
    assert lineage["individuals"][child.id]["file"] == path.name
    assert lineage["selected"] == ["g000", chosen.id] and lineage["seed"] == 3
