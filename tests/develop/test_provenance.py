"""Traced derivation steps: each new module's parent and production, worked out by hand on small systems,
and tracing never changes the word or the random draws."""

from pathlib import Path

import pytest

import lsys_studio
from lsys_studio.develop.discrete import CompiledLSystem
from lsys_studio.develop.provenance import Provenance
from lsys_studio.lang import parse_lsys

GRAMMARS = Path(__file__).resolve().parents[2] / "grammars"
ALGAE = "axiom: a;\na -> a b;\nb -> a;\n"


def traced(compiled, n, seed=1):
    """mu_0 ... mu_n by step_traced, with each step's trace."""
    word = next(iter(compiled.derivation(0, seed)))
    out = [(word, None)]
    for k in range(1, n + 1):
        word, trace = compiled.step_traced(word, k)
        out.append((word, trace))
    return out


def untraced(compiled, n, seed=1):
    word = next(iter(compiled.derivation(0, seed)))
    out = [word]
    for k in range(1, n + 1):
        word = compiled.step(word, k)
        out.append(word)
    return out


def test_algae_origins_by_hand():
    model = parse_lsys(ALGAE)
    pa, pb = model.productions
    (_, _), (mu1, t1), (mu2, t2) = traced(model.compiled(), 2)
    assert str(mu1) == "a b" and t1.parents == [0, 0] and t1.productions == [pa, pa]
    # mu1 = a b: the a becomes "a b" (both from module 0 by a -> a b), the b becomes "a" (module 1, b -> a)
    assert str(mu2) == "a b a"
    assert t2.parents == [0, 0, 1]
    assert t2.productions == [pa, pa, pb]


def test_eq_5_1_second_step_every_F_is_rewritten_and_the_rest_copied():
    model = lsys_studio.load(GRAMMARS / "eq_5_1_d0l.lsys")
    (p,) = model.productions
    (_, _), (mu1, t1), (mu2, t2) = traced(model.compiled(), 2)
    assert t1.parents == [0] * 20 and t1.productions == [p] * 20
    mu1_text = "FFR[RFLFLF]L[LFRFRF]"
    parents, productions = [], []
    for j, symbol in enumerate(mu1_text):  # the definition: F -> 20 modules made by p, anything else copied
        copies = 20 if symbol == "F" else 1
        parents += [j] * copies
        productions += [p if symbol == "F" else None] * copies
    assert t2.parents == parents and t2.productions == productions
    assert len(mu2) == 172


def test_eq_5_2_context_the_first_A_by_p1_the_second_by_p3():
    model = lsys_studio.load(GRAMMARS / "eq_5_2_context.lsys")  # axiom A B A B, resolve first
    p1, _p2, p3 = model.productions
    (_, _), (mu1, t1) = traced(model.compiled(), 1)
    # the first A sees B A B to its right (p1 -> C); the second sees only B (p3 -> E); the Bs are copied
    assert str(mu1) == "C B E B"
    assert t1.parents == [0, 1, 2, 3]
    assert t1.productions == [p1, None, p3, None]


def test_parametric_with_a_condition():
    model = parse_lsys("axiom: B(1) A(5);\nB(x) -> A(x + 1) B(x);\nA(x) : x > 3 -> A(x - 1);\n")
    pb, pa = model.productions
    (_, _), (mu1, t1), (mu2, t2) = traced(model.compiled(), 2)
    assert str(mu1) == "A(2) B(1) A(4)"
    assert t1.parents == [0, 0, 1] and t1.productions == [pb, pb, pa]
    # A(2) fails x > 3 (copied), B(1) -> A(2) B(1), A(4) -> A(3)
    assert str(mu2) == "A(2) A(2) B(1) A(3)"
    assert t2.parents == [0, 1, 1, 2] and t2.productions == [None, pb, pb, pa]


def test_provenance_follows_copies_back_to_the_production_that_made_a_module():
    model = lsys_studio.load(GRAMMARS / "eq_5_2_context.lsys")
    compiled = model.compiled()
    word = compiled.derive(0)
    prov = Provenance(model, len(word))
    for k in (1, 2):  # step 2 copies everything: C, E and the Bs keep their makers
        word, trace = compiled.step_traced(word, k)
        prov.advance(trace, k)
    assert prov.sources(2) == [
        "A > B A B -> C · line 5 · step 2 (made at step 1)",
        "axiom: A B A B · line 4 · step 2 (made at step 0)",
        "A > B -> E · line 7 · step 2 (made at step 1)",
        "axiom: A B A B · line 4 · step 2 (made at step 0)",
    ]


def compiled_grammars():
    out = []
    for path in sorted(GRAMMARS.glob("*.lsys")):
        model = lsys_studio.load(path)
        if model.is_timed or model.is_hierarchical or model.has_music_context:
            continue
        if isinstance(model.compiled(), CompiledLSystem):
            out.append(pytest.param(model, id=path.stem))
    return out


def _check_trace(old, new, trace, model):
    """Every new module is its parent copied, or a module of the successor of the production that
    rewrote a parent with that production's predecessor name."""
    assert len(trace.parents) == len(trace.productions) == len(new)
    assert trace.parents == sorted(trace.parents)
    old_modules, new_modules = list(old), list(new)
    for module, parent, production in zip(new_modules, trace.parents, trace.productions, strict=True):
        if production is None:
            assert module == old_modules[parent]
        else:
            assert production in model.productions
            assert old_modules[parent].name == production.strict.name
            assert module.name in {t.name for t in production.successor}


@pytest.mark.parametrize("path", ["interpreter", "numpy", "default"])
@pytest.mark.parametrize("model", compiled_grammars())
def test_tracing_gives_the_same_words_and_draws(model, path):
    steps = min(int(model.settings_dict.get("steps", 4)), 6)
    words = {}
    for mode in ("plain", "traced"):
        compiled = model.compiled()
        if path == "interpreter":
            compiled.vectorised, compiled._generated, compiled.is_d0l = False, None, False
        elif path == "numpy":
            compiled.small_word = 0
        if mode == "plain":
            words[mode] = [str(w) for w in untraced(compiled, steps, seed=7)]
        else:
            run = traced(compiled, steps, seed=7)
            words[mode] = [str(w) for w, _t in run]
            for (old, _), (new, trace) in zip(run, run[1:], strict=False):
                _check_trace(old, new, trace, model)
    assert words["traced"] == words["plain"]


@pytest.mark.parametrize("text", [
    "axiom: A A A A A A A A;\nA -> A B : 1/2;\nA -> B : 1/2;\nB -> A;\n",  # stochastic
    "resolve random;\naxiom: A B A B A;\nA > B -> B A;\nB < A -> A B;\n",  # random resolution draws
    "axiom: A(1) A(2) A(3);\nA(x) -> A(x + random(0, 1)) : 1/3;\nA(x) -> B(x) A(x) : 2/3;\n",  # stochastic parametric
])
@pytest.mark.parametrize("numpy", [False, True])
def test_stochastic_choices_match_untraced_for_the_same_seed(text, numpy):
    model = parse_lsys(text)
    finals = set()
    for seed in range(1, 5):
        runs = []
        for mode in ("plain", "traced"):
            compiled = model.compiled()
            if numpy:
                compiled.small_word = 0
            words = untraced(compiled, 8, seed) if mode == "plain" else [w for w, _t in traced(compiled, 8, seed)]
            runs.append([str(w) for w in words])
        assert runs[0] == runs[1]
        finals.add(runs[0][-1])
    assert len(finals) > 1  # the seed matters: the words do depend on the draws
