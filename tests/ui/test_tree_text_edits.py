"""Tree edits change only the edited node's text: every comment, blank line and ``#define`` of the composer's
program stays as written, undo gives the exact original text back, and an edit that has to print the whole
program again (the node lies inside a macro) asks first, and says so in the messages panel."""

from __future__ import annotations

from PySide6.QtWidgets import QMessageBox

LSYS = """\
// A melody with comments the composer wrote.
#define STEP C E   // a macro: two notes
/* the axiom */
axiom: C;

C -> STEP;      // the first rule
E -> C G C;     // the second
G ->;           // and silence

// a second voice
lsystem bass {
    axiom: C;   // it starts low
    C -> G;
}
player lead;
player bass: bass, channel 2;   // played by the bass
"""

CELL = """\
// chords with comments
#define FILTERF 74

// the rising chord
module triad() {
    real volume = 0;  // starts silent
  rules:
    : volume < 1 : rate volume = 0.5;
  geom:
    [ vol(volume) cc(FILTERF, volume) N ];
}

/* the falling one */
module fall() {
  geom:
    [ N ];
}

system chords() {
    // inner
    module inner() {
      geom:
        [ N ];
    }
} absN(60) triad();
"""

EXTRA = "module extra() {\n  geom:\n    [ N ];\n}"


def _open(make_window, gui, tmp_path, name: str, text: str):
    path = tmp_path / name
    path.write_text(text)
    window = make_window(path)
    assert window.document.text == text
    return window


def _edit_and_undo(window, gui, edit, expected: str) -> None:
    """``edit()`` gives exactly ``expected`` as the document's text; undo gives the original back."""
    doc, original = window.document, window.document.text
    assert edit()
    gui.wait_settled(window)
    assert doc.text == expected
    assert window.document.diagnostics == [] or all(d.severity != "error" for d in window.document.diagnostics)
    assert not [r for r in window.messages.rows() if "re-printed" in r[2]]
    doc.undo_stack.undo()
    gui.wait_settled(window)
    assert doc.text == original


def _node(tree, label: str):
    return next(n for n in tree.root_node.walk() if n.label == label)


def test_lsys_tree_edits_keep_comments_and_macros(make_window, gui, tmp_path):
    window = _open(make_window, gui, tmp_path, "melody.lsys", LSYS)
    tree = window.tree
    assert _node(tree, "C -> C E;")  # the macro's expansion is what the tree shows

    def select(label):
        assert tree.select_path(_node(tree, label).path)

    select("E -> C G C;")
    _edit_and_undo(window, gui, tree.remove_selected,
                   LSYS.replace("E -> C G C;     // the second", "// the second"))
    select("E -> C G C;")
    _edit_and_undo(window, gui, lambda: tree.replace_selected("E -> G G;"),
                   LSYS.replace("E -> C G C;     //", "E -> G G;     //"))
    select("C -> C E;")
    _edit_and_undo(window, gui, lambda: tree.insert_text("D -> E;", "after"),
                   LSYS.replace("// the first rule\n", "// the first rule\nD -> E;\n"))
    select("E -> C G C;")
    _edit_and_undo(window, gui, tree.duplicate_selected,
                   LSYS.replace("// the second\n", "// the second\nE -> C G C;\n"))
    select("lsystem bass")
    _edit_and_undo(window, gui, tree.duplicate_selected,
                   LSYS.replace("    C -> G;\n}\n", "    C -> G;\n}\nlsystem bass_2 {\n    axiom: C;   // it starts low\n"
                                "    C -> G;\n}\n"))
    select("C -> C E;")  # the first production carries the macro name with it when it moves
    _edit_and_undo(window, gui, lambda: tree.move(_node(tree, "C -> C E;"), _node(tree, "G ->;"), "after"),
                   LSYS.replace("C -> STEP;      // the first rule", "// the first rule")
                   .replace("// and silence\n", "// and silence\nC -> STEP;\n"))
    select("C -> G;")  # a drop onto a node of the lsystem block: the tree's dropEvent emits this
    _edit_and_undo(window, gui, lambda: tree.tree.dropped.emit(_node(tree, "G ->;"), _node(tree, "C -> G;"), "before")
                   or True,
                   LSYS.replace("G ->;           // and silence", "// and silence")
                   .replace("    C -> G;\n", "    G ->;\n    C -> G;\n"))
    select("player lead;")  # spliced in from the library panel
    _edit_and_undo(window, gui, lambda: window.library.spliceRequested.emit("player harp, channel 3;") or True,
                   LSYS.replace("player lead;\n", "player lead;\nplayer harp, channel 3;\n"))
    select("axiom: C")
    _edit_and_undo(window, gui, lambda: tree.replace_selected("axiom: E;"),
                   LSYS.replace("axiom: C;\n\n", "axiom: E;\n\n"))


