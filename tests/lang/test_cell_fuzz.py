"""Property tests: whatever .cell text arrives, only the project's own errors come out of the parser,
the engine and the music interpreter."""


from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support.paths import REPO

from lsys_studio.errors import LSysError
from lsys_studio.interpret.cell_music import cell_development
from lsys_studio.lang.cell_parser import parse_cell

GRAMMARS = REPO / "grammars"

FRAGMENTS = [
    "system", "module", "s", "A", "B", "x", "y", "n", "me", "me(1)", "rules:", "geom:", "pool", "grid(3, 3)",
    "list", "spatial(2)", "wrap", "moore", "vonneumann", "limit(10)", "real", "integer", "int", "vector", "string",
    "{", "}", "(", ")", "[", "]", ";", ":", ",", "->", "=", "rate", "rate rate", "age", "time", "timestep",
    "TRUE", "FALSE", ">", "<", "==", "%", "&&", "||", "!", "+", "-", "*", "/", "^", "0", "1", "0.5", "1/0",
    "9^9^9", "QN", "WN", "random(0, 1)", "irandom(1, 3)", "sin(age)", "A(x)", "A(1)", "A(x, y)", "s::A",
    "root::s", "N", "incN(2, 0)", "absN(60)", "vol(x)", "key(1)", "hsv(0, 1, 1)", "F(1)", "+", "vec(1, 2, 3)",
    "x(p)", '"text"', "set timestep = 1;", "set seed = 3;", "#define K 2\n", "K", "//c\n", "/*", "*/", "\n",
    " ", "$", "#", "_x", "system s { module A() { rules: : age > 1 : -> A; } } A();",
]

BASE = [(GRAMMARS / name).read_text() for name in
        ("cell_sub_lsystem.cell", "cell_grow.cell", "cell_oscillator.cell", "cell_scale.cell", "cell_triad.cell")]
BASE += [
    "system s { module A(real x) { rules: A(y) me : y > x : x = y; : age > 1 : -> A(x + 1) B; geom: N; } "
    "module B() { } } A(1) A(2);",
    "system g { pool grid(3, 3) moore wrap; module C(real a) { rules: (C(n) C C)(C me C)(C C C(m)) : TRUE : "
    "rate a = n - m; } } C(1) C(2);",
    "system p { pool spatial(2); module P(vector position) { rules: P(q) me : TRUE : -> ; } } P(vec(0,0,0)) "
    "P(vec(1,0,0));",
]


def _check(text: str) -> None:
    try:
        model = parse_cell(text, "fuzz.cell")
    except LSysError:
        return
    assert model.same_as(parse_cell(model.to_text(), "printed.cell")), "the printer must round-trip"

    try:
        world = cell_development(model, pool_limit=200, max_cells=2000, timestep=0.25)
        world.advance(6.0)
    except LSysError:
        pass


@settings(max_examples=1500, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(st.sampled_from(FRAGMENTS), max_size=40))
def test_programs_built_from_fragments_only_raise_our_errors(parts):
    _check(" ".join(parts))


@settings(max_examples=1500, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.sampled_from(BASE), st.lists(st.tuples(st.integers(0, 2000), st.integers(0, 3),
                                                  st.sampled_from(FRAGMENTS + list("();:{}[]-=,"))), max_size=6))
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
