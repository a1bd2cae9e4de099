"""Tree edits without a GUI (``lang.tree_edit``, ``lang.source_splice``): a program seen as a tree of nodes,
and an edit that changes only the edited node's characters of the composer's text and parses it again."""

from __future__ import annotations

import pytest

from lsys_studio.lang.loader import parse_program
from lsys_studio.lang.source_splice import SpliceError
from lsys_studio.lang.tree_edit import CellAdapter, LSystemAdapter, adapter_for, library_entries

LSYS = """\
// a melody
#define STEP C E   // a macro
axiom: C;

C -> STEP;      // the first rule
E -> C G C;     // the second
"""
CELL = """\
// chords
module triad() {
  geom:
    [ N ];
}

system chords() {
} triad();
"""


def _node(adapter, model, label: str):
    return next(n for n in adapter.tree(model).walk() if n.label == label)


def test_an_lsys_edit_keeps_every_comment_and_macro_and_gives_the_model_of_the_new_text():
    model = parse_program(LSYS, "lsys", "melody.lsys")
    adapter = adapter_for(model)
    assert isinstance(adapter, LSystemAdapter)
    second = _node(adapter, model, "E -> C G C;")
    edit = adapter.replace(model, second.path, "E -> G G;")
    assert edit.text == LSYS.replace("E -> C G C;", "E -> G G;") and not edit.reprinted
    assert edit.model == parse_program(edit.text, "lsys", "melody.lsys")
    removed = adapter.remove(model, second.path)
    assert removed.text == LSYS.replace("E -> C G C;     // the second\n", "// the second\n")  # no comment lost
    with pytest.raises(SpliceError) as caught:
        adapter.replace(model, second.path, "E -> ;;(")
    assert all(d.file == "fragment" for d in caught.value.diagnostics)  # located in the fragment typed


def test_a_cell_edit_splices_the_text_and_the_library_lists_the_parts(tmp_path):
    model = parse_program(CELL, "cell", "chords.cell")
    adapter = adapter_for(model)
    assert isinstance(adapter, CellAdapter)
    triad = _node(adapter, model, "module triad")
    edit = adapter.duplicate(model, triad.path)
    assert edit.text.startswith("// chords\nmodule triad() {") and "}\nmodule triad_2() {" in edit.text
    (tmp_path / "chords.cell").write_text(CELL, encoding="utf-8")
    (tmp_path / "melody.lsys").write_text(LSYS, encoding="utf-8")
    (tmp_path / "broken.lsys").write_text("axiom: (", encoding="utf-8")  # skipped, not an error
    entries = library_entries([tmp_path])
    assert [(name, [kind for kind, _label, _text in parts]) for _folder, name, parts in entries] == [
        ("chords.cell", ["module", "system"]), ("melody.lsys", ["production", "production"])]
