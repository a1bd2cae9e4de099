"""The generated D0L step (images of each symbol, one call a step) makes the words step-by-step rewriting
makes: over every D0L program in grammars/ and random D0L systems, for derivation(), derive() and the
size limit's error."""

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lsys_studio.develop.engines import compile_model
from lsys_studio.errors import GrowthLimitError
from lsys_studio.lang import parse_lsys
from lsys_studio.lang.loader import load
from lsys_studio.lang.lsystem_model import LSystem

GRAMMARS = Path(__file__).resolve().parents[2] / "grammars"


def step_by_step(compiled, n):
    """The reference: mu_0, then one plain str.join step at a time (the engine's _step_d0l)."""
    word = compiled.axiom_word()
    out = [str(word)]
    for k in range(1, n + 1):
        word = compiled._step_d0l(word, k)
        out.append(str(word))
    return out


def d0l_grammars():
    out = []
    for path in sorted(GRAMMARS.rglob("*.lsys")):
        model = load(path)
        if not isinstance(model, LSystem) or model.is_hierarchical or model.has_music_context:
            continue
        if compile_model(model).is_d0l:
            out.append(path)
    return out


D0L_GRAMMARS = d0l_grammars()


def test_grammars_has_d0l_programs():
    assert len(D0L_GRAMMARS) >= 2, D0L_GRAMMARS


@pytest.mark.parametrize("path", D0L_GRAMMARS, ids=lambda p: p.name)
def test_grammar_words_equal_step_by_step(path):
    model = load(path)
    compiled = compile_model(model, size_limit=2_000_000)
    n = 0
    while n < 12 and len(compiled.derive(n + 1)) < 200_000:
        n += 1
    fast = [str(w) for w in compile_model(model, size_limit=2_000_000).derivation(n)]
    assert fast == step_by_step(compile_model(model, size_limit=2_000_000), n)
    assert str(compile_model(model, size_limit=2_000_000).derive(n)) == fast[-1]


SYMBOLS = "ABCF+-"


@st.composite
def d0l_programs(draw):
    used = draw(st.lists(st.sampled_from(SYMBOLS), min_size=1, max_size=6, unique=True))
    axiom = draw(st.lists(st.sampled_from(used), min_size=1, max_size=8))
    rules = []
    for s in draw(st.lists(st.sampled_from(used), min_size=1, max_size=len(used), unique=True)):
        succ = draw(st.lists(st.sampled_from(SYMBOLS), min_size=0, max_size=5))
        if succ and draw(st.booleans()):  # a branch
            k = draw(st.integers(0, len(succ) - 1))
            succ = [*succ[:k], "[", *succ[k:], "]"]
        rules.append(f"{s} -> {' '.join(succ)};")
    return f"axiom: {' '.join(axiom)}; {' '.join(rules)}"


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(d0l_programs(), st.integers(0, 9))
def test_random_d0l_words_equal_step_by_step(text, n):
    model = parse_lsys(text)
    compiled = compile_model(model, size_limit=200_000)
    assert compiled.is_d0l
    try:
        ref = step_by_step(compile_model(model, size_limit=200_000), n)
    except GrowthLimitError as exc:
        with pytest.raises(GrowthLimitError) as got:
            list(compiled.derivation(n))
        assert str(got.value) == str(exc)
        with pytest.raises(GrowthLimitError) as got:
            compile_model(model, size_limit=200_000).derive(n)
        assert str(got.value) == str(exc)
        return
    assert [str(w) for w in compiled.derivation(n)] == ref
    assert str(compile_model(model, size_limit=200_000).derive(n)) == ref[-1]
    assert [len(w) for w in compiled.derivation(n)] == [len(w.split()) if w else 0 for w in ref]


def test_derive_builds_only_the_last_word():
    """derive(n) of a D0L system yields no words between mu_0 and mu_n (they are never read)."""
    compiled = compile_model(parse_lsys("axiom: A; A -> A B; B -> A;"))
    words = list(compiled._derivation(10, None, every=False))
    assert [len(w) for w in words] == [1, 144]
    assert str(words[-1]) == step_by_step(compile_model(parse_lsys("axiom: A; A -> A B; B -> A;")), 10)[-1]


def test_a_system_without_productions_keeps_its_axiom():
    compiled = compile_model(parse_lsys("axiom: A B [ C ];"))
    assert [str(w) for w in compiled.derivation(3)] == ["A B [ C ]"] * 4
    assert str(compile_model(parse_lsys("axiom: A B [ C ];")).derive(5)) == "A B [ C ]"
