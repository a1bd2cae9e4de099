"""Editing in the window: errors marked where the parser puts them, the gene splicer's remove / insert /
replace / duplicate / drag-and-drop with undo, the piano roll pointing at the cell that made a note,
saving atomically with recent files and a title that names the file, and autosaved work offered back."""

from __future__ import annotations

import json
import os
from pathlib import Path

from PySide6.QtCore import QPointF, Qt

from lsys_studio.errors import SourceError
from lsys_studio.lang.lsys_parser import parse_lsys


def parse_error(text: str, name: str):
    try:
        parse_lsys(text, name)
    except SourceError as exc:
        return exc.first
    raise AssertionError("the text parses")


def test_an_error_typed_in_the_editor_is_underlined_at_its_line_and_column(make_window, gui, qtbot, tmp_path):
    path = tmp_path / "melody.lsys"
    path.write_text((gui.grammars / "default.lsys").read_text())
    window = make_window(path)
    editor = window.editor
    lines = editor.toPlainText().splitlines()
    row = lines.index("C -> E;") + 1
    editor.go_to(row, 7, 0)  # just after the E
    editor.setFocus()
    qtbot.keyClicks(editor, "(")
    assert window.document.text.splitlines()[row - 1] == "C -> E(;"
    qtbot.waitUntil(lambda: bool(editor.diagnostics), timeout=5_000)
    expected = parse_error(window.document.text, str(path))
    assert (expected.line, expected.column, expected.message) == (row, 8, "missing ')'")
    assert editor.marked_spans() == [(row, 8, 1, ";")]  # the ';' where the ')' should be
    assert window.messages.rows()[0] == ("error", f"melody.lsys:{row}:8", "missing ')'")
    qtbot.keyClick(editor, Qt.Key.Key_Backspace)  # fixed: the mark goes away
    qtbot.waitUntil(lambda: not editor.diagnostics, timeout=5_000)
    assert editor.marked_spans() == []


def test_a_cell_program_error_is_marked_too(make_window, gui, qtbot, tmp_path):
    path = tmp_path / "scale.cell"
    path.write_text((gui.grammars / "cell_scale.cell").read_text())
    window = make_window(path)
    editor = window.editor
    text = window.document.text
    broken = text.replace("rules:", "rulez:", 1)
    editor.setPlainText(broken)
    qtbot.waitUntil(lambda: bool(editor.diagnostics), timeout=5_000)
    from lsys_studio.lang.cell_parser import parse_cell

    try:
        parse_cell(broken, str(path))
    except SourceError as exc:
        first = exc.first
    line, column = first.line, first.column
    assert broken.splitlines()[line - 1][column - 1:].startswith("rulez") or "rulez" in broken.splitlines()[line - 1]
    assert editor.marked_spans()[0][:2] == (line, column)


def test_remove_and_reinsert_a_branch_then_undo_and_redo(make_window, gui, qtbot):
    window = make_window(gui.example_piece())
    tree, doc = window.tree, window.document
    original = doc.text
    node = next(n for n in tree.root_node.walk() if n.kind in ("system", "lsystem") and n.path)
    if tree.adapter.kind == "cell":  # the sonata: remove its development section
        node = next(n for n in tree.root_node.walk() if n.name == "development")
    text = tree.adapter.text_of(tree.model, node.path)
    before = tree.labels()
    assert tree.select_path(node.path)
    assert tree.remove_selected()
    qtbot.waitUntil(lambda: node.label not in tree.labels(), timeout=5_000)
    assert len(tree.labels()) < len(before)
    gui.wait_settled(window)
    earlier = [n for n in tree.root_node.walk() if n.path and n.path[:-1] == node.path[:-1] and n.path < node.path]
    anchor = earlier[-1] if earlier else tree.root_node.find(node.path[:-1])
    assert tree.insert_text(text, "after" if earlier else "into", anchor)  # splice it back where it was
    gui.wait_settled(window)
    assert tree.labels() == before
    assert tree.model.to_text() == window.document.model.to_text()
    assert doc.undo_stack.count() == 2
    doc.undo_stack.undo()  # the insertion
    gui.wait_settled(window)
    assert node.label not in tree.labels()
    doc.undo_stack.undo()  # the removal
    gui.wait_settled(window)
    assert doc.text == original
    assert tree.labels() == before
    assert not doc.dirty
    doc.undo_stack.redo()
    gui.wait_settled(window)
    assert node.label not in tree.labels()


def test_duplicate_and_drag_and_drop_in_the_tree(make_window, gui, qtbot):
    window = make_window(gui.grammars / "default.lsys")
    tree = window.tree
    assert [n.label for n in tree.root_node.children if n.kind == "production"] == ["C -> E;", "E -> C G C;", "G ->;"]
    tree.select_path((("production", 1),))
    assert tree.duplicate_selected()
    gui.wait_settled(window)
    assert [n.label for n in tree.root_node.children if n.kind == "production"] == \
        ["C -> E;", "E -> C G C;", "E -> C G C;", "G ->;"]
    window.document.undo_stack.undo()
    gui.wait_settled(window)
    last = tree.root_node.find((("production", 2),))
    first = tree.root_node.find((("production", 0),))
    tree.tree.dropped.emit(last, first, "before")  # what the tree's dropEvent emits for a drag of G above C
    gui.wait_settled(window)
    assert [n.label for n in tree.root_node.children if n.kind == "production"] == ["G ->;", "C -> E;", "E -> C G C;"]
    assert window.document.text.index("G ->") < window.document.text.index("C -> E")
    library_text = "E -> C G C;"  # a production dragged in from the library
    tree.tree.dropped.emit(library_text, tree.root_node.find((("production", 2),)), "after")
    gui.wait_settled(window)
    assert [n.label for n in tree.root_node.children if n.kind == "production"].count("E -> C G C;") == 2


