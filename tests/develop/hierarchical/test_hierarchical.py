"""Hierarchical L-systems (thesis 11.5.5, Figure 11-3): successors that hold whole L-systems developing on their
own, at their own rates, with parameters passed from the system that creates them."""

from __future__ import annotations

import pytest

import lsys_studio
from lsys_studio.develop.engines import compile_model, derivation, derive
from lsys_studio.develop.hierarchical import HierarchicalWord
from lsys_studio.errors import SourceError
from lsys_studio.interpret import development_for, perform

TWO_SETS = """\
lsystem B(r) { axiom: C(r); C(x) -> C(x + 1) D; }
axiom: A;
A -> A B(2);
"""


def test_an_instance_starts_at_its_axiom_and_develops_by_its_own_rules():
    words = [str(w) for w in derivation(lsys_studio.load(TWO_SETS), 3)]
    assert words == ["A", "A C(2)", "A C(2) C(3) D", "A C(2) C(3) D C(4) D D"]


def test_figure_11_3_table_iterations_across_and_instance_iterations_down():
    table = compile_model(lsys_studio.load(TWO_SETS)).table(3)
    assert table[3] == ["A C(2) C(3) D C(4) D D", "B[2.0] step 2: C(4) D D", "B[2.0] step 1: C(3) D",
                        "B[2.0] step 0: C(2)"]


def test_parameters_are_passed_and_bound_inside_the_block():
    text = "lsystem M(root, n) { axiom: NR(root) x; x : n > 0 -> x .; }\naxiom: M(7, 1) M(0, 0);\n"
    assert str(derive(lsys_studio.load(text), 2)) == "NR(7) x . . NR(0) x"


def test_a_block_develops_at_its_own_rate():
    text = "lsystem S { set rate = 1/2; axiom: s; s -> s .; }\nlsystem F { set rate = 2; axiom: f; f -> f ,; }\n" \
           "axiom: S F;\n"
    words = [str(w) for w in derivation(lsys_studio.load(text), 4)]
    assert words == ["s f", "s f , ,", "s . f , , , ,", "s . f , , , , , ,", "s . . f , , , , , , , ,"]


def test_instances_nest_and_pass_parameters_on():
    text = ("lsystem Outer(k) { axiom: o Inner(k * 10); o -> o; }\n"
            "lsystem Inner(v) { axiom: i(v); i(x) -> i(x + 1); }\n"
            "axiom: Outer(1);\n")
    w = derive(lsys_studio.load(text), 3)
    assert str(w) == "o i(13)"
    assert isinstance(w, HierarchicalWord) and w.instances[0].word.instances[0].args == (10.0,)


def test_stepping_from_a_word_needs_nothing_else_so_snapshots_restart_exactly():
    compiled = compile_model(lsys_studio.load(TWO_SETS))
    w = compiled.axiom_word()
    for k in range(1, 4):
        w = compiled.step(w, k)
    again = compiled.step(w, 4)
    assert str(compiled.step(w, 4)) == str(again)


def test_stochastic_instances_draw_from_the_top_generator():
    text = "seed 4;\nlsystem R { axiom: x; x -> x C : 0.5; x -> x E : 0.5; }\naxiom: R R;\n"
    a = str(derive(lsys_studio.load(text), 6))
    assert a == str(derive(lsys_studio.load(text), 6))
    assert a != str(derive(lsys_studio.load(text.replace("seed 4", "seed 5")), 6))
    left, right = a.split(" x ")[0], a.split(" x ")[1]
    assert left != right  # two instances of one block, each its own development


def test_a_hierarchical_composition_plays_its_flattened_words():
    text = "lsystem M(r) { axiom: NR(r) m; m -> m .; }\naxiom: M(0) M(4);\nset steps = 2;\n"
    perf = perform(development_for(lsys_studio.load(text)))
    assert [n.pitch for n in perf.notes()] == [60, 64, 60, 60, 64, 64]


@pytest.mark.parametrize("text, message", [
    ("lsystem B(r) { axiom: C; }\naxiom: B(1, 2);\n", "lsystem 'B' takes 1 parameter(s), not 2"),
    ("lsystem B { axiom: C; }\naxiom: B;\nB -> C;\n", "'B' is an lsystem block: it develops by its own rules"),
    ("lsystem B(1) { axiom: C; }\naxiom: B(1);\n", "the parameters of an lsystem block are distinct names"),
    ("lsystem B(r) { axiom: C(q); }\naxiom: B(1);\n", "unknown name 'q'"),
])
def test_block_mistakes_are_reported(text, message):
    with pytest.raises(SourceError) as info:
        lsys_studio.load(text)
    assert message in info.value.diagnostics[0].message


def test_parametrised_blocks_print_back():
    model = lsys_studio.load(TWO_SETS)
    assert "lsystem B(r) {" in model.to_text()
    assert str(derive(lsys_studio.load(model.to_text()), 3)) == str(derive(model, 3))
