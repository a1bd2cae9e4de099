"""Issue 17 (a): every GUI edit changes only the characters of what it edits. A Players-panel change writes
only the option's value into that player's statement; tree Replace offers the node as written (macro names,
not their expansion); where an edit cannot be made in place the studio asks before re-printing."""

from __future__ import annotations

import difflib

from PySide6.QtWidgets import QMessageBox

HEADER = """\
// A copy of the trio, full of the composer's own comments and macros.
#define LEADPROG "Flute"   // the lead's instrument
#define SWELL(x) min(1, x + 0.09)

/* a block comment
   over two lines */
"""


def _trio(gui) -> str:
    text = (gui.grammars / "trio_players_11_6_2.lsys").read_text()
    text = HEADER + text.replace("vol(x) -> vol(min(1, x + 0.09));", "vol(x) -> vol(SWELL(x));   // swell")
    text = text.replace('player lead, program "Flute",', "player lead, program LEADPROG,  // set above\n      ")
    return text.replace('player pad: pad, program "Pad 2 (warm)";',
                        'player pad: pad,\n    program 90,   // a number, as written\n    channel 03;\n')


def _changed(old: str, new: str) -> list[str]:
    return [ln for ln in difflib.ndiff(old.splitlines(), new.splitlines()) if ln[:1] in "+-"]


def test_players_panel_edits_change_only_the_option_value(make_window, gui, tmp_path):
    path = tmp_path / "trio.lsys"
    text = _trio(gui)
    path.write_text(text)
    window = make_window(path)
    doc, panel = window.document, window.players
    assert [p.name for p in panel.players] == ["lead", "bass", "pad"]
    oboe = next(i for i in range(panel.cellWidget(0, 2).count()) if panel.cellWidget(0, 2).itemText(i).endswith(" Oboe"))
    panel.cellWidget(0, 2).setCurrentIndex(oboe)  # the composer picks Oboe for the lead
    gui.wait_developed(window)
    assert doc.text == text.replace("program LEADPROG,", 'program "Oboe",')
    assert _changed(text, doc.text) == ["- player lead, program LEADPROG,  // set above",
                                        '+ player lead, program "Oboe",  // set above']
    panel = window.players
    panel.cellWidget(1, 1).setValue(5)  # the bass to channel 5: a new option at the statement's end
    gui.wait_developed(window)
    expected = text.replace("program LEADPROG,", 'program "Oboe",').replace("pan 0.65;", "pan 0.65, channel 5;")
    assert doc.text == expected
    window.players.cellWidget(2, 2).setCurrentIndex(80)  # pad: its number stays a number
    gui.wait_developed(window)
    expected = expected.replace("program 90,", "program 81,")
    assert doc.text == expected
    assert "03;" in doc.text and "#define SWELL(x)" in doc.text
    assert not [r for r in window.messages.rows() if "re-printed" in r[2]]
    for _ in range(3):
        doc.undo_stack.undo()
    gui.wait_settled(window)
    assert doc.text == text


def test_a_player_written_by_a_macro_is_reprinted_only_when_the_composer_says_so(make_window, gui, tmp_path):
    text = "// lead by macro\n#define LEAD player lead, program 1;\naxiom: C D E;\nLEAD\n"
    path = tmp_path / "macro_player.lsys"
    path.write_text(text)
    window = make_window(path)
    window.players.cellWidget(0, 1).setValue(4)
    box = window.reprint_box
    assert box.isVisible() and "Re-print the whole program?" in box.text()
    box.button(QMessageBox.StandardButton.No).click()
    gui.wait_settled(window)
    assert window.document.text == text
    assert window.players.cellWidget(0, 1).value() == 1  # the panel shows the program's value again
    window.players.cellWidget(0, 1).setValue(4)
    window.reprint_box.button(QMessageBox.StandardButton.Yes).click()
    gui.wait_developed(window)
    assert "#define" not in window.document.text and "channel 4" in window.document.text
    assert [r for r in window.messages.rows() if "re-printed" in r[2]]


def test_tree_replace_offers_and_keeps_the_macros_it_was_written_with(make_window, gui, tmp_path):
    path = tmp_path / "sonata.cell"
    text = (gui.grammars / "cell_sonata.cell").read_text()
    path.write_text(text)
    window = make_window(path)
    tree, doc = window.tree, window.document
    node = next(n for n in tree.root_node.walk() if n.kind == "module" and n.name == "dev")
    assert tree.select_path(node.path)
    dialog = tree.open_fragment_editor("replace")
    shown = dialog.editor.toPlainText()
    assert "PICK(floor(i / 8)" in shown and "MELODY(0, fmod(i, 8))" in shown and "EN" in shown
    assert "(floor(i / 8) == 0)" not in shown  # not the expansion
    dialog.editor.setPlainText(shown.replace("i < 23", "i < 22"))
    assert dialog.try_accept()
    gui.wait_settled(window)
    assert doc.text == text.replace("age > EN && i < 23 :", "age > EN && i < 22 :")
    doc.undo_stack.undo()
    gui.wait_settled(window)
    assert doc.text == text


def test_after_a_removal_leaves_errors_the_next_tree_edit_still_splices(make_window, gui, tmp_path):
    """Removing a section others name leaves the program with errors; putting it back (Insert) splices the
    text at the moved place: no re-print, every comment and #define stays."""
    path = tmp_path / "sonata.cell"
    text = (gui.grammars / "cell_sonata.cell").read_text()
    path.write_text(text)
    window = make_window(path)
    tree, doc = window.tree, window.document
    node = next(n for n in tree.root_node.walk() if n.name == "development")
    written = tree.adapter.source_of(tree.model, node.path)
    assert tree.select_path(node.path) and tree.remove_selected()
    gui.wait_settled(window)
    assert any(d.severity == "error" for d in doc.diagnostics)
    earlier = [n for n in tree.root_node.walk() if n.path and n.path[:-1] == node.path[:-1] and n.path < node.path]
    assert tree.insert_text(written, "after", earlier[-1])
    gui.wait_settled(window)
    assert getattr(tree, "reprint_box", None) is None
    assert not [d for d in doc.diagnostics if d.severity == "error"]
    kept = [ln for ln in text.splitlines() if "//" in ln or ln.startswith("#define")]
    assert [ln for ln in doc.text.splitlines() if "//" in ln or ln.startswith("#define")] == kept
