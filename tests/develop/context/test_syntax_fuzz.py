"""Property test: programs built from the pieces of the timed, context and hierarchical syntax only ever fail
with the project's own errors, when parsed, derived, developed in time or played."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lsys_studio.develop.engines import derive, timed_system
from lsys_studio.errors import LSysError
from lsys_studio.lang import parse_lsys

FRAGMENTS = [
    "axiom:", ";", "->", ":", "|", "(", ")", ",", " ", "\n", "C", "E", "G", "(C E G)", "(C E)", "C E |",
    "(A(x), 1)", "(A(1), 0)", "(B(i), 0.5)", "(K, QN)", "(C, 1)", "A(x)", "x", "x > 0", "0.5", "1/3", "-",
    "g_A(x, age, T) = x * age / T;", "g_A(age, T) = 1;", "lsystem M(r) { axiom: C(r); C(y) -> C(y + 1); }",
    "lsystem N { set rate = 1/2; axiom: D; D -> D E; }", "M(2)", "N", "equiv C2 K;", "set context_intervals = 1;",
    "interpret final;", "{", "}", "=", "dur(1)", "F#4", "B&3", ".", "[", "]",
]

BASE = [
    "axiom: (A(1), 0);\n(A(i), 1) : i > 0 -> (A(-i), 0) (B(i), 0);\n(B(i), 1) -> (A(i), 0);\n",
    "axiom: (C E G) C E G;\n(C E G) -> (G B D);\nC E | G -> D;\n(C E) | (G C) -> D (C E);\n",
    "lsystem M(r) { axiom: C(r); C(x) -> C(x + 1) D; }\naxiom: A;\nA -> A M(2);\n",
]


def _check(text: str) -> None:
    try:
        model = parse_lsys(text, "fuzz.lsys")
    except LSysError:
        return
    try:
        derive(model, 3, size_limit=5_000)
    except LSysError:
        pass
    if model.is_timed:
        try:
            system = timed_system(model, size_limit=5_000)
            system.word_at(2.5)
            state = system.state()
            state.advance(1.25)
            state.advance(3.0)
            str(state.word())
        except LSysError:
            pass


@settings(max_examples=600, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(st.sampled_from(FRAGMENTS), max_size=25))
def test_programs_from_fragments_only_raise_our_errors(parts):
    _check(" ".join(parts))


@settings(max_examples=600, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.sampled_from(BASE), st.data())
def test_mutated_examples_only_raise_our_errors(base, data):
    text = base
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text)))
        if data.draw(st.booleans()):
            text = text[:i] + data.draw(st.sampled_from(FRAGMENTS)) + text[i:]
        else:
            text = text[:i] + text[i + data.draw(st.integers(1, 4)):]
    _check(text)
