"""Source spans of the nodes a tree edit touches: start and end in the ORIGINAL text (comments and macros
as written), or none where the node lies inside a macro expansion; spans never change model equality."""

from __future__ import annotations

import dataclasses

from lsys_studio.lang.cell_parser import parse_cell
from lsys_studio.lang.lsys_parser import parse_lsys
from lsys_studio.lang.source import preprocess

LSYS = """\
// comment
#define STEP F F   // two steps
axiom: A; // the axiom
A -> STEP B;   /* a macro inside the rule */
/* before */ B -> A;
#define RULES C -> D; D -> C;
RULES
lsystem m {
    axiom: C;  // inner
    C -> D;
}
player p: m, channel 2;
"""


def slice_of(text: str, span: tuple) -> str:
    """The characters of ``span`` (1-based columns, end exclusive) in ``text``."""
    lines = text.split("\n")
    (l0, c0, l1, c1) = span
    if l0 == l1:
        return lines[l0 - 1][c0 - 1:c1 - 1]
    return "\n".join([lines[l0 - 1][c0 - 1:], *lines[l0:l1 - 1], lines[l1 - 1][:c1 - 1]])


def test_lsys_statements_know_where_they_are_written():
    m = parse_lsys(LSYS)
    assert slice_of(LSYS, m.axiom_span) == "axiom: A;"
    assert [slice_of(LSYS, p.span) for p in m.productions[:2]] == ["A -> STEP B;", "B -> A;"]
    assert m.productions[0].span == (4, 1, 4, 13)  # original columns: STEP is 4 characters, its expansion 3
    name, block = m.systems[0]
    assert slice_of(LSYS, block.span) == "lsystem m {\n    axiom: C;  // inner\n    C -> D;\n}"
    assert slice_of(LSYS, block.axiom_span) == "axiom: C;"
    assert slice_of(LSYS, block.productions[0].span) == "C -> D;"
    assert slice_of(LSYS, m.players[0].span) == "player p: m, channel 2;"


def test_statements_written_by_a_macro_have_no_span():
    m = parse_lsys(LSYS)
    assert [p.strict.name for p in m.productions[2:]] == ["C", "D"]
    assert [p.span for p in m.productions[2:]] == [(), ()]


def test_a_rule_starting_with_a_macro_maps_to_the_macro_name():
    text = "#define HEAD A\naxiom: A;\nHEAD -> B;\n"
    (p,) = parse_lsys(text).productions
    assert slice_of(text, p.span) == "HEAD -> B;"


def test_spans_do_not_take_part_in_equality():
    m = parse_lsys(LSYS)
    p = m.productions[0]
    assert dataclasses.replace(p, span=()) == p
    assert m.with_changes(span=(1, 1, 1, 2), axiom_span=()) == m
    assert "span" not in repr(p)


CELL = """\
#define N0 60
// a module
module tone(real p) {
  geom:
    [ absN(N0) N ];   // plays
}

system piece() {
    /* nested */ module inner() {
      geom:
        [ N ];
    }
} tone(1) inner();
"""


def test_cell_systems_and_modules_know_where_they_are_written():
    prog = parse_cell(CELL)
    tone, piece = prog.root.items[0], prog.root.items[1]
    assert slice_of(CELL, tone.span).startswith("module tone(real p) {") and slice_of(CELL, tone.span).endswith(
        "// plays\n}")
    assert tone.span == (3, 1, 6, 2)
    assert slice_of(CELL, piece.span).startswith("system piece() {")
    assert slice_of(CELL, piece.span).endswith("} tone(1) inner();")
    inner = piece.items[0]
    assert inner.span == (9, 18, 12, 6)
    assert slice_of(CELL, inner.span) == "module inner() {\n      geom:\n        [ N ];\n    }"
    assert dataclasses.replace(inner, span=()) == inner


def test_cell_definitions_written_by_a_macro_have_no_span():
    text = "#define M module m() { geom: [ N ]; }\nM\nsystem s() { } m();\n"
    prog = parse_cell(text)
    assert prog.root.items[0].name == "m" and prog.root.items[0].span == ()
    assert slice_of(text, prog.root.items[1].span) == "system s() { } m();"


def test_original_span_maps_expanded_columns_back():
    src = preprocess("#define AB x y z\nQ AB R;\n")
    assert src.expanded.split("\n")[1] == "Q x y z R;"
    assert src.original_span(2, 1, 2, 11) == (2, 1, 2, 8)  # the whole statement, ';' included
    assert src.original_span(2, 3, 2, 11) == (2, 3, 2, 8)  # starts where the macro is written
    assert src.original_span(2, 1, 2, 6) == ()  # ends inside the expansion
    assert src.original_span(2, 5, 2, 11) == ()  # starts inside the expansion
