"""Property test: whatever text arrives, only the project's own error type comes out of the parser."""

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lsys_studio.develop.engines import derive
from lsys_studio.errors import LSysError
from lsys_studio.lang import parse_lsys

FRAGMENTS = [
    "axiom:", "axiom: F;", "F", "->", ";", ":", "<", ">", "[", "]", "(", ")", ",", "A(x)", "A(x,y)", "B(1,2)",
    "x", "y", "+", "-", "*", "/", "^", "%", "&&", "||", "!", "&", "|", "==", "!=", "sin(x)", "random(0,1)",
    "9^9^9", "1/0", "2/3", "0.5", "seed 3;", "module bar;", "equiv + turn;", "ignore + -;", "resolve specific;",
    "set k = 2;", "#define K 3\n", "#define sq(a) ((a)*(a))\n", "sq(", "K", "//c\n", "/*", "*/", "\n", " ",
    '"', 'data("f.txt", 1)', "C#4", "e&", "F&F", "bar(", "__import__", "{", "}", "$", "?", "'", ".", "=",
]

BASE = [
    "axiom: F;\nF -> FFR[RFLFLF]L[LFRFRF];\n",
    "axiom: A(1,2);\nA(x,c) : x*x != c -> A(0.5*(x + c/x), c);\n",
    "axiom: A B A B;\nA > B A B -> C;\nA > B A -> D;\nA > B -> E;\n",
    "axiom: C;\nC -> D : 2/3;\nC -> E : 1/3;\n",
    "#define sq(x) ((x)*(x))\nmodule bar;\naxiom: bar(2);\nbar(x) -> bar(sq(x));\n",
]


def _check(text: str) -> None:
    try:
        model = parse_lsys(text, "fuzz.lsys")
    except LSysError:
        return
    # A program that parses must also derive, or fail with our own errors only.
    try:
        derive(model, 2, size_limit=10_000)
    except LSysError:
        pass


@settings(max_examples=1500, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(st.sampled_from(FRAGMENTS), max_size=30))
def test_programs_built_from_fragments_only_raise_our_errors(parts):
    _check(" ".join(parts))


@settings(max_examples=1500, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.sampled_from(BASE), st.lists(st.tuples(st.integers(0, 200), st.integers(0, 3),
                                                  st.sampled_from(FRAGMENTS + list("();:<>[]-"))), max_size=6))
def test_mutated_thesis_programs_only_raise_our_errors(base, edits):
    text = base
    for pos, kind, frag in edits:
        pos = pos % (len(text) + 1)
        if kind == 0:
            text = text[:pos] + frag + text[pos:]
        elif kind == 1:
            text = text[:pos] + text[pos + 1:]
        elif kind == 2:
            text = text[:pos] + frag + text[pos + 1:]
        else:
            text = text[pos:] + text[:pos]
    _check(text)


@settings(max_examples=500, deadline=None)
@given(st.text(max_size=80))
def test_arbitrary_text_only_raises_our_errors(text):
    _check(text)
