"""What a new user met first, under Xvfb (1600x1000): a long note text never resizes the window, the
evolution window and the user guide are in the menus, a missing MIDI system is said once (and the window
still works), the 3D view explains an empty step and frames the form, the title names the product once."""

from __future__ import annotations

import ctypes
import ctypes.util

import numpy as np
from PySide6.QtCore import QObject, QPointF, QUrl, Slot
from PySide6.QtGui import QDesktopServices
from PySide6.QtWidgets import QMenu

from lsys_studio.music.events import Note


def _menu_action(window, menu_title: str, text: str):
    menu = next(m for m in window.menuBar().findChildren(QMenu) if m.title().replace("&", "") == menu_title)
    return next(a for a in menu.actions() if a.text().replace("&", "") == text)


def _layout(window) -> dict:
    """Window width and every dock's geometry."""
    return {"window": window.width(), **{name: dock.geometry() for name, dock in window.docks.items()}}


def test_a_note_with_a_very_long_source_changes_no_panel_or_window_size(make_window, gui, qtbot, tmp_path):
    # a production as long as a line of a real plant's (turtle programs no longer play their F as notes)
    long_line = tmp_path / "long_line.lsys"
    long_line.write_text("set steps = 1;\naxiom: C;\nC -> " + " ".join(["C4 E4 G4 C5 G4 E4"] * 12) + ";\n")
    window = make_window(long_line)
    qtbot.waitUntil(lambda: window.pianoroll is not None, timeout=5_000)
    qtbot.wait(300)
    before = _layout(window)
    info_height = window.pianoroll.info.height()
    notes = [e for e in window.bridge.performance.events if isinstance(e, Note)]
    note = max(notes, key=lambda n: len(n.source or ""))
    assert len(note.source) > 200  # the whole production is its maker
    clicked = gui.click_note(window.pianoroll, note.start_beats, note.pitch)
    qtbot.wait(300)
    info = window.pianoroll.info
    assert _layout(window) == before
    assert info.height() == info_height
    assert f"made by: {clicked.source}" in info.text() and info.toolTip() == info.text()
    shown = info.shown_text()  # cut in the middle: the note (start) and its line and step (end) stay
    assert "…" in shown and len(shown) < len(info.text()) and shown.endswith(info.text()[-12:])
    assert window.frameGeometry().right() < window.screen().geometry().width()


def test_note_info_names_the_player_only_when_it_tells_something(make_window, gui, qtbot):
    window = make_window(gui.grammars / "default.lsys")  # one player, the default one, named "player"
    qtbot.waitUntil(lambda: window.pianoroll is not None, timeout=5_000)
    window.pianoroll.select(window.bridge.performance.notes()[0])
    assert "player" not in window.pianoroll.info.text().split("made by")[0]
    window.open_file(gui.data / "tour.lsys")  # two players: lead and low
    qtbot.waitUntil(lambda: tuple(window.pianoroll.performance.player_names()) == ("lead", "low"), timeout=20_000)
    lead = next(n for n in window.pianoroll.performance.notes() if n.player == "lead")
    window.pianoroll.select(lead)
    assert " · player: lead · ch 1 · " in window.pianoroll.info.text()


def test_tools_evolve_opens_the_evolution_window_on_the_current_program(make_window, gui, qtbot):
    from ui.evolution import EvolutionWindow

    window = make_window(gui.grammars / "eq_11_2_melody.lsys")
    _menu_action(window, "Tools", "Evolve…").trigger()
    evolution = window.evolution
    assert isinstance(evolution, EvolutionWindow)
    qtbot.waitExposed(evolution)
    assert evolution.germinal is window.document.model
    assert evolution.actions_["breed"].isEnabled()
    assert "eq_11_2_melody.lsys" in evolution.windowTitle()
    evolution.close()


class _UrlCatcher(QObject):
    def __init__(self) -> None:
        super().__init__()
        self.urls: list[QUrl] = []

    @Slot(QUrl)
    def show(self, url: QUrl) -> None:
        self.urls.append(url)


def test_help_user_guide_opens_docs_user_guide(make_window, gui):
    from ui.main_window import USER_GUIDE

    window = make_window(gui.grammars / "default.lsys")
    catcher = _UrlCatcher()
    QDesktopServices.setUrlHandler("file", catcher, "show")
    try:
        _menu_action(window, "Help", "User guide").trigger()
    finally:
        QDesktopServices.unsetUrlHandler("file")
    assert [u.toLocalFile() for u in catcher.urls] == [str(USER_GUIDE)]
    assert USER_GUIDE.read_text().startswith("#")
    assert [a.text() for a in _menu_action(window, "Help", "User guide").parent().actions()][-1].startswith("About")


