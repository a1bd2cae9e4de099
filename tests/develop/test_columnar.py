"""The columnar parametric step (develop/columnar.py) gives the generated step's words exactly.

Every program in grammars/ and random parametric programs (context, brackets, ignored symbols, conditions,
stochastic members, functions, errors) are developed twice: in columns from the first step on, and module by
module with the generated code. Codes, arities and parameters must agree (floats within 1e-12 relative), and
a step that fails must fail with the same located message.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lsys_studio.develop.discrete import CompiledLSystem
from lsys_studio.develop.engines import compile_model
from lsys_studio.develop.word import Word
from lsys_studio.errors import LSysError
from lsys_studio.lang import parse_lsys
from lsys_studio.lang.loader import load

GRAMMARS = Path(__file__).resolve().parents[2] / "grammars"


def _same_params(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    if len(a) != len(b):
        return False
    return all((math.isnan(x) and math.isnan(y)) or x == y or math.isclose(x, y, rel_tol=1e-12, abs_tol=0.0)
               for x, y in zip(a, b, strict=True))


def _develop(model, steps: int, seed: int, columnar: bool, cap: int = 30_000):
    """The words mu_0..mu_steps (stopping once a word passes ``cap``), or the error's text where one is raised."""
    c = compile_model(model, size_limit=200_000)
    c.columnar_word = 0 if columnar else 10**12
    out: list = []
    try:
        for w in c.derivation(steps, seed):
            out.append((w.codes, w.params))
            if len(w) > cap:
                break
    except LSysError as exc:
        out.append(("error", type(exc).__name__, str(exc)))
    return c, out


def _assert_same(model, steps: int, seed: int = 1) -> CompiledLSystem:
    c, fast = _develop(model, steps, seed, columnar=True)
    _, slow = _develop(model, steps, seed, columnar=False)
    assert len(fast) == len(slow)
    for k, (f, s) in enumerate(zip(fast, slow, strict=True)):
        if f[0] == "error" or s[0] == "error":
            assert f == s, f"step {k}"
            continue
        assert f[0] == s[0], f"codes differ at step {k}"
        if s[1] is None:
            assert f[1] is None or all(p is None for p in f[1])
            continue
        assert len(f[1]) == len(s[1])
        bad = [i for i, (a, b) in enumerate(zip(f[1], s[1], strict=True)) if not _same_params(a, b)]
        assert not bad, f"step {k}, module {bad[0]}: {f[1][bad[0]]} != {s[1][bad[0]]}"
    return c


def _parametric_grammars() -> list[Path]:
    """The bundled .lsys programs the core parametric rewriter develops (the others never reach the columns)."""
    found = []
    for path in sorted(GRAMMARS.glob("*.lsys")):
        c = compile_model(load(path))
        if isinstance(c, CompiledLSystem) and c.parametric:
            found.append(path)
    return found


PARAMETRIC_GRAMMARS = _parametric_grammars()


def test_the_bundled_grammars_include_parametric_ones():
    assert len(PARAMETRIC_GRAMMARS) >= 5


@pytest.mark.parametrize("path", PARAMETRIC_GRAMMARS, ids=lambda p: p.name)
def test_every_grammar_develops_the_same_in_columns(path):
    _assert_same(load(path), 12)


def test_the_issue_workload_uses_columns_and_agrees():
    axiom = " ".join("[ B(1) " + " ".join(f"C({i})" for i in range(19)) + " ]" for _ in range(60))
    model = parse_lsys(f"axiom: {axiom}; C(x) -> C(x+1); B(x) -> B(x*0.99);")
    c = _assert_same(model, 30)
    assert c._columnar is not None
    w = compile_model(model).derive(30)
    assert isinstance(w, Word) and str(w).startswith("[ B(0.739700) C(30)".replace("0.739700", f"{0.99**30:.6g}"))


def test_a_word_in_columns_reads_as_tuples_and_rewrites_again():
    model = parse_lsys("axiom: " + " ".join("A(1) B [ A(2, 3) ]" for _ in range(1500)) +
                       "; A(x) -> A(x + 1) B; A(x, y) -> A(y, x) [ A(x * y) ];")
    c = compile_model(model)
    w = c.derive(2)
    assert w._codes is None  # held in columns until read
    assert w[0].params == (3.0,) and w[1].params is None
    assert w.params[4] is None and w.params[5] == (2.0, 3.0)
    assert str(w).startswith("A(3) B B B [ A(2,3) [ A(6) ] [ A(7) B ] ] A(3)")
    again = c.step(w, 3)
    assert str(again).startswith("A(4) B B B B [ A(3,2) [ A(6) ] [ A(7) B ] [ A(8) B B ] ] A(4)")


def test_division_by_zero_in_columns_is_the_located_error_of_the_generated_step():
    model = parse_lsys("axiom: " + " ".join(f"A({i % 5})" for i in range(3000)) + "; A(x) -> A(1 / (x - 2));")
    c, fast = _develop(model, 2, 1, columnar=True)
    _, slow = _develop(model, 2, 1, columnar=False)
    assert fast[-1] == slow[-1]
    assert fast[-1][0] == "error" and "division by zero" in fast[-1][2]


