"""The fast paths (numpy whole-word steps, generated code, D0L powers) agree with the interpreter."""

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lsys_studio.develop import vectorized as vec
from lsys_studio.develop.discrete import bracket_matches
from lsys_studio.develop.engines import compile_model, derivation, derive
from lsys_studio.lang import parse_lsys


@st.composite
def bracketed_words(draw):
    out, depth = [], 0
    for _ in range(draw(st.integers(1, 60))):
        choice = draw(st.sampled_from("AB+-[]C"))
        if choice == "]" and depth == 0:
            choice = "A"
        depth += {"[": 1, "]": -1}.get(choice, 0)
        out.append(choice)
    out.extend("]" * depth)
    return " ".join(out)


RULES = [
    "A > B -> C;", "B < A -> B;", "A < A > B -> A B;", "B > A A -> ;", "A -> B : 1/2; A -> C : 1/2;",
    "C < B -> A [ C ];", "A B < A -> C;", "B > C -> B B;",
]


def vectorised(model, n, seed):
    """Develop with the numpy whole-word steps even for tiny words."""
    c = compile_model(model)
    c.small_word = 0
    return [str(w) for w in c.derivation(n, seed)]


def interpreted(model, n, seed):
    """Develop with the general module-by-module interpreter only."""
    c = compile_model(model)
    c.vectorised = False
    c._generated = None
    c.is_d0l = False
    return [str(w) for w in c.derivation(n, seed)]


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(bracketed_words(), st.lists(st.sampled_from(RULES), min_size=1, max_size=4, unique=True),
       st.sampled_from(["first", "specific"]), st.booleans())
def test_numpy_context_steps_equal_the_interpreter(axiom, rules, strategy, use_ignore):
    stochastic = any(":" in r for r in rules)
    text = f"resolve {strategy}; {'ignore + -;' if use_ignore else ''} axiom: {axiom}; {' '.join(rules)}"
    model = parse_lsys(text)
    fast = vectorised(model, 3, 5)
    if stochastic:  # different generators: compare the shape of the result, not the draws
        assert len(fast) == 4
    else:
        assert fast == interpreted(model, 3, 5)


@settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
@given(bracketed_words(), st.sampled_from(["first", "specific"]))
def test_generated_parametric_steps_equal_the_interpreter(axiom, strategy):
    axiom = axiom.replace("A", "A(1)").replace("B", "B(2)")
    text = (f"resolve {strategy}; ignore + -; axiom: {axiom};"
            "A(x) < B(y) -> B(x + y); B(y) > A(x) : y < 20 -> A(y * 2) [ C ]; A(x) : x > 3 -> A(x - 1) C;"
            "C -> A(0.5);")
    model = parse_lsys(text)
    assert [str(w) for w in derivation(model, 4)] == interpreted(model, 4, 1)


@settings(max_examples=200, deadline=None)
@given(bracketed_words())
def test_numpy_bracket_matching_equals_the_scan(word_text):
    model = parse_lsys(f"axiom: {word_text};")
    word = derive(model, 0)
    compiled = compile_model(model)
    lb, rb = compiled.alphabet.code("["), compiled.alphabet.code("]")
    arr = vec.codes_to_array(word.codes, len(compiled.alphabet))
    assert vec.bracket_match(arr, ord(lb), ord(rb)).tolist() == bracket_matches(word.codes, lb, rb)


def test_d0l_powers_equal_step_by_step_rewriting():
    model = parse_lsys("axiom: F X; F -> F F R [ R F L ] X; X -> F [ L X ] ;")
    fast = [str(w) for w in derivation(model, 6)]
    assert fast == interpreted(model, 6, 1)


@settings(max_examples=200, deadline=None)
@given(bracketed_words(), st.booleans())
def test_neighbours_of_chosen_positions_equal_the_whole_word_arrays(word_text, ignore):
    model = parse_lsys(f"{'ignore + -;' if ignore else ''} axiom: {word_text};")
    compiled = compile_model(model)
    word = derive(model, 0)
    lb, rb = ord(compiled.alphabet.code("[")), ord(compiled.alphabet.code("]"))
    ign = [ord(compiled.alphabet.code(s)) for s in ("+", "-")] if ignore else []
    arr = vec.codes_to_array(word.codes, len(compiled.alphabet))
    left, right = vec.neighbours(arr, lb, rb, ign)
    finder = vec.Neighbours(arr, lb, rb, ign)
    import numpy as np

    pos = np.arange(len(arr) + 1)
    assert finder.left(pos).tolist() == left[pos].tolist()
    assert finder.right(pos).tolist() == right[pos].tolist()
    assert finder.left(finder.left(pos)).tolist() == left[left[pos]].tolist()