def _x_window_name(win_id: int) -> str:
    """The title the X window manager shows (_NET_WM_NAME, UTF-8), read from the X server."""
    x11 = ctypes.CDLL(ctypes.util.find_library("X11"))
    x11.XOpenDisplay.restype = ctypes.c_void_p
    x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
    x11.XInternAtom.restype = ctypes.c_ulong
    x11.XInternAtom.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int]
    x11.XGetWindowProperty.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_long,
                                       ctypes.c_long, ctypes.c_int, ctypes.c_ulong,
                                       ctypes.POINTER(ctypes.c_ulong), ctypes.POINTER(ctypes.c_int),
                                       ctypes.POINTER(ctypes.c_ulong), ctypes.POINTER(ctypes.c_ulong),
                                       ctypes.POINTER(ctypes.c_void_p)]
    x11.XFree.argtypes = [ctypes.c_void_p]
    x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
    display = x11.XOpenDisplay(None)
    assert display, "cannot open the X display"
    try:
        prop, utf8 = x11.XInternAtom(display, b"_NET_WM_NAME", 0), x11.XInternAtom(display, b"UTF8_STRING", 0)
        kind, fmt, count, after = ctypes.c_ulong(), ctypes.c_int(), ctypes.c_ulong(), ctypes.c_ulong()
        data = ctypes.c_void_p()
        status = x11.XGetWindowProperty(display, win_id, prop, 0, 4096, 0, utf8, ctypes.byref(kind),
                                        ctypes.byref(fmt), ctypes.byref(count), ctypes.byref(after),
                                        ctypes.byref(data))
        assert status == 0 and data.value, "the window has no _NET_WM_NAME"
        text = ctypes.string_at(data.value, count.value).decode()
        x11.XFree(data)
        return text
    finally:
        x11.XCloseDisplay(display)


def test_the_title_names_the_file_and_the_product_once(make_window, gui, qtbot, tmp_path):
    path = tmp_path / "trio.lsys"
    path.write_text((gui.grammars / "trio_players_11_6_2.lsys").read_text())
    window = make_window(path)
    assert window.windowTitle() == "trio.lsys[*] — LSys Studio"
    qtbot.waitUntil(lambda: _x_window_name(int(window.winId())) == "trio.lsys — LSys Studio", timeout=3_000)
    window.editor.setPlainText(window.document.text + "\n")
    qtbot.waitUntil(lambda: _x_window_name(int(window.winId())) == "trio.lsys* — LSys Studio", timeout=3_000)


def test_without_a_midi_system_one_warning_says_what_to_do_and_the_window_works(make_window, gui, qtbot,
                                                                               monkeypatch, tmp_path):
    monkeypatch.setenv("JACK_DEFAULT_SERVER", "lsys-no-such-server")
    monkeypatch.setenv("JACK_NO_START_SERVER", "1")
    monkeypatch.delenv("LSYS_MIDI_API", raising=False)
    window = make_window(gui.grammars / "default.lsys")
    qtbot.waitUntil(lambda: window.bridge.midi_problem is not None, timeout=10_000)
    gui.wait_settled(window)

    def engine_rows():
        return [r for r in window.messages.rows() if r[0] in ("warning", "error")]

    rows = engine_rows()
    assert len(rows) == 1 and rows[0][0] == "warning", rows
    text = rows[0][2]
    assert "no MIDI output" in text and "JACK" in text and "LSYS_MIDI_API=alsa" in text and "refresh" in text
    conductor = window.conductor
    box = conductor.output_box  # the built-in synth is still offered; the chosen MIDI output is missing
    assert [box.itemText(i) for i in range(box.count())] == ["Built-in synth", "no MIDI output"]
    assert box.currentText() == "no MIDI output"
    assert window.bridge.midi_problem in conductor.output_box.toolTip()
    qtbot.mouseClick(conductor.refresh_button, __import__("PySide6.QtCore", fromlist=["Qt"]).Qt.MouseButton.LeftButton)
    gui.wait_settled(window)
    qtbot.wait(200)
    assert engine_rows() == rows  # looking again says nothing new

    window.editor.setPlainText(window.document.text.replace("C -> E;", "C -> E G;"))  # still edits and develops
    gui.wait_settled(window)
    assert 67 in {n.pitch for n in window.bridge.performance.notes()}
    out = tmp_path / "piece.mid"
    window.export("mid", out)
    qtbot.waitUntil(out.is_file, timeout=10_000)
    assert out.read_bytes()[:4] == b"MThd"


