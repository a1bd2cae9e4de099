"""Traced derivation steps: each new module's parent and production, worked out by hand on small systems,
and tracing never changes the word or the random draws."""


import pytest
from support.paths import REPO

import lsys_studio
from lsys_studio.develop.discrete import CompiledLSystem
from lsys_studio.develop.engines import compile_model
from lsys_studio.develop.provenance import Maker, Provenance
from lsys_studio.lang import parse_lsys

GRAMMARS = REPO / "grammars"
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
    (_, _), (mu1, t1), (mu2, t2) = traced(compile_model(model), 2)
    assert str(mu1) == "a b" and t1.parents == [0, 0] and t1.productions == [pa, pa]
    # mu1 = a b: the a becomes "a b" (both from module 0 by a -> a b), the b becomes "a" (module 1, b -> a)
    assert str(mu2) == "a b a"
    assert t2.parents == [0, 0, 1]
    assert t2.productions == [pa, pa, pb]


def test_eq_5_1_second_step_every_F_is_rewritten_and_the_rest_copied():
    model = lsys_studio.load(GRAMMARS / "eq_5_1_d0l.lsys")
    (p,) = model.productions
    (_, _), (mu1, t1), (mu2, t2) = traced(compile_model(model), 2)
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
    (_, _), (mu1, t1) = traced(compile_model(model), 1)
    # the first A sees B A B to its right (p1 -> C); the second sees only B (p3 -> E); the Bs are copied
    assert str(mu1) == "C B E B"
    assert t1.parents == [0, 1, 2, 3]
    assert t1.productions == [p1, None, p3, None]


def test_parametric_with_a_condition():
    model = parse_lsys("axiom: B(1) A(5);\nB(x) -> A(x + 1) B(x);\nA(x) : x > 3 -> A(x - 1);\n")
    pb, pa = model.productions
    (_, _), (mu1, t1), (mu2, t2) = traced(compile_model(model), 2)
    assert str(mu1) == "A(2) B(1) A(4)"
    assert t1.parents == [0, 0, 1] and t1.productions == [pb, pb, pa]
    # A(2) fails x > 3 (copied), B(1) -> A(2) B(1), A(4) -> A(3)
    assert str(mu2) == "A(2) A(2) B(1) A(3)"
    assert t2.parents == [0, 1, 1, 2] and t2.productions == [None, pb, pb, pa]


def test_provenance_follows_copies_back_to_the_production_that_made_a_module():
    model = lsys_studio.load(GRAMMARS / "eq_5_2_context.lsys")
    compiled = compile_model(model)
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
        if isinstance(compile_model(model), CompiledLSystem):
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
        compiled = compile_model(model)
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
            compiled = compile_model(model)
            if numpy:
                compiled.small_word = 0
            words = untraced(compiled, 8, seed) if mode == "plain" else [w for w, _t in traced(compiled, 8, seed)]
            runs.append([str(w) for w in words])
        assert runs[0] == runs[1]
        finals.add(runs[0][-1])
    assert len(finals) > 1  # the seed matters: the words do depend on the draws


# ---- hierarchical L-systems (11.5.5) and music-context productions (11.6.3)

# mu0 = D A; mu1 = D [melody: C]; mu2 = D [C E G]: melody runs at rate 2, two of its steps (C, C E, C E G) in one
MELODY = ("set steps = 2;\nlsystem melody {\n    set rate = 2;\n    axiom: C;\n    C -> C E;\n    E -> G;\n}\n"
          "axiom: D A;\nA -> melody;\n")


def test_hierarchical_trace_by_hand_names_the_block_and_composes_its_steps():
    model = parse_lsys(MELODY)
    compiled = compile_model(model)
    (mu0, _), (mu1, t1), (mu2, t2) = traced(compiled, 2)
    assert (str(mu0), str(mu1), str(mu2)) == ("D A", "D C", "D C E G")
    assert compiled.origins(mu0) == [None, None]
    axiom, by_production = compiled._makers["melody"]
    c_ce, e_g = (by_production[id(p)] for p in dict(model.subsystems)["melody"].productions)
    # the D is copied; the C is melody's axiom, born where A was (module 1)
    assert t1.parents == [0, 1] and t1.productions == [None, axiom]
    # melody's two steps: C -> C E, then C -> C E again and E -> G: all three from the old C (module 1)
    assert t2.parents == [0, 1, 1, 1]
    assert t2.productions == [None, c_ce, c_ce, e_g]


