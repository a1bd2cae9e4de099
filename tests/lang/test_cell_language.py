"""The .cell language (thesis 9.3): every form parses into the model, and the printer writes any model
back as text that parses to the same model (the tree editor relies on it)."""

import dataclasses

import pytest
from support.paths import REPO

import lsys_studio
from lsys_studio.lang.cell_model import CellProgram, Context, ModuleDef, Pattern, SystemDef
from lsys_studio.lang.cell_parser import parse_cell

GRAMMARS = REPO / "grammars"
CELL_FILES = sorted(GRAMMARS.glob("*.cell"))

EVERY_FORM = '''
#define K 3
set timestep = 1 / 8;
set seed = 7;
real shared = K * 2;            // root state, seen everywhere
pool limit(5000);
module I() { }
system s(integer n, real x, vector p, string label) {
    module A;                                   // forward declaration
    system inner;
    int count = 0, other = n + 1;
    real a = 1.5;
    vector v = vec(1, 2, 3);
    string tag = "t";
    a = x;
    pool grid(4, 4) moore wrap limit(100);
    module A(real y, integer k) {
        real z = y * 2;
        z = y = 0;
      rules:
        : TRUE : rate z = -z, rate rate y = rate z - 1;
        A(q, r) me A(w) : age > QN && q < w || !(r == k) : z = q, -> A(q, k) me A(1) [ I ] ( I I );
        (A)(A me A)(A) : time >= 2 * timestep : -> me(y + 1, k);
        : age > WN : -> ;
      geom:
        [ vol(z) cc(74, 0.5) N incN(3, 0) C#4 e& ] + F(1) (N N) sphere(x(v));
    }
    system inner(real w) {
        module B() { rules: : age > 1 : -> s::A(1, 2) root::I s::inner::B; }
      geom:
        key(1);
    } B();
  geom:
    chan(2) TP(x(v), y(v), z(v));
} A(1, 2) inner(3);
system top { } s(1, 2.5, vec(0, 0, 0), "go");
'''


def test_load_dispatches_a_cell_file_to_the_cell_language():
    model = lsys_studio.load(GRAMMARS / "cell_scale.cell")
    assert isinstance(model, CellProgram) and model.kind == "cell"
    assert model.top_name == "piece" and model.name.endswith("cell_scale.cell")


def test_every_form_of_the_language_parses_into_the_model():
    with pytest.raises(lsys_studio.errors.SourceError, match="unknown command 'TP'"):
        parse_cell(EVERY_FORM, "forms.cell")
    m = parse_cell(EVERY_FORM.replace("TP(x(v), y(v), z(v))", "f(x(v))"), "forms.cell")
    assert m.settings_dict == {"timestep": 0.125, "seed": 7.0}
    s = m.root.find("s")
    assert [p.type for p in s.params] == ["integer", "real", "vector", "string"]
    assert s.pool.kind == "grid" and s.pool.neighbourhood == "moore" and s.pool.wrap
    a = s.find("A")
    assert isinstance(a, ModuleDef) and [p.name for p in a.params] == ["y", "k"]
    calcs = a.rules[0].calcs
    assert [(c.target, c.order) for c in calcs] == [("z", 1), ("y", 2)]
    ctx = a.rules[1].context
    assert ctx.dims == 1 and [p.name for p in ctx.rows[0]] == ["A", "me", "A"]
    assert ctx.rows[0][0] == Pattern("A", ("q", "r"))
    assert a.rules[2].context.dims == 2 and a.rules[2].context.offsets()[0][:2] == (0, -1)
    assert [c.name for c in a.rules[1].successor] == ["A", "me", "A", "[", "I", "]", "(", "I", "I", ")"]
    assert a.rules[3].successor == ()
    assert [g.name for g in a.geom][:7] == ["[", "vol", "cc", "N", "incN", "C#4", "e&"]
    inner = s.find("inner")
    assert isinstance(inner, SystemDef) and inner.geom[0].name == "key"
    assert [c.name for c in inner.find("B").rules[0].successor] == ["s::A", "root::I", "s::inner::B"]


@pytest.mark.parametrize("path", CELL_FILES, ids=lambda p: p.name)
def test_the_printer_writes_each_example_back_to_the_same_model(path):
    model = lsys_studio.load(path)
    text = model.to_text()
    again = parse_cell(text, "printed.cell")
    assert again.same_as(model)
    assert again.to_text() == text, "printing is stable"


def test_the_printer_round_trips_every_form():
    model = parse_cell(EVERY_FORM.replace("TP(x(v), y(v), z(v))", "f(x(v))"), "forms.cell")
    assert parse_cell(model.to_text()).same_as(model)


def test_an_edited_model_prints_and_parses_as_edited():
    # the tree editor's way: make a new model from the old one, print it, parse it
    model = lsys_studio.load(GRAMMARS / "cell_scale.cell")
    scale = model.root.find("scale")
    note = scale.find("note")
    faster = dataclasses.replace(note, rules=tuple(
        dataclasses.replace(r, predicate=parse_cell("system q { module m() { rules: : age > EN : -> ; } } m;")
                            .root.find("q").find("m").rules[0].predicate) for r in note.rules))
    new_scale = dataclasses.replace(scale, items=tuple(faster if i is note else i for i in scale.items))
    edited = dataclasses.replace(model, root=dataclasses.replace(
        model.root, items=tuple(new_scale if i is scale else i for i in model.root.items)))
    printed = edited.to_text()
    assert "age > EN" in printed
    assert parse_cell(printed).same_as(edited) and not edited.same_as(model)


def test_models_are_immutable_and_compare_without_positions():
    a = parse_cell("system s { module A() { } } A();")
    b = parse_cell("\n\n  system s {\n module A() { }\n }\n A();")
    assert a.same_as(b) and a.root == b.root
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.root.find("s").name = "t"


def test_the_top_system_is_the_last_one_defined_or_the_one_chosen():
    text = "system a { } ; system b { } ;"
    assert parse_cell(text).top_name == "b"
    assert parse_cell(text, system="a").top_name == "a"


def test_a_context_row_is_centred_on_me():
    ctx = Context(((Pattern("N"),), (Pattern("W"), Pattern("me"), Pattern("E")), (Pattern("S"),)), 2)
    assert [(dx, dy, p.name) for dx, dy, p in ctx.offsets()] == [(0, -1, "N"), (-1, 0, "W"), (1, 0, "E"),
                                                                 (0, 1, "S")]
    moore = Context(((Pattern("a"), Pattern("b"), Pattern("c")), (Pattern("me"),), (Pattern("g"),)), 2)
    assert [(dx, dy) for dx, dy, _p in moore.offsets()] == [(-1, -1), (0, -1), (1, -1), (0, 1)]


def test_warnings_say_when_a_context_name_hides_the_cells_own():
    m = parse_cell("system s { module A(real d) { rules: A(d) me : d > 1 : -> ; } } A(1);", "w.cell")
    assert [w.message for w in m.warnings] == ["context variable 'd' hides the cell's own 'd' in this rule"]
