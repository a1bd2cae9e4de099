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


# mu0 = D A, mu1 = D [melody: C], mu2 = D [melody: C E]; one beat per note
HIERARCHY = "set steps = 2;\nlsystem melody {\n    axiom: C;\n    C -> C E;\n}\naxiom: D A;\nA -> melody;\n"


def test_a_note_of_a_block_selects_the_blocks_production_or_axiom(make_window, gui, tmp_path):
    path = tmp_path / "nested.lsys"
    path.write_text(HIERARCHY)
    window = make_window(path)
    roll = window.pianoroll

    e = gui.click_note(roll, 6.0, 64)  # mu2's E: melody's C -> C E (line 4) at step 2
    assert e.source == "melody: C -> C E · line 4 · step 2"
    assert "made by: melody: C -> C E · line 4 · step 2" in roll.info.text()
    node = window.tree.selected_node()
    assert (node.kind, node.line, node.label, node.path[0]) == ("production", 4, "C -> C E;", ("lsystem", 0))
    assert window.editor.textCursor().block().text() == "    C -> C E;"

    c = gui.click_note(roll, 3.0, 60)  # mu1's C: melody's axiom, started at step 1
    assert c.source == "melody: axiom: C · line 3 · step 1"
    node = window.tree.selected_node()
    assert (node.kind, node.line, node.path[0]) == ("axiom", 3, ("lsystem", 0))
    assert window.editor.textCursor().blockNumber() + 1 == 3


def test_a_note_made_by_a_music_context_production_selects_it(make_window, gui, tmp_path):
    path = tmp_path / "context.lsys"
    path.write_text("set steps = 1;\naxiom: C E G;\nC E | G -> D;\n")  # mu1 = C E D: the D at beat 5
    window = make_window(path)
    d = gui.click_note(window.pianoroll, 5.0, 62)
    assert d.source == "C E | G -> D · line 3 · step 1"
    node = window.tree.selected_node()
    assert (node.kind, node.line) == ("production", 3)
    assert window.editor.textCursor().block().text() == "C E | G -> D;"


def test_sources_on_one_line_find_the_right_node():
    """A block written on one line: its axiom and production share the line; the source's kind and block decide."""
    from lsys_studio.lang import parse_lsys
    from lsys_studio.lang.tree_edit import LSystemAdapter

    model = parse_lsys("lsystem a { axiom: C; C -> E; }\nlsystem b { axiom: C; C -> G; }\naxiom: C a b;\n")
    find = LSystemAdapter().find_source
    assert find(model, "a: C -> E · line 1 · step 1") == (("lsystem", 0), ("production", 0))
    assert find(model, "a: axiom: C · line 1 · step 0") == (("lsystem", 0), ("axiom", 0))
    assert find(model, "b: axiom: C · line 2 · step 0") == (("lsystem", 1), ("axiom", 0))
    assert find(model, "axiom: C a b · line 3 · step 0") == (("axiom", 0),)