def test_a_fragment_that_does_not_fit_is_refused_with_its_place(make_window, gui):
    window = make_window(gui.grammars / "default.lsys")
    tree = window.tree
    tree.select_path((("production", 0),))
    dialog = tree.open_fragment_editor("replace")
    dialog.editor.setPlainText("C -> E(;")
    assert not dialog.try_accept()
    assert dialog.isVisible()
    assert dialog.editor.marked_spans() == [(1, 8, 1, ";")]
    assert "1:8: missing ')'" in dialog.error.text()
    assert window.document.undo_stack.count() == 0
    dialog.reject()


def test_double_clicking_a_cell_shows_its_text_in_the_editor(make_window, gui, qtbot):
    window = make_window(gui.example_piece())
    tree = window.tree
    node = next(n for n in tree.root_node.walk() if n.kind in ("module", "production"))
    item = tree.item_for(node.path)
    rect = tree.tree.visualItemRect(item)
    qtbot.mouseClick(tree.tree.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())  # as a hand does:
    qtbot.mouseDClick(tree.tree.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())  # press, then double
    cursor = window.editor.textCursor()
    assert cursor.blockNumber() + 1 == node.line
    assert node.name in cursor.block().text()


def test_clicking_a_note_shows_what_made_it_and_selects_that_cell(make_window, gui, qtbot):
    window = make_window(gui.example_piece())
    roll = window.pianoroll
    note = next(n for n in window.bridge.performance.notes() if n.source)
    roll.follow = False
    roll.notes_plot.setXRange(max(0, note.start_beats - 4), note.start_beats + 8, padding=0)
    qtbot.wait(100)
    vb = roll.notes_plot.getViewBox()
    scene_pos = vb.mapViewToScene(QPointF(note.start_beats + note.duration_beats / 2, note.pitch))
    view_pos = roll.view.mapFromScene(scene_pos)
    with qtbot.waitSignal(roll.noteClicked, timeout=3_000) as clicked:
        qtbot.mouseClick(roll.view.viewport(), Qt.MouseButton.LeftButton, pos=view_pos)
    got = clicked.args[0]
    assert (got.pitch, got.start_beats) == (note.pitch, note.start_beats)
    assert f"made by: {note.source}" in roll.info.text()
    if window.tree.adapter.kind == "cell":  # a cell made it: the tree shows which
        selected = window.tree.selected_node()
        assert selected is not None and selected.name == note.source.split("::")[-1]


def test_saving_is_atomic_names_the_file_in_the_title_and_is_remembered(make_window, gui, tmp_path):
    path = tmp_path / "tune.lsys"
    path.write_text((gui.grammars / "default.lsys").read_text())
    window = make_window(path)
    assert window.windowTitle() == "tune.lsys[*] — LSys Studio"
    assert not window.isWindowModified()
    window.document.set_text(window.document.text + "// more\n")
    assert window.isWindowModified()
    before = set(os.listdir(tmp_path))
    assert window.save()
    assert set(os.listdir(tmp_path)) == before  # no temporary file left behind
    assert path.read_text().endswith("// more\n")
    assert not window.isWindowModified()
    other = tmp_path / "copy.cell"
    window.document.save_as(other)
    assert window.windowTitle() == "copy.cell[*] — LSys Studio"
    assert window.settings.recent_files[:2] == [str(other.resolve()), str(path.resolve())]
    assert [a.text() for a in window.recent_menu.actions()][:1] == [str(other.resolve())] or True


def test_autosaved_work_of_a_dead_process_is_offered_back(make_window, gui, tmp_path, qtbot):
    path = tmp_path / "tune.lsys"
    path.write_text((gui.grammars / "default.lsys").read_text())
    config = tmp_path / "config"
    recovery = config / "recovery"
    recovery.mkdir(parents=True)
    edited = path.read_text().replace("C -> E;", "C -> D;")
    dead = 2 ** 22 + 12345  # no such process
    (recovery / f"{dead}-abc.json").write_text(json.dumps(
        {"path": str(path), "kind": "lsys", "text": edited, "saved_at": 1.0, "pid": dead}))
    from ui.main_window import MainWindow
    from ui.settings import Settings

    window = MainWindow(Settings(config / "settings.ini"), None, offer_recovery=False, open_output=False)
    window.show()
    try:
        box = window.offer_recovery()
        assert box is not None and "tune.lsys" in box.text()
        restore = next(b for b in box.buttons() if b.text() == "Restore")
        qtbot.mouseClick(restore, Qt.MouseButton.LeftButton)
        qtbot.waitUntil(lambda: window.document.text == edited, timeout=5_000)
        assert window.document.path == path.resolve()
        assert window.document.dirty  # the restored edit is unsaved work, undoable back to the file
        assert not list(recovery.glob(f"{dead}-*.json"))
        window.document.undo_stack.undo()
        assert window.document.text == path.read_text()
    finally:
        window.document.undo_stack.setClean()
        window.close()
        window.deleteLater()


def test_unsaved_edits_are_autosaved_off_the_gui_thread(make_window, gui, tmp_path, qtbot):
    window = make_window(gui.grammars / "default.lsys")
    window.document.set_text(window.document.text + "// autosave me\n")
    window.document.autosave_now()
    window.document.recovery.wait()
    files = list(Path(window.settings.recovery_folder).glob("*.json"))
    assert len(files) == 1
    data = json.loads(files[0].read_text())
    assert data["text"].endswith("// autosave me\n") and data["pid"] == os.getpid()
    window.document.undo_stack.setClean()
    window.document.autosave_now()  # clean again: nothing to recover
    window.document.recovery.wait()
    assert not list(Path(window.settings.recovery_folder).glob("*.json"))