def test_the_size_limit_is_raised_as_the_generated_step_raises_it():
    model = parse_lsys("axiom: " + " ".join("A(1)" for _ in range(3000)) + "; A(x) -> A(x) A(x + 1);")
    c = compile_model(model, size_limit=20_000)
    c.columnar_word = 0
    with pytest.raises(LSysError) as fast:
        c.derive(5)
    c.columnar_word = 10**12
    with pytest.raises(LSysError) as slow:
        c.derive(5)
    assert str(fast.value) == str(slow.value)


# ---------------------------------------------------------------- random programs

RULES = [
    "A(x) -> A(x + 1);", "A(x) : x > 3 -> A(x - 2) [ B(x / 2) ];", "B(y) -> B(y * 0.5) A(y);",
    "A(x) < B(y) -> B(x + y);", "B(y) > A(x) : y < 20 -> A(y * 2) [ C ];", "A(x) : x > 3 -> A(x - 1) C;",
    "C -> A(0.5);", "A(x) -> A(x + 1) : 0.3; A(x) -> B(x) A(x - 1) : 0.7;", "B(y) -> : 0.5; B(y) -> B(y) B(y) : 0.5;",
    "A(x) > A(z) -> A(max(x, z) % 3) B(floor(z * 1.5));", "C < A(x) -> A(abs(x - 4) ^ 0.5);",
    "B(y) : y >= 1 && y != 2 -> B(sqrt(y) + sin(y));", "A(x) -> A(x / (x - 1));", "D(a, b) -> D(b, a + b) A(a);",
    "A(x) : x == 1 || x > 10 -> D(x, 1);", "B(y) < C > A(x) -> C A(y - x);", "A(x) -> A(clamp(x * 3, -5, 5));",
    "B(y) -> B(y * 1e200);",  # overflows in numpy, inf in Python: the step is handed back
]


@st.composite
def parametric_axioms(draw):
    out, depth = [], 0
    for _ in range(draw(st.integers(1, 40))):
        choice = draw(st.sampled_from(["A", "B", "C", "D", "+", "-", "[", "]"]))
        if choice == "]" and depth == 0:
            choice = "A"
        depth += {"[": 1, "]": -1}.get(choice, 0)
        v = draw(st.integers(-3, 12))
        out.append({"A": f"A({v})", "B": f"B({v / 2})", "D": f"D({v}, 1)"}.get(choice, choice))
    out.extend("]" * depth)
    return " ".join(out)


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(parametric_axioms(), st.lists(st.sampled_from(RULES), min_size=1, max_size=5, unique=True),
       st.sampled_from(["first", "specific"]), st.booleans(), st.integers(0, 5))
def test_random_parametric_programs_develop_the_same_in_columns(axiom, rules, strategy, use_ignore, seed):
    text = f"resolve {strategy}; {'ignore + -;' if use_ignore else ''} axiom: {axiom}; {' '.join(rules)}"
    try:
        model = parse_lsys(text)
    except LSysError:
        return  # a combination the checker refuses (e.g. two weights summing over 1) has nothing to compare
    _assert_same(model, 6, seed)


# ---------------------------------------------------------------- derive() on an unchanged model

def test_derive_again_reuses_the_axiom_and_the_last_word_and_continues_with_the_same_draws():
    text = "axiom: " + " ".join(f"A({i})" for i in range(2500)) + \
        "; A(x) -> A(x + 1) : 0.5; A(x) -> A(x * 2) B : 0.5; B -> B A(random(0, 1));"
    model = parse_lsys(text)
    c = compile_model(model)
    assert c.axiom_word() is c.axiom_word()  # a pure axiom is built once ...
    drawn = compile_model(parse_lsys("axiom: A(random(0, 1)) B; A(x) -> A(x+1);"))
    assert drawn.axiom_word() is not drawn.axiom_word()  # ... one that draws is drawn afresh
    fresh = [str(compile_model(model).derive(k, 3)) for k in (2, 5)]
    assert str(c.derive(2, 3)) == fresh[0]
    assert c.derive(2, 3) is c.derive(2, 3)  # the same word again, not rebuilt
    assert str(c.derive(5, 3)) == fresh[1]  # continued from mu_2 with the generator where it was
    assert str(c.derive(2, 3)) == fresh[0] and str(c.derive(2, 4)) != fresh[0]


def test_engines_derive_keeps_the_compiled_engine_of_an_unchanged_model():
    from lsys_studio.develop import engines

    model = parse_lsys("axiom: A(1); A(x) -> A(x + 1) B;")
    first = engines.derive(model, 3)
    assert engines.derive(model, 3) is first
    other = parse_lsys("axiom: A(1); A(x) -> A(x + 1) B;")  # an equal but new model compiles anew
    assert engines.derive(other, 3) is not first and str(engines.derive(other, 3)) == str(first)


def test_a_step_handed_back_after_its_draws_draws_them_again_as_the_generated_step():
    # x * 1e300 overflows in numpy (the columnar step hands the step back) but is inf in Python; the
    # stochastic choice drawn before that must be drawn again, the same, by the generated step
    axiom = " ".join(f"A({i})" for i in range(2500)) + " B(1e10)"
    model = parse_lsys(f"axiom: {axiom}; A(x) -> A(x + 1) : 0.5; A(x) -> A(x - 1) : 0.5; B(x) -> B(x * 1e300);")
    _assert_same(model, 3, seed=7)
