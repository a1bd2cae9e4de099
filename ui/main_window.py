"""The main window: dockable panels around the piano roll, menus, toolbar, shortcuts, files, recovery.

Panels: Conductor (top), gene splicer and library (left), program editor and players (right), 3D view
and messages (bottom); the piano roll is the centre. Everything the composer does to the program is a
step on the document's undo stack; everything the engine does arrives through the EngineBridge.
"""

from __future__ import annotations

import time
from pathlib import Path

from PySide6.QtCore import QByteArray, Qt, QTimer, QUrl
from PySide6.QtGui import QAction, QDesktopServices, QKeySequence
from PySide6.QtWidgets import (
    QDockWidget,
    QFileDialog,
    QLabel,
    QMainWindow,
    QMessageBox,
    QStyle,
    QVBoxLayout,
    QWidget,
)

from lsys_studio.errors import SourceError
from lsys_studio.lang.tree_edit import LSystemAdapter, adapter_for

from .cell_tree import CellTree, LibraryPanel, ask_reprint, splitter_with_library
from .conductor_panel import ConductorPanel
from .document import PRODUCT, Document, RecoveredEdit, model_text
from .editor import LiveChecker, SourceEditor
from .engine_bridge import EngineBridge
from .live_strip import LiveStrip
from .messages import MessagesPanel
from .players_panel import PlayersPanel
from .responsive import GcPolicy
from .settings import Settings, evolved_folder
from .view3d import View3D

__all__ = ["MainWindow", "GRAMMARS", "FILE_FILTER", "USER_GUIDE"]

GRAMMARS = Path(__file__).resolve().parents[1] / "grammars"
USER_GUIDE = Path(__file__).resolve().parents[1] / "docs" / "user-guide.md"
FILE_FILTER = "LSys Studio programs (*.lsys *.cell);;L-systems (*.lsys);;Cell programs (*.cell);;All files (*)"
#: The status bar while a program is being developed (a big grid takes a minute on a slow machine).
DEVELOPING = "Developing the program…"
STARTER = "// A new composition: the D0L melody of thesis equation (11.2).\nset steps = 5;\naxiom: C;\nC -> E;\nE -> C G C;\nG -> ;\n"


