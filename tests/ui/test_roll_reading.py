"""Issue 17 (c), in part: the piano roll's wheel zooms time only (Shift: pitch only; Ctrl: both), Zoom to
fit shows the whole piece, the clicked note is outlined, and the note info gives its time in the Conductor's
current format. Screenshots at three zoom levels are written for a person to look at."""

from __future__ import annotations

import os

from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtGui import QWheelEvent
from PySide6.QtWidgets import QApplication


def _wheel(roll, modifiers, steps: int = 2) -> None:
    vb = roll.notes_plot.getViewBox()
    centre = roll.view.mapFromScene(vb.sceneBoundingRect().center())
    for _ in range(steps):
        event = QWheelEvent(QPointF(centre), QPointF(roll.view.viewport().mapToGlobal(centre)), QPoint(),
                            QPoint(0, 120), Qt.MouseButton.NoButton, modifiers, Qt.ScrollPhase.NoScrollPhase, False)
        QApplication.sendEvent(roll.view.viewport(), event)
    QApplication.processEvents()


def _width(r):
    return r[1] - r[0]


def test_wheel_zooms_time_or_pitch_and_fit_shows_all(make_window, gui, qtbot, tmp_path):
    window = make_window(gui.example_piece())
    roll = window.pianoroll
    roll.follow = False
    window.resize(1400, 900)
    qtbot.wait(200)
    shots = os.environ.get("LSYS_ROLL_SHOTS", str(tmp_path))
    window.actions_["fit"].trigger()
    qtbot.wait(100)
    beats, pitches = roll.visible_beats(), roll.visible_pitches()
    end = window.bridge.performance.end_beats
    assert beats[0] <= 0.5 and beats[1] >= end - 0.5
    notes = window.bridge.performance.notes()
    assert pitches[0] < min(n.pitch for n in notes) and pitches[1] > max(n.pitch for n in notes)
    roll.grab().save(os.path.join(shots, "roll_fit.png"))
    assert all(roll.section_texts) and len(roll.section_texts) == 3  # every band labelled, shortened if narrow

    _wheel(roll, Qt.KeyboardModifier.NoModifier, 4)  # plain wheel: time only
    assert _width(roll.visible_beats()) < 0.8 * _width(beats)
    assert roll.visible_pitches() == qtbot_approx(pitches)
    roll.grab().save(os.path.join(shots, "roll_time_zoom.png"))
    assert "development" in roll.section_texts  # labelled from where its band comes into view
    b2 = roll.visible_beats()
    _wheel(roll, Qt.KeyboardModifier.ShiftModifier, 3)  # Shift: pitch only
    assert _width(roll.visible_pitches()) < 0.8 * _width(pitches)
    assert roll.visible_beats() == qtbot_approx(b2)
    roll.grab().save(os.path.join(shots, "roll_pitch_zoom.png"))
    p3, b3 = roll.visible_pitches(), roll.visible_beats()
    _wheel(roll, Qt.KeyboardModifier.ControlModifier, 2)  # Ctrl: both
    assert _width(roll.visible_pitches()) < _width(p3) and _width(roll.visible_beats()) < _width(b3)


def qtbot_approx(pair):
    import pytest

    return pytest.approx(pair, abs=1e-6)


def test_the_clicked_note_is_outlined_and_its_time_follows_the_format(make_window, gui, qtbot):
    window = make_window(gui.example_piece())
    roll = window.pianoroll
    note = next(n for n in window.bridge.performance.notes() if n.start_beats >= 4)
    clicked = gui.click_note(roll, note.start_beats, note.pitch)
    assert roll._highlight is not None and roll._highlight.scene() is not None
    opts = roll._highlight.opts
    assert float(opts["x0"][0]) == clicked.start_beats and float(opts["width"][0]) == clicked.duration_beats
    assert window.conductor.fmt.format(clicked.start_beats) in roll.info.text()
    box = window.conductor.format_box
    box.setCurrentIndex(next(i for i in range(box.count()) if box.itemData(i) == "smpte"))
    clicked = gui.click_note(roll, note.start_beats, note.pitch)
    smpte = window.conductor.fmt.format(clicked.start_beats)
    assert smpte.count(":") == 3 and f"at {smpte}" in roll.info.text()
    roll.select(None)
    assert roll._highlight is None


def test_empty_controller_lanes_take_no_room_and_pitches_are_named_on_hover(make_window, gui, qtbot):
    window = make_window(gui.example_piece())  # the sonata: no controller changes at all
    roll = window.pianoroll
    window.resize(1400, 900)
    qtbot.wait(200)
    assert roll.shown_lanes == ["velocity"]  # a stem per note; no controller changes at all
    assert [t for t, lane in roll.lanes.items() if lane.isVisible()] == ["velocity"]
    stems = next(i for i in roll._items if i.getViewBox() is roll.lanes["velocity"].getViewBox())
    notes = window.bridge.performance.notes()
    assert list(stems.opts["height"]) == [n.velocity for n in notes]
    # the notes have the room: the one lane shown takes its share (a stretch of 1 to 5, axes apart), the empty ones none (was 45 % of it)
    notes_h, lane_h = roll.notes_plot.getViewBox().height(), roll.lanes["velocity"].getViewBox().height()
    assert notes_h > 3 * lane_h and notes_h > 0.5 * roll.view.height(), (notes_h, lane_h, roll.view.height())
    assert roll.lanes["velocity"].getAxis("bottom").isVisible()
    vb = roll.notes_plot.getViewBox()
    pos = roll.view.mapFromScene(vb.mapViewToScene(QPointF(sum(roll.visible_beats()) / 2, 69)))
    qtbot.mouseMove(roll.view.viewport(), pos)
    qtbot.waitUntil(lambda: roll.hover_text == "A4", timeout=2_000)
    path = gui.grammars / "trio_players_11_6_2.lsys"  # volume, pan and filter changes: those lanes shown
    assert window.open_file(path)
    gui.wait_developed(window)
    assert "volume" in roll.shown_lanes and "filter" in roll.shown_lanes and "pitch bend" not in roll.shown_lanes
    assert roll.lanes[roll.shown_lanes[-1]].getAxis("bottom").isVisible()


def test_follow_the_playhead_keeps_it_in_view_and_off_leaves_the_view(make_window, gui, qtbot):
    window = make_window(gui.example_piece())
    roll, bridge = window.pianoroll, window.bridge
    roll.notes_plot.setXRange(0, 16, padding=0)
    window.actions_["follow"].trigger()  # Transport > Follow the playhead: off
    assert not roll.follow
    bridge.locate(40.0)
    qtbot.waitUntil(lambda: roll.position_beats == 40.0, timeout=3_000)
    assert roll.visible_beats()[1] <= 16.5  # not following: the view stays where the composer put it
    window.actions_["follow"].trigger()  # on again
    assert roll.follow
    bridge.locate(50.0)
    qtbot.waitUntil(lambda: roll.position_beats == 50.0, timeout=3_000)
    x0, x1 = roll.visible_beats()
    assert x0 <= 50.0 <= x1 and abs((x1 - x0) - 16) < 0.01  # the same zoom, moved to the playhead