def test_cell_tree_edits_keep_comments_and_macros(make_window, gui, tmp_path):
    window = _open(make_window, gui, tmp_path, "chords.cell", CELL)
    tree = window.tree

    def select(name):
        node = next(n for n in tree.root_node.walk() if n.name == name)
        assert tree.select_path(node.path)
        return node

    select("fall")
    _edit_and_undo(window, gui, tree.remove_selected,
                   CELL.replace("module fall() {\n  geom:\n    [ N ];\n}\n", ""))
    select("inner")
    _edit_and_undo(window, gui, lambda: tree.replace_selected(EXTRA),
                   CELL.replace("    module inner() {\n      geom:\n        [ N ];\n    }\n",
                                "    module extra() {\n      geom:\n        [ N ];\n    }\n"))
    select("triad")
    _edit_and_undo(window, gui, lambda: tree.insert_text(EXTRA, "after"),
                   CELL.replace("N ];\n}\n\n/*", f"N ];\n}}\n{EXTRA}\n\n/*"))
    select("inner")
    _edit_and_undo(window, gui, tree.duplicate_selected,
                   CELL.replace("        [ N ];\n    }\n", "        [ N ];\n    }\n    module inner_2() {\n"
                                "      geom:\n        [ N ];\n    }\n"))
    fall, chords = select("fall"), select("chords")
    _edit_and_undo(window, gui, lambda: tree.tree.dropped.emit(fall, chords, "into") or True,
                   CELL.replace("module fall() {\n  geom:\n    [ N ];\n}\n", "")
                   .replace("        [ N ];\n    }\n", "        [ N ];\n    }\n    module fall() {\n      geom:\n"
                            "        [ N ];\n    }\n"))
    select("chords")  # spliced in from the library panel: into the selected system
    _edit_and_undo(window, gui, lambda: tree.insert_text(EXTRA, "into"),
                   CELL.replace("        [ N ];\n    }\n", "        [ N ];\n    }\n    module extra() {\n"
                                "      geom:\n        [ N ];\n    }\n"))


def test_an_edit_inside_a_macro_asks_before_reprinting_the_program(make_window, gui, tmp_path):
    text = ("// two rules in one macro\n#define RULES E -> C G C; G ->;\naxiom: C;\nC -> E;   // kept?\n"
            "RULES\n")
    window = _open(make_window, gui, tmp_path, "macro.lsys", text)
    tree, doc = window.tree, window.document
    assert tree.select_path(_node(tree, "E -> C G C;").path)
    assert tree.remove_selected()
    assert tree.reprint_box.isVisible() and "Re-print the whole program?" in tree.reprint_box.text()
    tree.reprint_box.button(QMessageBox.StandardButton.No).click()  # asked first: No leaves the text alone
    gui.wait_settled(window)
    assert doc.text == text and not doc.undo_stack.canUndo()
    assert tree.remove_selected()
    tree.reprint_box.button(QMessageBox.StandardButton.Yes).click()
    gui.wait_settled(window)
    assert "#define" not in doc.text and "//" not in doc.text  # the printer's text: the macro and comments gone
    assert [n.label for n in tree.root_node.children if n.kind == "production"] == ["C -> E;", "G ->;"]
    rows = [r for r in window.messages.rows() if "re-printed" in r[2]]
    assert rows and rows[0][0] == "warning" and "comments were lost" in rows[0][2]
    doc.undo_stack.undo()
    gui.wait_settled(window)
    assert doc.text == text
    # a production outside the macro is still edited in place
    assert tree.select_path(_node(tree, "C -> E;").path)
    assert tree.replace_selected("C -> G;")
    gui.wait_settled(window)
    assert doc.text == text.replace("C -> E;", "C -> G;")