class MainWindow(QMainWindow):
    """The application window; ``open_file``/``save``/``save_as`` and the panels are public for scripts
    and tests."""

    def __init__(self, settings: Settings | None = None, path: str | Path | None = None, *,
                 offer_recovery: bool = True, open_output: bool = True) -> None:
        super().__init__()
        self.settings = settings or Settings()
        self.document = Document(self.settings, self)
        self.gc_policy = GcPolicy(self)  # before any thread starts: the GIL's switch interval, the collector
        self.bridge = EngineBridge(self, interval_s=self.settings.interval_ms / 1000)
        self.checker = LiveChecker(self)
        self._developed: str | None = None
        self._syncing_editor = False
        self.recovery_box: QMessageBox | None = None
        self.evolution = None  # the evolution window, once opened
        self._geometry_empty: bool | None = None
        self.setDockOptions(QMainWindow.DockOption.AnimatedDocks | QMainWindow.DockOption.AllowNestedDocks
                            | QMainWindow.DockOption.AllowTabbedDocks)
        self._build_panels()
        self._build_actions()
        self._connect()
        self.resize(1560, 960)
        if not self.settings.geometry.isEmpty():
            self.restoreGeometry(self.settings.geometry)
        if not self.settings.window_state.isEmpty():
            self.restoreState(self.settings.window_state)
        self.library.load([GRAMMARS, Path(self.settings.user_library)] if self.settings.user_library else [GRAMMARS])
        self.bridge.set_sync(self.settings.sync_source, self.settings.sync_port or None)
        self.bridge.soundfont = self.settings.soundfont
        if open_output:
            self.bridge.set_output(self.settings.output_port)
        self.bridge.refresh_ports()
        if path is not None:
            self.open_file(path)
        else:
            self.document.new("lsys", STARTER)
        self._update_title()
        self.statusBar().showMessage("Ready")  # made now: a status bar appearing later re-lays out the window
        self.editor.setFocus()  # typing goes to the program from the start
        if offer_recovery:
            QTimer.singleShot(0, self.offer_recovery)

    # ---- panels
    def _dock(self, title: str, widget: QWidget, area: Qt.DockWidgetArea, name: str) -> QDockWidget:
        dock = QDockWidget(title, self)
        dock.setObjectName(name)
        dock.setWidget(widget)
        self.addDockWidget(area, dock)
        self.docks[name] = dock
        return dock

    def _build_panels(self) -> None:
        self.docks: dict[str, QDockWidget] = {}
        self.pianoroll = None  # built just after the window shows (pyqtgraph is the slowest part to load)
        self._pending_performance = None
        self._placeholder = QLabel("Loading the piano roll…")
        self._placeholder.setAlignment(Qt.AlignmentFlag.AlignCenter)
        central = QWidget()  # the piano roll goes inside later: the window's layout is not redone
        self._central_layout = QVBoxLayout(central)
        self._central_layout.setContentsMargins(0, 0, 0, 0)
        self._central_layout.addWidget(self._placeholder)
        self.setCentralWidget(central)
        QTimer.singleShot(30, self._build_pianoroll)  # after the window's first paint
        self.conductor = ConductorPanel(self.bridge, self.settings)
        self._dock("Conductor", self.conductor, Qt.DockWidgetArea.TopDockWidgetArea, "conductor")
        self.live_strip = LiveStrip()  # the program's live names, when it binds any (hidden otherwise)
        self._dock("Live controls", self.live_strip, Qt.DockWidgetArea.TopDockWidgetArea, "live")
        self.docks["live"].setVisible(False)  # shown by _live_bindings when the program binds a live name
        self.tree = CellTree()
        self.library = LibraryPanel()
        self._dock("Gene splicer", splitter_with_library(self.tree, self.library),
                   Qt.DockWidgetArea.LeftDockWidgetArea, "splicer")
        self.editor = SourceEditor(self.document.kind)
        editor_dock = self._dock("Program", self.editor, Qt.DockWidgetArea.RightDockWidgetArea, "editor")
        self.players = PlayersPanel()
        players_dock = self._dock("Players", self.players, Qt.DockWidgetArea.RightDockWidgetArea, "players")
        self.splitDockWidget(editor_dock, players_dock, Qt.Orientation.Vertical)
        self.view3d = View3D()
        view_dock = self._dock("3D view", self.view3d, Qt.DockWidgetArea.BottomDockWidgetArea, "view3d")
        self.messages = MessagesPanel()
        messages_dock = self._dock("Messages", self.messages, Qt.DockWidgetArea.BottomDockWidgetArea, "messages")
        self.splitDockWidget(view_dock, messages_dock, Qt.Orientation.Horizontal)
        # the composer edits text most: the program gets the widest column, the players a short strip
        self.resizeDocks([self.docks["splicer"], editor_dock], [290, 580], Qt.Orientation.Horizontal)
        self._size_view3d(empty=True)

    def _size_view3d(self, empty: bool) -> None:
        """The 3D view gets room beside the messages only when the program draws something."""
        self.resizeDocks([self.docks["view3d"], self.docks["messages"]], [260, 1300] if empty else [640, 920],
                         Qt.Orientation.Horizontal)
        self.resizeDocks([self.docks["view3d"]], [170 if empty else 270], Qt.Orientation.Vertical)
        self.resizeDocks([self.docks["players"]], [112], Qt.Orientation.Vertical)  # header and three players

    def _geometry_ready(self, track) -> None:
        self.view3d.set_track(track)
        empty = track is None or track.empty
        if empty != self._geometry_empty:
            self._geometry_empty = empty
            self._size_view3d(empty)

    def _build_pianoroll(self) -> None:
        from .pianoroll import PianoRoll

        if self.pianoroll is not None:
            return
        self.pianoroll = PianoRoll()
        self.pianoroll.follow = self.actions_["follow"].isChecked()
        self.pianoroll.time_format = lambda beats: self.conductor.fmt.format(beats)  # the note info's time
        self.pianoroll.noteClicked.connect(self._note_clicked)
        self._central_layout.replaceWidget(self._placeholder, self.pianoroll)
        self._placeholder.deleteLater()
        if self._pending_performance is not None:
            self.pianoroll.set_performance(self._pending_performance)
        self.pianoroll.set_position(self.bridge.position_beats)

    def _performance_ready(self, performance) -> None:
        self._pending_performance = performance
        if self.pianoroll is not None:
            self.pianoroll.set_performance(performance)
        self.gc_policy.piece_ready()

    def _busy_changed(self, busy: bool) -> None:
        """The engine is idle again: the development said in the status bar is over (done or failed)."""
        if not busy and self.statusBar().currentMessage() == DEVELOPING:
            self.statusBar().showMessage("Ready")

    def _action(self, menu, text: str, slot, shortcut=None, icon=None, tip: str = "") -> QAction:
        action = QAction(text, self)
        if shortcut is not None:
            action.setShortcut(QKeySequence(shortcut))
        if icon is not None:
            action.setIcon(self.style().standardIcon(icon))
        if tip:
            action.setStatusTip(tip)
        action.triggered.connect(slot)
        if menu is not None:
            menu.addAction(action)
        self.addAction(action)
        return action

    def _build_actions(self) -> None:
        S, K = QStyle.StandardPixmap, QKeySequence.StandardKey
        bar = self.menuBar()
        self.actions_: dict[str, QAction] = {}
        a = self.actions_
        m = bar.addMenu("&File")
        a["new"] = self._action(m, "&New L-system", lambda: self.new_document("lsys"), K.New, S.SP_FileIcon)
        a["new_cell"] = self._action(m, "New &cell program", lambda: self.new_document("cell"))
        a["open"] = self._action(m, "&Open…", self.open_dialog, K.Open, S.SP_DialogOpenButton)
        self.recent_menu = m.addMenu("Open &recent")
        m.addSeparator()
        a["save"] = self._action(m, "&Save", self.save, K.Save, S.SP_DialogSaveButton)
        a["save_as"] = self._action(m, "Save &as…", self.save_as_dialog, K.SaveAs)
        m.addSeparator()
        for kind, label in (("mid", "MIDI file"), ("musicxml", "MusicXML"), ("wav", "WAV audio")):
            a[f"export_{kind}"] = self._action(m, f"Export {label}…", lambda _c=False, k=kind: self.export_dialog(k))
        a["export_frames"] = self._action(m, "Export 3D view &frames…", self.export_frames_dialog)
        a["save_take"] = self._action(m, "Save the live &take…", self.save_take_dialog)
        m.addSeparator()
        a["quit"] = self._action(m, "&Quit", self.close, K.Quit)

        m = bar.addMenu("&Edit")
        undo = self.document.undo_stack.createUndoAction(self, "&Undo")
        undo.setShortcut(QKeySequence(K.Undo))
        undo.setIcon(self.style().standardIcon(S.SP_ArrowBack))
        redo = self.document.undo_stack.createRedoAction(self, "&Redo")
        redo.setShortcuts([QKeySequence(K.Redo), QKeySequence("Ctrl+Y")])
        redo.setIcon(self.style().standardIcon(S.SP_ArrowForward))
        for action in (undo, redo):
            m.addAction(action)
            self.addAction(action)
        a["undo"], a["redo"] = undo, redo
        m.addSeparator()
        a["remove"] = self._action(m, "Remove branch", self.tree.remove_selected, "Ctrl+Del")
        a["duplicate"] = self._action(m, "Duplicate branch", self.tree.duplicate_selected, "Ctrl+D")
        a["replace"] = self._action(m, "Replace branch…", lambda: self.tree.open_fragment_editor("replace"), "Ctrl+R")
        a["insert"] = self._action(m, "Insert…", lambda: self.tree.open_fragment_editor("insert"), "Ctrl+I")

        m = bar.addMenu("&Transport")
        a["play_pause"] = self._action(m, "Play / pause", self.bridge.toggle, Qt.Key.Key_Space, S.SP_MediaPlay)
        a["play_pause"].setShortcutContext(Qt.ShortcutContext.WindowShortcut)
        a["stop"] = self._action(m, "Stop", self.bridge.stop, "Ctrl+.", S.SP_MediaStop)
        a["rewind"] = self._action(m, "Rewind", self.bridge.rewind, Qt.Key.Key_Home, S.SP_MediaSkipBackward)
        a["step"] = self._action(m, "Step one beat", self.bridge.step, "Ctrl+Right", S.SP_MediaSeekForward)
        a["loop"] = self._action(m, "Loop", lambda: self.conductor.loop_button.toggle(), "Ctrl+L",
                                 tip="Loop (cycle) the range dragged on the time bar")
        a["metronome"] = self._action(m, "Metronome", lambda: self.conductor.metronome_button.toggle(), "Ctrl+K",
                                      tip="A click on every beat while playing")
        a["fit"] = self._action(m, "Zoom to fit", self._zoom_to_fit, "Ctrl+0",
                                tip="Show the whole piece in the piano roll (wheel: time; Shift+wheel: pitch)")
        a["follow"] = self._action(m, "Follow the playhead", self._toggle_follow)
        a["follow"].setCheckable(True)
        a["follow"].setChecked(True)

        m = bar.addMenu("&View")
        for dock in self.docks.values():
            m.addAction(dock.toggleViewAction())
        m = bar.addMenu("T&ools")
        a["evolve"] = self._action(m, "&Evolve…", self.open_evolution,
                                   tip="Breed variations of this program and choose among them (evolution window)")
        a["soundfont"] = self._action(m, "&Soundfont…", self.soundfont_dialog,
                                      tip="The SoundFont the built-in synth plays (cancel: the first one found)")
        m = bar.addMenu("&Help")
        a["user_guide"] = self._action(m, "&User guide", self.open_user_guide, K.HelpContents)
        a["about"] = self._action(m, "About LSys Studio", self._about)

        tools = self.addToolBar("Main")  # the transport buttons are the Conductor's (one set)
        tools.setObjectName("toolbar")
        for key in ("new", "open", "save", "undo", "redo"):
            tools.addAction(a[key])
        self._fill_recent()

    def _connect(self) -> None:
        doc, bridge = self.document, self.bridge
        self.editor.textChanged.connect(self._editor_changed)
        doc.textChanged.connect(self._text_changed)
        doc.modelChanged.connect(self.tree.set_model)
        doc.modelChecked.connect(self._develop)
        doc.diagnosticsChanged.connect(self._diagnostics_changed)
        doc.dirtyChanged.connect(lambda dirty: self.setWindowModified(dirty))
        doc.pathChanged.connect(lambda _p: self._update_title())
        self.checker.checked.connect(doc.set_parsed)
        bridge.performanceReady.connect(self._performance_ready)
        bridge.busyChanged.connect(self._busy_changed)
        bridge.playersChanged.connect(self._players_changed)
        bridge.liveBindings.connect(self._live_bindings)
        bridge.liveMoved.connect(self.live_strip.show_values)
        self.live_strip.moved.connect(bridge.set_live)
        bridge.geometryReady.connect(self._geometry_ready)
        bridge.positionChanged.connect(self._position_changed)
        bridge.message.connect(lambda sev, text, d: self.messages.add(sev, text, d))
        bridge.stateChanged.connect(self._state_changed)
        self.tree.edited.connect(doc.apply_model)
        self.tree.nodeActivated.connect(self.show_node_text)
        self.tree.failed.connect(self._tree_failed)
        self.tree.reprinted.connect(lambda text: self.messages.add("warning", text))
        self.library.spliceRequested.connect(lambda text: self.tree.insert_text(text))
        self.players.voicingChanged.connect(self._voicing_changed)
        self.players.flagsChanged.connect(self._flags_changed)
        self.players.mixChanged.connect(bridge.set_mix)
        self.messages.locate.connect(self._locate_in_editor)

    # Garbage collection and the GIL's switch interval: ui/responsive.py (a full collection stops every
    # thread for 100-330 ms over a played grid, so the studio runs one only when a piece is ready).

    # ---- document <-> editor <-> engine
    def _editor_changed(self) -> None:
        if not self._syncing_editor:
            self.document.set_text(self.editor.toPlainText())

    def _text_changed(self, text: str) -> None:
        self._syncing_editor = True
        try:
            self.editor.set_kind(self.document.kind)
            self.editor.set_text_keep_cursor(text)
        finally:
            self._syncing_editor = False
        doc = self.document
        self.checker.request(doc.generation, text, doc.kind, str(doc.path or doc.display_name),
                             doc.path.parent if doc.path else None)

    def _develop(self, model) -> None:
        """A text parsed: develop it (unless it is the program already playing)."""
        try:
            text = model_text(model)
        except (ValueError, TypeError):
            text = None
        if text is None or text != self._developed:
            self._developed = text
            self.bridge.set_model(model)
            self.statusBar().showMessage(DEVELOPING)  # a big program takes a while: say the window is not idle

    def _diagnostics_changed(self, diagnostics: list) -> None:
        self.editor.set_diagnostics(diagnostics)
        self.messages.set_diagnostics(diagnostics)

    def _position_changed(self, beats: float, _seconds: float) -> None:
        if self.pianoroll is not None:
            self.pianoroll.set_position(beats)
        if self.view3d.isVisible():
            self.view3d.set_position(beats)

    def _state_changed(self, state: str) -> None:
        playing = state in ("playing", "locked", "freewheeling")
        icon = QStyle.StandardPixmap.SP_MediaPause if playing else QStyle.StandardPixmap.SP_MediaPlay
        self.actions_["play_pause"].setIcon(self.style().standardIcon(icon))
        silent = " — no output, nothing is heard" if playing and self.bridge.output is None else ""
        self.statusBar().showMessage(f"{state} — {self.conductor.time_label.text()}{silent}", 3000)

    def soundfont_dialog(self) -> None:
        """Settings > Soundfont: choose the built-in synth's .sf2/.sf3 (cancel keeps the standard places)."""
        from PySide6.QtWidgets import QFileDialog

        path, _ = QFileDialog.getOpenFileName(self, "Soundfont for the built-in synth",
                                              self.settings.soundfont or "/usr/share/sounds/sf2",
                                              "SoundFonts (*.sf2 *.sf3);;All files (*)")
        self.set_soundfont(path)

    def set_soundfont(self, path: str) -> None:
        self.settings.soundfont = path
        self.bridge.set_soundfont(path)

    def _zoom_to_fit(self) -> None:
        if self.pianoroll is not None:
            self.pianoroll.zoom_to_fit()

    def _toggle_follow(self, checked: bool) -> None:
        if self.pianoroll is not None:
            self.pianoroll.follow = checked

    def show_node_text(self, node) -> None:
        """Double-click in the tree: put the editor on that cell's text."""
        self.docks["editor"].show()
        self.docks["editor"].raise_()
        self._show_line(node)
        self.editor.setFocus()

    def _show_line(self, node) -> None:
        """Put the editor's cursor on the first line of ``node``'s text."""
        if node is not None and node.line > 0:
            self.editor.go_to(node.line, max(node.column, 1), len(node.label.splitlines()[0]) if node.label else 0)

    def _note_clicked(self, note) -> None:
        """A note clicked in the piano roll: select the cell or production that made it, and show its line."""
        if self.tree.select_source(note.source):
            self._show_line(self.tree.selected_node())

    def _locate_in_editor(self, line: int, column: int, length: int) -> None:
        self.editor.go_to(line, column, length)
        self.editor.setFocus()

    def _tree_failed(self, message: str, error) -> None:
        self.messages.add("error", message)
        if isinstance(error, SourceError):
            for d in error.diagnostics:
                self.messages.add(d.severity, d.message, d)

    def _players_changed(self, players: list) -> None:
        """The developed piece's players, with the mute and solo its program stores (``player ..., mute 1``)."""
        self.players.set_players(players)
        model = self.document.model
        self.players.set_flags({s.name: (s.mute, s.solo) for s in getattr(model, "players", ())})

    def _flags_changed(self, player: str, mute: bool, solo: bool) -> None:
        """Mute or solo toggled in the Players panel: only that option of the player's statement is spliced
        into the text (an undoable edit), so the program reopens as it was left and renders as it is heard."""
        model = self.document.model
        if model is None:
            return
        spec = next((s for s in model.players if s.name == player), None)
        values = {k: v for k, v, old in (("mute", mute, spec.mute if spec else False),
                                         ("solo", solo, spec.solo if spec else False)) if v != old}
        if not values:
            return
        label = f"{'Solo' if 'solo' in values else 'Mute'} {player}"
        try:
            edit = adapter_for(model).voice(model, player, values)
        except SourceError as exc:
            self._tree_failed(f"{label}: the result is not a valid program", exc)
            return
        if not edit.reprinted:
            self.document.apply_model(edit.model, label, edit.text)
            return
        self.messages.add("info", f"{label}: the player's statement is written by a macro, so the setting is "
                                  "heard but not saved (write the option in the statement to keep it)")

    def _voicing_changed(self, player: str, channel: int, program: int) -> None:
        """A Players-panel change: only the values in that player's statement change (lang's splice);
        a statement a macro wrote is re-printed only if the composer says so."""
        from lsys_studio.lang.lsystem_model import LSystem

        model = self.document.model
        if not isinstance(model, LSystem):
            self.messages.add("info", "Channel and program of a cell program's players are set in its geom lists")
            return
        spec = next((s for s in model.players if s.name == player), None)
        shown = next((p for p in self.players.players if p.name == player), None)  # as played now
        if (spec is None and model.players) or shown is None:
            return
        values = {}
        if shown.channel != channel:
            values["channel"] = channel
        if shown.program != program:
            values["program"] = program
        if not values:
            return
        try:
            edit = LSystemAdapter().voice(model, player, values)
        except SourceError as exc:
            self._tree_failed(f"Voice {player}: the result is not a valid program", exc)
            return
        label = f"Voice {player}"
        if not edit.reprinted:
            self.document.apply_model(edit.model, label, edit.text)
            return

        def yes() -> None:
            self.messages.add("warning", f"{label}: the program was re-printed: comments were lost and "
                                         "macros expanded")
            self.document.apply_model(edit.model, label, edit.text)
        self.reprint_box = ask_reprint(self, label, yes)
        self.reprint_box.buttonClicked.connect(
            lambda b: None if self.reprint_box.standardButton(b) == QMessageBox.StandardButton.Yes
            else self.players.set_players(self.players.players))

    # ---- files
    def new_document(self, kind: str) -> None:
        if not self._may_discard():
            return
        self.document.close()
        self.document.new(kind, STARTER if kind == "lsys" else "")
        self._new_piece()
        self._update_title()

    def _new_piece(self) -> None:
        """Another program in the window: the transport at the start, no range, no note info, no marks of
        the old text (the live check marks the new one)."""
        self._developed = None
        self.bridge.new_piece()
        self.conductor.clear_range()
        if self.pianoroll is not None:
            self.pianoroll.select(None)
        self.editor.set_diagnostics([])
        self.messages.set_diagnostics([])

    def open_file(self, path: str | Path) -> bool:
        try:
            self.document.open(path)
        except (OSError, UnicodeDecodeError) as exc:
            self.messages.add("error", f"cannot open {path}: {exc}")
            return False
        self._new_piece()
        self._fill_recent()
        self._update_title()
        return True

    def open_dialog(self) -> None:
        if not self._may_discard():
            return
        name, _ = QFileDialog.getOpenFileName(self, "Open program", self.settings.last_folder or str(GRAMMARS),
                                              FILE_FILTER)
        if name:
            self.open_file(name)

    def save(self) -> bool:
        if self.document.path is None:
            return self.save_as_dialog()
        return self._save_to(self.document.path)

    def save_as_dialog(self) -> bool:
        suggested = str(self.document.path or Path(self.settings.last_folder or ".") / self.document.display_name)
        name, _ = QFileDialog.getSaveFileName(self, "Save program", suggested, FILE_FILTER)
        return bool(name) and self._save_to(Path(name))

    def _save_to(self, path: Path) -> bool:
        try:
            self.document.save_as(path)
        except OSError as exc:
            self.messages.add("error", f"cannot save {path}: {exc}")
            return False
        self.statusBar().showMessage(f"saved {path}", 4000)
        self._fill_recent()
        self._update_title()
        return True

    def export_dialog(self, kind: str) -> None:
        stem = Path(self.document.display_name).stem
        name, _ = QFileDialog.getSaveFileName(self, f"Export {kind}", f"{stem}.{kind}", f"*.{kind}")
        if name:
            self.export(kind, name)

    def export_frames_dialog(self) -> None:
        folder = QFileDialog.getExistingDirectory(self, "Export 3D view frames into a folder")
        if folder:
            self.export_frames(folder)

    def export_frames(self, folder: str, fps: float = 24.0, size: tuple[int, int] = (640, 480)):
        """The 3D view over the piece as PNG frames and an .mp4 in ``folder`` (lsys-studio frames, in a
        child process); the result is reported in the messages."""
        from .frames_export import FramesExport

        job = FramesExport(self, self.document.text, self.document.kind, folder, fps, size)
        job.finished.connect(lambda ok, message: self.messages.add("info" if ok else "error", message))
        job.start()
        self._frames_job = job
        return job

    def _live_bindings(self, bindings: list) -> None:
        self.live_strip.set_bindings(bindings, self.bridge.live_values)
        self.docks["live"].setVisible(bool(bindings))

    def save_take_dialog(self) -> None:
        stem = Path(self.document.display_name).stem
        name, _ = QFileDialog.getSaveFileName(self, "Save the live take", f"{stem}.take.json", "*.json")
        if name:
            self.bridge.save_take(name)

    def export(self, kind: str, path: str | Path) -> None:
        """Write the current piece (the same performance the piano roll shows) off the GUI thread; never
        over the program's own file."""
        self.bridge.export(kind, path, inputs=[self.document.path])

    def _fill_recent(self) -> None:
        self.recent_menu.clear()
        for name in self.settings.recent_files:
            action = self.recent_menu.addAction(name)
            action.triggered.connect(lambda _c=False, n=name: self._may_discard() and self.open_file(n))
        self.recent_menu.setEnabled(bool(self.settings.recent_files))

    def _update_title(self) -> None:
        self.setWindowFilePath(str(self.document.path or ""))
        self.setWindowTitle(self.document.title)
        self.setWindowModified(self.document.dirty)

    def _may_discard(self) -> bool:
        if not self.document.dirty:
            return True
        answer = QMessageBox.question(self, PRODUCT, f"Save the changes to {self.document.display_name}?",
                                      QMessageBox.StandardButton.Save | QMessageBox.StandardButton.Discard
                                      | QMessageBox.StandardButton.Cancel)
        if answer == QMessageBox.StandardButton.Save:
            return self.save()
        return answer == QMessageBox.StandardButton.Discard

    # ---- crash recovery
    def offer_recovery(self) -> QMessageBox | None:
        """If a previous run died with unsaved work, ask (without blocking) whether to take it back."""
        pending = self.document.recovery.pending()
        if not pending:
            return None
        edit = pending[0]
        box = QMessageBox(QMessageBox.Icon.Question, f"{PRODUCT} — recover unsaved work",
                          f"{PRODUCT} was closed before {edit.name} was saved "
                          f"(last autosave {time.strftime('%H:%M:%S', time.localtime(edit.saved_at))}).\n"
                          "Restore the unsaved edit?", parent=self)
        restore = box.addButton("Restore", QMessageBox.ButtonRole.AcceptRole)
        box.addButton("Discard", QMessageBox.ButtonRole.DestructiveRole)
        box.setDefaultButton(restore)
        box.setObjectName("recovery")
        box.finished.connect(lambda _r: self._recovery_answered(box, restore, edit))
        self.recovery_box = box
        box.open()
        return box

    def _recovery_answered(self, box: QMessageBox, restore, edit: RecoveredEdit) -> None:
        if box.clickedButton() is restore:
            self.document.restore(edit)
            self._update_title()
            self.messages.add("info", f"restored the unsaved edit of {edit.name}")
        else:
            self.document.recovery.discard(edit)
        self.recovery_box = None
        QTimer.singleShot(0, self.offer_recovery)  # there may be more

    # ---- closing
    def closeEvent(self, event) -> None:  # noqa: N802 - Qt's name
        if not self._may_discard():
            event.ignore()
            return
        self.settings.geometry = QByteArray(self.saveGeometry())
        self.settings.window_state = QByteArray(self.saveState())
        self.settings.sync()
        self.document.close()
        self.checker.shutdown()
        self.bridge.close()
        self.view3d.release()
        if self.evolution is not None:
            self.evolution.close()
        self.gc_policy.close()
        event.accept()

    # ---- tools and help
    def open_evolution(self):
        """The evolution window, with the current program (as checked, saved or not) as the germinal parent."""
        from .evolution import EvolutionWindow

        model = self.document.model
        if model is None:
            self.messages.add("warning", "Evolve: the program has errors; fix them first (see the messages)")
            return None
        if self.evolution is not None:
            self.evolution.close()
        path = self.document.path  # children go to Documents/LSys Studio/evolved/<program> (ui.settings)
        self.evolution = EvolutionWindow(model, output_port=self.settings.output_port,
                                         save_folder=evolved_folder(path))
        self.evolution.setWindowTitle(f"{self.document.display_name} — evolution")
        self.evolution.show()
        return self.evolution

    def open_user_guide(self) -> bool:
        """Open docs/user-guide.md in the desktop's viewer for it."""
        if not USER_GUIDE.is_file():
            self.messages.add("warning", f"the user guide is not installed here ({USER_GUIDE} is missing)")
            return False
        if not QDesktopServices.openUrl(QUrl.fromLocalFile(str(USER_GUIDE))):
            self.messages.add("warning", f"no program to show {USER_GUIDE} with; open it in a browser or text editor")
            return False
        return True

    def _about(self) -> None:
        QMessageBox.about(self, PRODUCT, f"{PRODUCT}: grow music and form from L-systems and developmental cell "
                          "programs, after Jon McCormack's thesis (2003).")
