"""Clicking a note of an ``.lsys`` piece in the piano roll names the production that made it, selects that
production (or the axiom) in the gene splicer and puts the editor's cursor on its line."""

from __future__ import annotations

# mu0 = C, mu1 = C E, mu2 = C E G, played one after another, one beat per note
PIECE = "set steps = 2;\naxiom: C;\nC -> C E;\nE -> G;\n"


def test_clicking_a_note_selects_the_production_that_made_it_and_its_line(make_window, gui, qtbot, tmp_path):
    path = tmp_path / "grow.lsys"
    path.write_text(PIECE)
    window = make_window(path)
    roll = window.pianoroll

    g = gui.click_note(roll, 5.0, 67)  # the G of mu2, made by E -> G (line 4) at step 2
    assert (g.start_beats, g.pitch) == (5.0, 67)
    assert g.source == "E -> G · line 4 · step 2"
    assert "made by: E -> G · line 4 · step 2" in roll.info.text()
    node = window.tree.selected_node()
    assert (node.kind, node.line, node.label) == ("production", 4, "E -> G;")
    cursor = window.editor.textCursor()
    assert cursor.blockNumber() + 1 == 4 and cursor.selectedText() == "E -> G;"

    c = gui.click_note(roll, 0.0, 60)  # mu0's C: the axiom
    assert c.source == "axiom: C · line 2 · step 0"
    node = window.tree.selected_node()
    assert (node.kind, node.line) == ("axiom", 2)
    assert window.editor.textCursor().blockNumber() + 1 == 2

    e = gui.click_note(roll, 4.0, 64)  # mu2's E, made by C -> C E (line 3) at step 2
    assert e.source == "C -> C E · line 3 · step 2"
    node = window.tree.selected_node()
    assert (node.kind, node.line) == ("production", 3)
    assert window.editor.textCursor().block().text() == "C -> C E;"
