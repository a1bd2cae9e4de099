"""Issue 17 (b): opening a program resets the transport (stopped at the start, no range), the note info and
the error marks of the old text; the line numbers' error marks follow the live check (undo that fixes an
error takes its red mark away at once)."""

from __future__ import annotations


def test_open_resets_the_transport_the_note_info_and_the_marks(make_window, gui, qtbot, tmp_path):
    long_piece = gui.example_piece()
    window = make_window(long_piece)
    bridge, roll = window.bridge, window.pianoroll
    end = bridge.performance.end_beats
    bridge.set_range(4.0, end - 4)
    window.conductor.time_bar.start_beats, window.conductor.time_bar.end_beats = 4.0, end - 4
    bridge.locate(end - 8)
    qtbot.waitUntil(lambda: window.conductor.time_label.text() != window.conductor.fmt.format(0.0), timeout=5_000)
    note = next(n for n in bridge.performance.notes() if n.start_beats > 4)
    roll.select(note)
    assert "made by" in roll.info.text()
    bad = tmp_path / "bad.lsys"
    bad.write_text("axiom: C D E;\nC -> D(;\n")
    window.document.set_text(bad.read_text())
    qtbot.waitUntil(lambda: bool(window.editor.painted_marks), timeout=5_000)

    short = tmp_path / "short.lsys"
    short.write_text((gui.grammars / "trio_players_11_6_2.lsys").read_text())
    window.document.undo_stack.setClean()
    assert window.open_file(short)
    gui.wait_developed(window)
    assert bridge.position_beats == 0.0 and bridge.range_beats == (0.0, None) and not bridge.rolling
    assert window.conductor.time_label.text() == window.conductor.fmt.format(0.0)
    assert window.conductor.end_edit.text() == "" and window.conductor.time_bar.end_beats is None
    assert window.conductor.status_label.text() == "STOPPED"
    assert roll.selected is None and "made by" not in roll.info.text()
    assert roll.visible_beats()[0] <= 1.0  # the roll shows the new piece's start, not the old playhead's place
    assert window.editor.diagnostics == []
    assert not [r for r in window.messages.rows() if r[0] == "error"]
    qtbot.waitUntil(lambda: window.editor.painted_marks == {}, timeout=5_000)


def test_open_while_playing_stops_at_the_start(make_window, gui, qtbot, tmp_path):
    window = make_window(gui.example_piece())
    window.bridge.play()
    qtbot.waitUntil(lambda: window.bridge.position_beats > 0.5, timeout=10_000)
    short = tmp_path / "short.lsys"
    short.write_text((gui.grammars / "trio_players_11_6_2.lsys").read_text())
    assert window.open_file(short)
    gui.wait_developed(window)
    qtbot.wait(300)  # what the old piece's Conductor still sends is ignored
    assert window.bridge.state == "stopped" and not window.bridge.rolling
    assert window.bridge.position_beats == 0.0


def test_a_red_mark_goes_when_undo_fixes_the_error(make_window, gui, qtbot, tmp_path):
    path = tmp_path / "melody.lsys"
    path.write_text((gui.grammars / "default.lsys").read_text())
    window = make_window(path)
    editor = window.editor
    row = editor.toPlainText().splitlines().index("C -> E;") + 1
    editor.go_to(row, 7, 0)
    editor.setFocus()
    qtbot.keyClicks(editor, "(")
    qtbot.waitUntil(lambda: editor.painted_marks.get(row) == "#d32f2f", timeout=5_000)
    editor.go_to(1, 1, 0)  # the cursor elsewhere: its blinking repaints only its own line
    qtbot.wait(100)
    window.document.undo_stack.undo()
    gui.wait_settled(window)
    assert editor.diagnostics == []
    qtbot.waitUntil(lambda: row not in editor.painted_marks, timeout=2_000)  # repainted, not stale red
    assert editor.marked_spans() == []