def test_hierarchical_sources_name_the_block_its_production_and_line():
    model = parse_lsys(MELODY)
    compiled = compile_model(model)
    word = next(iter(compiled.derivation(0, 1)))
    prov = Provenance(model, len(word), compiled.origins(word))
    for k in (1, 2):
        word, trace = compiled.step_traced(word, k)
        prov.advance(trace, k)
    assert prov.sources(2) == [
        "axiom: D A · line 8 · step 2 (made at step 0)",
        *["melody: C -> C E · line 5 · step 2"] * 2,
        "melody: E -> G · line 6 · step 2",
    ]


def test_a_hierarchical_axiom_holding_a_block_names_the_blocks_axiom():
    model = parse_lsys("lsystem m {\n    axiom: E;\n}\naxiom: C m;\n")
    compiled = compile_model(model)
    word = compiled.derive(0)
    prov = Provenance(model, len(word), compiled.origins(word))
    assert prov.sources(0) == ["axiom: C m · line 4 · step 0", "m: axiom: E · line 2 · step 0"]


def _check_hierarchical_trace(old, new, trace, compiled):
    """Every new module is its parent copied, a module of the successor of the top production that made it,
    or of the successor (or axiom) of the block production its Maker names."""
    assert len(trace.parents) == len(trace.productions) == len(new)
    assert trace.parents == sorted(trace.parents)
    old_modules = list(old)
    for module, parent, made in zip(new, trace.parents, trace.productions, strict=True):
        if made is None:
            assert module == old_modules[parent]
        elif isinstance(made, Maker):
            assert compiled.blocks[made.system] is made.model
            written = made.model.axiom if made.production is None else made.production.successor
            assert made.production is None or made.production in made.model.productions
            assert module.name in {t.name for t in written}
        else:
            assert made in compiled.model.productions
            assert module.name in {t.name for t in made.successor}


STOCHASTIC_HIERARCHY = ("lsystem voice(p) {\n    set rate = 3/2;\n    axiom: [ NR(p) C ];\n    C -> C E : 1/2;\n"
                        "    C -> G : 1/2;\n    E -> voice(p + 1) D;\n}\naxiom: a;\na -> a voice(1) : 1/2;\na -> b a : 1/2;\n")


def test_music_context_trace_by_hand():
    model = parse_lsys("axiom: (C E G) C E G;\n(C E G) -> (G B D);\nC E | G -> D;\nE -> F;\n")
    chord, before, e_f = model.productions
    (_, _), (mu1, t1) = traced(compile_model(model), 1)
    # the chord (modules 0-4) by the chord production, its first module the parent; C copied; E by E -> F;
    # the G after C E by the played-before production
    assert str(mu1) == "( G B D ) C F D"
    assert t1.parents == [0, 0, 0, 0, 0, 5, 6, 7]
    assert t1.productions == [chord] * 5 + [None, e_f, before]


STOCHASTIC_CONTEXT = "axiom: C E G C;\nC E | G -> D : 1/2;\nC E | G -> (C E) : 1/2;\nC -> C E : 2/3;\nC -> G : 1/3;\n"


CONTEXT_IN_BLOCKS = ("lsystem v(p) {\n    axiom: C E G;\n    C E | G -> D;\n    D -> (C E G) : 1/2;\n    D -> C : 1/2;\n}\n"
                     "axiom: a;\na -> a v(1);\n")  # a block of music-context productions, a new instance each step


@pytest.mark.parametrize("source", ["hierarchical_11_5_5", "context_11_6_3", "stochastic hierarchy",
                                    "stochastic context", "stochastic context in blocks"])
def test_hierarchical_and_music_context_tracing_gives_the_same_words_and_draws(source):
    stochastic = {"stochastic hierarchy": STOCHASTIC_HIERARCHY, "stochastic context": STOCHASTIC_CONTEXT,
                  "stochastic context in blocks": CONTEXT_IN_BLOCKS}
    model = parse_lsys(stochastic.get(source) or (GRAMMARS / f"{source}.lsys").read_text())
    finals = set()
    for seed in range(1, 6):
        plain = [str(w) for w in untraced(compile_model(model, size_limit=20_000), 6, seed)]
        compiled = compile_model(model, size_limit=20_000)
        run = traced(compiled, 6, seed)
        assert [str(w) for w, _t in run] == plain
        for (old, _), (new, trace) in zip(run, run[1:], strict=False):
            if model.is_hierarchical:
                _check_hierarchical_trace(old, new, trace, compiled)
            else:
                _check_trace(old, new, trace, model)
        finals.add(plain[-1])
    if source in stochastic:
        assert len(finals) > 1  # the seed matters: the words do depend on the draws