def test_the_sync_port_is_enabled_only_when_following_timecode_or_clock(make_window, gui):
    window = make_window(gui.grammars / "default.lsys")
    conductor = window.conductor
    for source, enabled in (("internal", False), ("mtc", True), ("clock", True), ("free", False)):
        conductor.sync_box.setCurrentIndex(conductor.sync_box.findData(source))
        assert conductor.sync_port_box.isEnabled() is enabled, source
    conductor.sync_box.setCurrentIndex(conductor.sync_box.findData("internal"))


def test_one_set_of_transport_buttons(make_window, gui):
    from PySide6.QtWidgets import QToolBar

    window = make_window(gui.grammars / "default.lsys")
    toolbar = window.findChild(QToolBar, "toolbar")
    transport = {window.actions_[k] for k in ("rewind", "play_pause", "stop", "step")}
    assert not transport & set(toolbar.actions())
    assert all(b.isVisible() for b in window.conductor.buttons.values())


def test_whole_note_chords_are_drawn_as_notes_not_lines(make_window, gui, qtbot):
    from ui.pianoroll import MIN_NOTE_PX

    window = make_window(gui.grammars / "trio_players_11_6_2.lsys")
    qtbot.waitUntil(lambda: window.pianoroll is not None, timeout=5_000)
    roll = window.pianoroll
    roll.notes_plot.setYRange(0, 127, padding=0)  # the whole keyboard: a semitone is ~2 px
    qtbot.wait(200)
    vb = roll.notes_plot.getViewBox()
    pad = next(rows for name, rows, _notes in roll._notes if name == "pad")
    pad = pad[np.argsort(pad[:, 0], kind="stable")]
    bars = next(b for b, rows in roll._bars if rows is next(r for n, r, _ in roll._notes if n == "pad"))
    top = vb.mapViewToScene(QPointF(0, 60 + roll.note_height / 2)).y()
    bottom = vb.mapViewToScene(QPointF(0, 60 - roll.note_height / 2)).y()
    assert bottom - top >= MIN_NOTE_PX - 0.01
    pitch = pad[0, 2]
    same = pad[pad[:, 2] == pitch]
    assert len(same) >= 2 and same[1, 0] == same[0, 1]  # one whole note straight after another
    x0, width = np.asarray(bars.opts["x0"]), np.asarray(bars.opts["width"])
    first = int(np.nonzero(x0 == same[0, 0])[0][0])
    gap_px = vb.mapViewToScene(QPointF(same[1, 0], 0)).x() - vb.mapViewToScene(QPointF(x0[first] + width[first], 0)).x()
    assert gap_px >= 1.0


def test_the_3d_view_explains_an_empty_step_and_frames_the_form_when_it_appears(make_window, gui, qtbot, tmp_path):
    # the plant with a note in its axiom: step 0 is heard (a beat of C) and draws nothing; the view shows the
    # step being heard, so at beat 0 it explains the empty step (the plant alone is heard from step 1 on)
    plant = tmp_path / "plant.lsys"
    plant.write_text((gui.grammars / "turtle_plant_3d.lsys").read_text().replace("axiom: ", "axiom: C "))
    window = make_window(plant)
    view = window.view3d
    qtbot.waitUntil(lambda: view.track is not None and not view.track.empty, timeout=10_000)
    window.bridge.locate(0.0)
    qtbot.wait(200)
    assert not view.drawn()
    shot = view.grab().toImage()
    assert shot.pixelColor(2, 2).name() == "#fafafa"  # the light page with the explanation, not a black box
    assert any(shot.pixelColor(x, y).name() != "#fafafa" for x in range(0, shot.width(), 2)
               for y in range(0, shot.height(), 2))  # and the text

    window.bridge.locate(window.bridge.performance.end_beats - 1)
    qtbot.waitUntil(lambda: view.drawn() and view.image is not None and view.segment_count() > 100,
                    timeout=10_000)
    qtbot.wait(300)
    view.render_now()
    assert (view.image.width(), view.image.height()) == (view.width(), view.height())
    rgb = np.frombuffer(view.image.constBits(), np.uint8).reshape(view.image.height(), view.image.bytesPerLine())
    rgb = rgb[:, :3 * view.image.width()].reshape(view.image.height(), view.image.width(), 3)
    ys, xs = np.nonzero(np.abs(rgb.astype(int) - [0x10, 0x14, 0x18]).sum(axis=2) > 40)
    assert (ys.max() - ys.min()) > 0.6 * view.height() or (xs.max() - xs.min()) > 0.6 * view.width()
    centre = (xs.min() + xs.max()) / 2
    assert abs(centre - view.width() / 2) < 0.2 * view.width()  # framed in the middle, not in a corner
