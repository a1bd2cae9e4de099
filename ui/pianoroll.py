"""The piano roll: each player's notes in its own colour, section bands, a following playhead, and
controller lanes (volume, filter, pitch bend) plotted against time as the thesis's Figure 11-8 does.

Drawn with pyqtgraph (the wheel zooms time, Shift+wheel pitch, Ctrl+wheel both; pan by dragging; the lanes
share the time axis and take no room when empty). Clicking a
note shows what made it (its ``source``: the production or cell) and emits ``noteClicked``.
:func:`render_png` draws the same widget off screen for ``lsys-studio render --pianoroll out.png``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QSize, Qt, Signal
from PySide6.QtGui import QPainter
from PySide6.QtWidgets import (
    QGraphicsItem,
    QHBoxLayout,
    QLabel,
    QSizePolicy,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from lsys_studio.music.events import ControlChange, Note, Performance, PitchBend
from lsys_studio.music.meter import format_bbt
from lsys_studio.music.theory import midi_to_name

from .engine_bridge import section_spans
from .players_panel import PLAYER_COLORS, player_color

__all__ = ["PianoRoll", "ElidedLabel", "render_png", "player_color", "section_spans", "LANES", "PLAYER_COLORS",
           "MIN_NOTE_PX"]

#: Lanes under the notes: title, what is plotted (CC numbers, "bend", or "velocity": a stem per note), range.
LANES = (
    ("velocity", ("velocity",), (0, 127)),
    ("volume", (7, 11), (0, 127)),
    ("filter", (74, 71), (0, 127)),
    ("pitch bend", ("bend",), (-8192, 8191)),
)
_SECTION_BRUSHES = ("#eef3fb", "#fbf3e6")
MIN_NOTE_PX = 6  # a note bar is never drawn thinner than this (a whole-note chord is not a grid line)
_NOTE_HEIGHT = 0.84  # of a semitone, when the zoom leaves room for it


class ElidedLabel(QLabel):
    """One line of text cut short with "…" to the width it is given (full text in its tooltip): it never
    asks the window for more room, however long the text (a production can be hundreds of characters)."""

    def __init__(self, text: str = "", parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Fixed)
        self.setText(text)

    def setText(self, text: str) -> None:  # noqa: N802 - Qt's name
        super().setText(text)
        self.setToolTip(text)
        self.update()

    def sizeHint(self) -> QSize:  # noqa: N802 - Qt's name
        return QSize(100, self.fontMetrics().height() + 4)

    def minimumSizeHint(self) -> QSize:  # noqa: N802 - Qt's name
        return QSize(0, self.fontMetrics().height() + 4)

    def shown_text(self) -> str:
        """The text as drawn (elided to the label's width)."""
        return self.fontMetrics().elidedText(" ".join(self.text().split()), Qt.TextElideMode.ElideMiddle,
                                             self.contentsRect().width())

    def paintEvent(self, _event) -> None:  # noqa: N802 - Qt's name
        p = QPainter(self)
        p.setPen(self.palette().color(self.foregroundRole()))
        p.drawText(self.contentsRect(), Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter, self.shown_text())
        p.end()
pg.setConfigOptions(antialias=False, background="w", foreground="#333333")


class _RollViewBox(pg.ViewBox):
    """The wheel zooms time only; with Shift, pitch only; with Ctrl, both (notes are never squashed under
    the labels by a plain wheel turn)."""

    def wheelEvent(self, ev, axis=None):  # noqa: N802 - Qt's name
        mods = ev.modifiers()
        if axis is None:
            if mods & Qt.KeyboardModifier.ShiftModifier:
                axis = 1
            elif not mods & Qt.KeyboardModifier.ControlModifier:
                axis = 0
        super().wheelEvent(ev, axis)


class PianoRoll(QWidget):
    """Notes (beats against pitch) above controller lanes; ``set_performance``, ``set_position``."""

    noteClicked = Signal(object)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.performance = Performance()
        self.follow = True
        self.position_beats = 0.0
        self.selected: Note | None = None
        self._notes: list[tuple[str, np.ndarray, list[Note]]] = []  # player, [start, end, pitch] rows, notes
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.setSpacing(2)
        self.view = pg.GraphicsLayoutWidget()
        layout.addWidget(self.view, 1)
        self.collapsed: set[str] = set()  # lanes folded away by hand (they keep their content)
        self.lane_buttons: dict[str, QToolButton] = {}
        lane_bar = QHBoxLayout()
        lane_bar.setContentsMargins(4, 0, 4, 0)
        self.lane_label = QLabel("Lanes:")
        lane_bar.addWidget(self.lane_label)
        for title, _ccs, _range in LANES:
            button = QToolButton()
            button.setCheckable(True)
            button.setChecked(True)
            button.setAutoRaise(True)
            button.setObjectName(f"lane-{title}")
            button.setToolTip(f"Show or fold the {title} lane")
            button.toggled.connect(lambda on, t=title: self.set_lane_collapsed(t, not on))
            lane_bar.addWidget(button)
            self.lane_buttons[title] = button
        lane_bar.addStretch(1)
        layout.addLayout(lane_bar)
        self.info = ElidedLabel("Click a note to see what made it.")
        layout.addWidget(self.info)

        self.time_format = format_bbt  # beats -> text, as the Conductor's time display shows time
        self._pitch_range = (60, 72)
        self._highlight = None
        self.notes_plot = self.view.addPlot(row=0, col=0, viewBox=_RollViewBox())
        self.notes_plot.setLabel("left", "pitch")
        self.notes_plot.hideAxis("bottom")  # one time axis, under the last lane: less to redraw when scrolling
        self.notes_plot.setMouseEnabled(x=True, y=True)
        self.notes_plot.getViewBox().setLimits(yMin=-1, yMax=129, xMin=-4)
        self.notes_plot.getAxis("left").setTicks([[(p, midi_to_name(p)) for p in range(0, 128, 12)],
                                                 [(p, midi_to_name(p)) for p in range(128) if p % 12]])
        self.lanes: dict[str, pg.PlotItem] = {}
        for row, (title, _ccs, (low, high)) in enumerate(LANES, start=1):
            lane = self.view.addPlot(row=row, col=0)
            lane.setLabel("left", title)
            lane.setXLink(self.notes_plot)
            lane.setMouseEnabled(x=True, y=False)
            lane.setYRange(low, high, padding=0.05)
            lane.hideButtons()
            if row < len(LANES):
                lane.hideAxis("bottom")
            lane.getAxis("left").setWidth(56)
            self.lanes[title] = lane
        self.notes_plot.getAxis("left").setWidth(56)
        self.lanes[LANES[-1][0]].setLabel("bottom", "beats")
        layout_ = self.view.ci.layout
        layout_.setRowStretchFactor(0, 5)
        for row in range(1, len(LANES) + 1):
            layout_.setRowStretchFactor(row, 1)
        self.playheads = [pg.InfiniteLine(0, angle=90, pen=pg.mkPen("#d32f2f", width=2))
                          for _ in range(1 + len(LANES))]
        for plot, line in zip([self.notes_plot, *self.lanes.values()], self.playheads, strict=True):
            line.setZValue(50)
            plot.addItem(line, ignoreBounds=True)
        self._items: list = []
        self._section_labels: list = []
        self._spans: list[tuple[float, float, str]] = []
        self.sections: list[tuple[float, str]] = []
        self.notes_plot.scene().sigMouseClicked.connect(self._clicked)
        self.notes_plot.scene().sigMouseMoved.connect(self._hovered)
        self.shown_lanes: list[str] = []
        self.hover_text = ""
        self.notes_plot.getViewBox().sigXRangeChanged.connect(lambda *_a: self._fit_section_labels())
        self.notes_plot.getViewBox().sigResized.connect(lambda *_a: self._fit_section_labels())
        self.notes_plot.getViewBox().sigYRangeChanged.connect(lambda *_a: self._fit_note_heights())
        self.notes_plot.getViewBox().sigYRangeChanged.connect(lambda *_a: self._fit_section_labels())
        self.notes_plot.getViewBox().sigResized.connect(lambda *_a: self._fit_note_heights())
        self._bars: list[tuple[pg.BarGraphItem, np.ndarray]] = []
        self.note_height = _NOTE_HEIGHT

    # ---- content
    def set_performance(self, performance: Performance) -> None:
        """Show ``performance``: notes by player, section bands, controller curves."""
        self.performance = performance
        for plot in (self.notes_plot, *self.lanes.values()):
            for item in [i for i in self._items if i.getViewBox() is plot.getViewBox()]:
                plot.removeItem(item)
        self._items = []
        self._notes = []
        self._bars = []
        self.select(None)
        end = max(performance.end_beats, 1.0)
        names = performance.player_names()
        by_player = performance.by_player()
        self._draw_sections(performance, end)
        low, high = 127, 0
        for index, name in enumerate(names):
            notes = [e for e in by_player.get(name, ()) if isinstance(e, Note)]
            color = player_color(index)
            if notes:
                rows = np.array([(n.start_beats, n.end_beats, n.pitch) for n in notes], dtype=float)
                low, high = min(low, int(rows[:, 2].min())), max(high, int(rows[:, 2].max()))
                duration = rows[:, 1] - rows[:, 0]  # a small gap ends each note: repeated chords stay apart
                bars = pg.BarGraphItem(x0=rows[:, 0], width=duration - np.minimum(0.06 * duration, 0.12),
                                       y0=rows[:, 2] - self.note_height / 2, height=self.note_height, brush=color,
                                       pen=pg.mkPen(color.darker(170), width=1))
                bars.setZValue(10)
                self._bars.append((bars, rows))
                bars.setCacheMode(QGraphicsItem.CacheMode.DeviceCoordinateCache)  # the playhead only blits
                self._add(self.notes_plot, bars)
                self._notes.append((name, rows, notes))
            self._draw_controllers(index, by_player.get(name, ()), end)
        self.notes_plot.setTitle(self.legend_html(), size="9pt")
        if high < low:
            low, high = 60, 72
        self._pitch_range = (low, high)
        self.notes_plot.setYRange(low - 3, high + 3, padding=0)
        self._show_lanes()
        self.notes_plot.setXRange(0, min(end, 64.0), padding=0.02)
        self.set_position(self.position_beats)
        self._fit_section_labels()

    def _show_lanes(self) -> None:
        """Only the controller lanes with something in them take room; the time axis goes under the lowest
        one shown (under the notes when none is)."""
        layout = self.view.ci.layout
        filled = [title for title, plot in self.lanes.items()
                  if any(i.getViewBox() is plot.getViewBox() for i in self._items)]
        for title, button in self.lane_buttons.items():  # a button for each lane with something in it
            button.setVisible(title in filled)
            button.blockSignals(True)
            button.setChecked(title not in self.collapsed)
            button.blockSignals(False)
            button.setText(("▸ " if title in self.collapsed else "▾ ") + title)
        self.lane_label.setVisible(bool(filled))
        shown = [title for title in filled if title not in self.collapsed]
        for row, (title, plot) in enumerate(self.lanes.items(), start=1):
            on = title in shown
            plot.setVisible(on)
            layout.setRowStretchFactor(row, 1 if on else 0)
            layout.setRowMaximumHeight(row, 16_777_215 if on else 0)
            layout.setRowMinimumHeight(row, 0)
            plot.showAxis("bottom") if shown and title == shown[-1] else plot.hideAxis("bottom")
        if shown:
            self.notes_plot.hideAxis("bottom")
            self.lanes[shown[-1]].setLabel("bottom", "beats")
        else:
            self.notes_plot.showAxis("bottom")
            self.notes_plot.setLabel("bottom", "beats")
        self.shown_lanes = shown

    def set_lane_collapsed(self, title: str, collapsed: bool) -> None:
        """Fold the controller lane ``title`` away (its button stays, to unfold it) or show it again."""
        if title not in self.lanes:
            raise KeyError(f"no lane {title!r} (lanes: {', '.join(self.lanes)})")
        (self.collapsed.add if collapsed else self.collapsed.discard)(title)
        self._show_lanes()

    def _fit_note_heights(self) -> None:
        """Keep note bars at least MIN_NOTE_PX tall on screen, whatever the pitch range shown."""
        vb = self.notes_plot.getViewBox()
        _, (y0, y1) = vb.viewRange()
        px_per_pitch = max(vb.height(), 1.0) / max(y1 - y0, 1e-9)
        height = min(max(_NOTE_HEIGHT, MIN_NOTE_PX / px_per_pitch), 4.0)
        if abs(height - self.note_height) < 1e-3:
            return
        self.note_height = height
        for bars, rows in self._bars:
            bars.setOpts(y0=rows[:, 2] - height / 2, height=height)

    def legend_html(self) -> str:
        """The players and their colours, as the plot's title."""
        parts = []
        for index, name in enumerate(self.performance.player_names()):
            info = self.performance.player_info(name)
            parts.append(f'<span style="color:{player_color(index).name()}">&#9632;</span> {name} (ch {info.channel})')
        return " &nbsp; ".join(parts) or "no players"

    def _add(self, plot: pg.PlotItem, item) -> None:
        plot.addItem(item)
        self._items.append(item)

    def _draw_sections(self, performance: Performance, end: float) -> None:
        self._section_labels = []
        self.sections = []
        self._spans = section_spans(performance)
        for i, (start, stop, text) in enumerate(self._spans):
            band = pg.LinearRegionItem((start, stop), movable=False,
                                       brush=pg.mkBrush(_SECTION_BRUSHES[i % 2]), pen=pg.mkPen(None))
            band.setZValue(-10)
            band.setCacheMode(QGraphicsItem.CacheMode.DeviceCoordinateCache)
            self._add(self.notes_plot, band)
            label = pg.TextItem(text, color="#37474f", anchor=(0, 0), fill=pg.mkBrush(255, 255, 255, 190))
            label.setZValue(40)
            self._add(self.notes_plot, label)
            self._section_labels.append(label)
            self.sections.append((start, text))

    def _fit_section_labels(self) -> None:
        """Each section's label at the top of the view, over the notes on a pale ground, from where its band
        comes into view; shortened (``dev…``) where the band is narrow, hidden only where not even that fits."""
        vb = self.notes_plot.getViewBox()
        (x0, x1), (_y0, y1) = vb.viewRange()
        width_px = max(vb.width(), 1.0)
        per_beat = width_px / max(x1 - x0, 1e-9)
        for label, (start, end, text) in zip(self._section_labels, self._spans, strict=True):
            room = (min(end, x1) - max(start, x0)) * per_beat - 6
            chars = int(room // 7.5)
            shown = text if chars >= len(text) else (text[:max(chars - 1, 0)] + "…" if chars >= 4 else "")
            label.setVisible(bool(shown))
            if shown:
                if label.textItem.toPlainText() != shown:
                    label.setText(shown)
                label.setPos(max(start, x0), y1)
        self.section_texts = [lb.textItem.toPlainText() if lb.isVisible() else "" for lb in self._section_labels]

    def _draw_controllers(self, index: int, events, end: float) -> None:
        color = player_color(index)
        for title, ccs, _range in LANES:
            for k, cc in enumerate(ccs):
                if cc == "velocity":
                    notes = [e for e in events if isinstance(e, Note)]
                    if notes:
                        stems = pg.BarGraphItem(x=np.array([n.start_beats for n in notes], dtype=float),
                                                height=np.array([n.velocity for n in notes], dtype=float),
                                                width=0.12, brush=color, pen=pg.mkPen(color.darker(150)))
                        self._add(self.lanes[title], stems)
                    continue
                if cc == "bend":
                    points = [(e.start_beats, e.value) for e in events if isinstance(e, PitchBend)]
                else:
                    points = [(e.start_beats, e.value) for e in events
                              if isinstance(e, ControlChange) and e.controller == cc]
                if not points:
                    continue
                xs = np.array([p[0] for p in points] + [max(end, points[-1][0])], dtype=float)
                ys = np.array([p[1] for p in points], dtype=float)
                pen = pg.mkPen(color, width=2, style=Qt.PenStyle.SolidLine if k == 0 else Qt.PenStyle.DashLine)
                curve = pg.PlotDataItem(xs, ys, stepMode="center", pen=pen)
                self._add(self.lanes[title], curve)

    # ---- playhead
    def set_position(self, beats: float) -> None:
        """Move the playhead; with ``follow`` on, scroll so it stays in view."""
        self.position_beats = float(beats)
        for line in self.playheads:
            line.setValue(self.position_beats)
        if self.follow:
            (x0, x1), _ = self.notes_plot.getViewBox().viewRange()
            width = x1 - x0
            if not (x0 <= self.position_beats <= x0 + 0.9 * width):
                start = max(-0.02 * width, self.position_beats - 0.1 * width)
                self.notes_plot.setXRange(start, start + width, padding=0)

    def zoom_to_fit(self) -> None:
        """Show the whole piece: every beat and every pitch played."""
        low, high = self._pitch_range
        self.notes_plot.setXRange(0, max(self.performance.end_beats, 1.0), padding=0.01)
        self.notes_plot.setYRange(low - 2, high + 2, padding=0)

    def visible_pitches(self) -> tuple[float, float]:
        _, (y0, y1) = self.notes_plot.getViewBox().viewRange()
        return y0, y1

    def visible_beats(self) -> tuple[float, float]:
        (x0, x1), _ = self.notes_plot.getViewBox().viewRange()
        return x0, x1

    # ---- picking
    def note_at(self, beats: float, pitch: float) -> Note | None:
        """The note drawn at (``beats``, ``pitch``), the latest-starting one if several overlap."""
        best = None
        for _name, rows, notes in self._notes:
            hit = np.nonzero((rows[:, 0] <= beats) & (beats < rows[:, 1]) & (np.abs(rows[:, 2] - pitch) <= 0.5))[0]
            if hit.size:
                note = notes[int(hit[-1])]
                if best is None or note.start_beats >= best.start_beats:
                    best = note
        return best

    def select(self, note: Note | None) -> None:
        self.selected = note
        if self._highlight is not None:
            self.notes_plot.removeItem(self._highlight)
            self._highlight = None
        if note is None:
            self.info.setText("Click a note to see what made it.")
            return
        self._highlight = pg.BarGraphItem(x0=[note.start_beats], width=[note.duration_beats],
                                          y0=[note.pitch - self.note_height / 2 - 0.15],
                                          height=[self.note_height + 0.3], brush=None,
                                          pen=pg.mkPen("#000000", width=3))
        self._highlight.setZValue(30)
        self.notes_plot.addItem(self._highlight)
        where = self.time_format(note.start_beats)
        made = note.source or "unknown"
        # the player's name only where it tells something: several players, or one named by the program
        named = len(self.performance.player_names()) > 1 or note.player not in ("", "player")
        who = f"player: {note.player} · " if named and note.player else ""
        self.info.setText(f"{midi_to_name(note.pitch)} (MIDI {note.pitch}) · {who}ch {note.channel} · "
                          f"at {where} · {_beats(note.duration_beats)} · velocity {note.velocity} · made by: {made}")
        self.noteClicked.emit(note)

    def _hovered(self, scene_pos) -> None:
        """Over the notes, the pitch under the pointer is named (the axis labels every octave)."""
        vb = self.notes_plot.getViewBox()
        if not vb.sceneBoundingRect().contains(scene_pos):
            return
        pitch = round(vb.mapSceneToView(scene_pos).y())
        self.hover_text = midi_to_name(pitch) if 0 <= pitch <= 127 else ""
        self.view.setToolTip(self.hover_text)

    def _clicked(self, event) -> None:
        vb = self.notes_plot.getViewBox()
        if not vb.sceneBoundingRect().contains(event.scenePos()):
            return
        p = vb.mapSceneToView(event.scenePos())
        note = self.note_at(p.x(), p.y())
        if note is not None:
            self.select(note)


def _beats(b: float) -> str:
    """``1 beat``, ``0.5 beats``."""
    return f"{b:g} beat" + ("" if b == 1 else "s")


def render_png(performance: Performance, path: str | os.PathLike, width: int = 1600, height: int = 900) -> Path:
    """Draw ``performance`` as a piano roll into a PNG file, without a screen if there is none."""
    import sys

    from PySide6.QtCore import qInstallMessageHandler
    from PySide6.QtWidgets import QApplication

    from lsys_studio.export.atomic import atomic_path

    def quiet(kind, context, message) -> None:  # drops only the offscreen platform's known-harmless line
        if "This plugin does not support propagateSizeHints()" in message:
            return
        if previous is not None:
            previous(kind, context, message)
        else:
            sys.stderr.write(message + "\n")

    previous = qInstallMessageHandler(quiet)
    try:
        app = QApplication.instance()
        if app is None:
            if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
                os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
            app = QApplication(["lsys-studio"])
        roll = PianoRoll()
        roll.setAttribute(Qt.WidgetAttribute.WA_DontShowOnScreen, True)
        roll.resize(width, height)
        count = len(performance.notes())
        roll.info.setText(f"{performance.title or 'LSys Studio'} · {count} note{'' if count == 1 else 's'} · "
                          f"{_beats(performance.end_beats)}")
        roll.show()
        roll.follow = False
        roll.set_performance(performance)
        roll.notes_plot.setXRange(0, max(performance.end_beats, 1.0), padding=0.01)
        app.processEvents()
        image = roll.grab().toImage()
        roll.close()
        roll.deleteLater()
        app.processEvents()
    finally:
        qInstallMessageHandler(previous)
    target = Path(path)
    with atomic_path(target) as tmp:
        if not image.save(tmp, "PNG"):
            raise OSError(f"cannot write {target}")
    return target
