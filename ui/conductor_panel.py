"""The Conductor panel (thesis Figure 9-19): transport, time display, start/end/increment, a time bar
that shows progress and locates on click, sync source (changeable while running), status and load,
output and sync ports, tempo; a loop (cycle) range -- dragged on the time bar or typed -- a metronome and
a count-in of N bars.

Times are shown and typed in the selected format — SMPTE (``hh:mm:ss:ff``), bars:beats:ticks, or
seconds — converted through the piece's tempo map (:mod:`lsys_studio.timing`).
"""

from __future__ import annotations

import math
from fractions import Fraction

from PySide6.QtCore import QRectF, QSize, Qt, QTimer, Signal
from PySide6.QtGui import QColor, QFont, QFontDatabase, QPainter, QPalette, QPen
from PySide6.QtWidgets import (
    QComboBox,
    QDoubleSpinBox,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QSizePolicy,
    QSpinBox,
    QStyle,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from lsys_studio.errors import LSysError
from lsys_studio.music.events import MAX_BPM, MIN_BPM, TimeSignature
from lsys_studio.music.meter import Meter, format_bbt, parse_bbt
from lsys_studio.timing.smpte import FrameRate, Timecode, parse_timecode
from lsys_studio.timing.tempo import DEFAULT_BPM, TempoMap

from .settings import FRAME_RATES, SYNC_SOURCES, TIME_FORMATS, Settings

__all__ = ["SYNTH_LABEL", "SYNTH_OUTPUT", "ConductorPanel", "TimeBar", "TimeFormat", "STATE_COLORS", "SYNC_LABELS", "FORMAT_LABELS", "NO_OUTPUT"]

SYNC_LABELS = {"internal": "Internal clock", "mtc": "MIDI Time Code", "clock": "MIDI clock", "link": "Ableton Link",
               "free": "Free run"}
FORMAT_LABELS = {"smpte": "SMPTE", "bbt": "Bars:beats:ticks", "seconds": "Seconds"}
STATE_COLORS = {"stopped": "#607d8b", "playing": "#2e7d32", "locked": "#1565c0", "freewheeling": "#ef6c00",
                "waiting": "#8e24aa"}
NO_OUTPUT = "no MIDI output"
SYNTH_OUTPUT = "synth"  # the Output box's data for the built-in synthesiser
SYNTH_LABEL = "Built-in synth"
_PORT_TIPS = {True: "The MIDI port the music is played into",
              False: "Where MIDI Time Code or MIDI clock comes in (with Sync set to one of them)"}
_STATE_TEXT = {"stopped": "STOPPED", "playing": "PLAYING", "locked": "LOCKED", "freewheeling": "FREE-WHEELING"}
_WAITING_TEXT = {"mtc": "WAITING FOR TIMECODE", "clock": "WAITING FOR MIDI CLOCK", "link": "WAITING FOR LINK"}
DRAG_PX = 4  # a press that moves further on the time bar drags a loop; a shorter one is a click (locate)
EDGE_PX = 5  # a drag that starts this close to a loop's bracket moves that end of the loop


class TimeFormat:
    """Formats and parses times in one of TIME_FORMATS through a tempo map, a meter and a frame rate."""

    def __init__(self, kind: str = "bbt", rate: str = "25", tempo: TempoMap | None = None,
                 meter: Meter | None = None) -> None:
        self.kind, self.rate = kind, FrameRate.parse(rate)
        self.tempo, self.meter = tempo or TempoMap(), meter or Meter()

    def format(self, beats: float) -> str:
        beats = max(0.0, float(beats))
        if self.kind == "smpte":
            return Timecode.from_seconds(self.tempo.seconds_at(beats), self.rate).format(subframes=False)
        if self.kind == "bbt":
            return format_bbt(beats, self.meter)
        return f"{float(self.tempo.seconds_at(beats)):.3f}"

    def parse(self, text: str) -> float:
        """Beats of ``text`` (raises TimingError/ValueError with a message saying what is expected)."""
        text = text.strip()
        if self.kind == "smpte":
            return float(self.tempo.beats_at(parse_timecode(text, self.rate).to_seconds()))
        if self.kind == "bbt":
            return float(parse_bbt(text, self.meter))
        try:
            seconds = Fraction(text)
        except ValueError:
            raise ValueError(f"not a number of seconds: {text!r}") from None
        if seconds < 0:
            raise ValueError("a time cannot be negative")
        return float(self.tempo.beats_at(seconds))


class SteadyLabel(QLabel):
    """A label whose changing text does not lay the window out again: a QLabel's new text asks its parents for a
    new layout unless its size is fixed, and the time display changed 30 times a second while playing (every
    change laid out the whole main window's docks). Its size is fixed, and grows (never shrinks) when a text
    needs more room."""

    def __init__(self, min_width: int) -> None:
        super().__init__()
        self._room = QSize(min_width, 0)
        self.setFixedWidth(min_width)

    def setText(self, text: str) -> None:  # noqa: N802 - Qt's name
        super().setText(text)
        hint = self.sizeHint()
        if hint.width() > self._room.width() or hint.height() > self._room.height():
            self._room = self._room.expandedTo(hint)
            self.setFixedSize(self._room)


class TimeBar(QWidget):
    """Progress from start to end; a click locates there (``locateRequested(beats)``); a drag sets the
    loop over the beats it covers, snapped to whole beats (``loopRequested(start, end)``); a drag from one of
    the loop's brackets moves that end."""

    locateRequested = Signal(float)
    loopRequested = Signal(float, float)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.length_beats = 16.0
        self.position_beats = 0.0
        self.start_beats, self.end_beats = 0.0, None
        self.sections: list[tuple[float, str]] = []
        self.loop: tuple[float, float] | None = None  # beats of the loop shown
        self.loop_on = False
        self._press_x: float | None = None
        self._dragging = False
        self._edge: int | None = None  # 0 or 1: the end of the loop a drag moves
        self.setMinimumHeight(26)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Fixed)
        self.setCursor(Qt.CursorShape.PointingHandCursor)
        self.setToolTip("Click to locate; drag to set the loop (cycle) range")

    def sizeHint(self) -> QSize:  # noqa: N802 - Qt's name
        return QSize(400, 28)

    def set_length(self, beats: float) -> None:
        self.length_beats = max(float(beats), 1e-6)
        self.update()

    def set_position(self, beats: float) -> None:
        self.position_beats = float(beats)
        self.update()

    def _inner(self) -> QRectF:
        return QRectF(self.rect()).adjusted(4, 4, -4, -4)

    def x_at(self, beats: float) -> float:
        r = self._inner()
        return r.left() + r.width() * min(max(beats / self.length_beats, 0.0), 1.0)

    def beats_at(self, x: float) -> float:
        r = self._inner()
        return min(max((x - r.left()) / max(r.width(), 1.0), 0.0), 1.0) * self.length_beats

    def paintEvent(self, _event) -> None:  # noqa: N802 - Qt's name
        p = QPainter(self)
        p.setRenderHint(QPainter.RenderHint.Antialiasing)
        r = self._inner()
        p.setPen(QPen(QColor("#90a4ae")))
        p.setBrush(QColor("#eceff1"))
        p.drawRoundedRect(r, 4, 4)
        done = QRectF(r.left(), r.top(), self.x_at(self.position_beats) - r.left(), r.height())
        p.setPen(Qt.PenStyle.NoPen)
        p.setBrush(QColor("#81c784"))
        p.drawRoundedRect(done, 4, 4)
        if self.loop is not None:  # the loop: a band over its beats, brackets at its ends
            a, b = (self.x_at(v) for v in self.loop)
            color = QColor("#f9a825" if self.loop_on else "#b0bec5")
            band = QColor(color)
            band.setAlpha(110)
            p.setPen(Qt.PenStyle.NoPen)
            p.setBrush(band)
            p.drawRect(QRectF(a, r.top(), b - a, r.height()))
            p.setPen(QPen(color.darker(140), 3))
            for x, inward in ((a, 4), (b, -4)):
                p.drawLine(round(x), round(r.top()), round(x), round(r.bottom()))
                p.drawLine(round(x), round(r.top()), round(x + inward), round(r.top()))
                p.drawLine(round(x), round(r.bottom()), round(x + inward), round(r.bottom()))
        p.setPen(QPen(QColor("#546e7a"), 1))
        for beats, _text in self.sections:
            x = self.x_at(beats)
            p.drawLine(round(x), round(r.top()), round(x), round(r.bottom()))
        for beats in (self.start_beats, self.end_beats):
            if beats is not None:
                p.setPen(QPen(QColor("#1565c0"), 2))
                x = self.x_at(beats)
                p.drawLine(round(x), round(r.top()) - 2, round(x), round(r.bottom()) + 2)
        p.setPen(QPen(QColor("#c62828"), 2))
        x = self.x_at(self.position_beats)
        p.drawLine(round(x), round(r.top()) - 3, round(x), round(r.bottom()) + 3)
        p.end()

    def _dragged(self, x: float) -> tuple[float, float]:
        """The loop a drag from the press to ``x`` covers, on whole beats (at least one)."""
        assert self._press_x is not None
        a, b = sorted((self.beats_at(self._press_x), self.beats_at(x)))
        start, end = float(math.floor(a)), float(math.ceil(b))
        if end - start < 1:
            end = start + 1
        return start, min(end, max(float(math.ceil(self.length_beats)), start + 1))

    def _moved_edge(self, x: float) -> tuple[float, float]:
        """The loop with the end being dragged at the whole beat nearest ``x`` (at least a beat long)."""
        assert self.loop is not None and self._edge is not None
        beat = float(round(self.beats_at(x)))
        start, end = self.loop
        if self._edge == 0:
            return min(beat, end - 1), end
        return start, max(beat, start + 1)

    def mousePressEvent(self, event) -> None:  # noqa: N802 - Qt's name
        if event.button() == Qt.MouseButton.LeftButton:
            x = event.position().x()
            self._press_x, self._dragging, self._edge = x, False, None
            if self.loop is not None:
                near = [(abs(x - self.x_at(v)), k) for k, v in enumerate(self.loop) if abs(x - self.x_at(v)) <= EDGE_PX]
                self._edge = min(near)[1] if near else None

    def mouseMoveEvent(self, event) -> None:  # noqa: N802 - Qt's name
        if self._press_x is None or not event.buttons() & Qt.MouseButton.LeftButton:
            return
        x = event.position().x()
        if self._dragging or abs(x - self._press_x) > DRAG_PX:
            self._dragging = True
            self.loop = self._moved_edge(x) if self._edge is not None else self._dragged(x)
            self.loop_on = True
            self.update()

    def mouseReleaseEvent(self, event) -> None:  # noqa: N802 - Qt's name
        if event.button() != Qt.MouseButton.LeftButton or self._press_x is None:
            return
        x = event.position().x()
        if self._dragging:
            self.loopRequested.emit(*(self._moved_edge(x) if self._edge is not None else self._dragged(x)))
        else:
            self.locateRequested.emit(self.beats_at(x))
        self._press_x, self._dragging = None, False


class ConductorPanel(QWidget):
    """Transport and synchronisation controls for an :class:`~ui.engine_bridge.EngineBridge`."""

    def __init__(self, bridge, settings: Settings, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.bridge, self.settings = bridge, settings
        self.fmt = TimeFormat(settings.time_format, settings.frame_rate)
        self.length_beats = 0.0
        self._build()
        self._connect()
        self._show_state("stopped")
        self._show_load(0.0)
        self._show_position(0.0)

    # ---- layout
    def _build(self) -> None:
        style = self.style()
        self.buttons: dict[str, QToolButton] = {}
        transport = QHBoxLayout()
        for name, icon, tip in (("rewind", QStyle.StandardPixmap.SP_MediaSkipBackward, "Rewind to start (Home)"),
                                ("play", QStyle.StandardPixmap.SP_MediaPlay, "Play (Space)"),
                                ("pause", QStyle.StandardPixmap.SP_MediaPause, "Pause (Space)"),
                                ("stop", QStyle.StandardPixmap.SP_MediaStop, "Stop and return to start"),
                                ("step", QStyle.StandardPixmap.SP_MediaSeekForward, "Step one beat")):
            b = QToolButton()
            b.setIcon(style.standardIcon(icon))
            b.setToolTip(tip)
            b.setAutoRaise(True)
            b.setIconSize(QSize(22, 22))
            b.setObjectName(f"transport-{name}")
            transport.addWidget(b)
            self.buttons[name] = b
        self.loop_button = QToolButton()
        self.loop_button.setText("Loop")
        self.loop_button.setCheckable(True)
        self.loop_button.setObjectName("transport-loop")
        self.loop_button.setToolTip("Loop (cycle) the range dragged on the time bar or typed in Loop from/to")
        self.metronome_button = QToolButton()
        self.metronome_button.setText("Click")
        self.metronome_button.setCheckable(True)
        self.metronome_button.setObjectName("transport-metronome")
        self.metronome_button.setToolTip("Metronome: a click on every beat (GM percussion, channel 10)")
        self.count_in_box = QSpinBox()
        self.count_in_box.setRange(0, 8)
        self.count_in_box.setPrefix("count-in ")
        self.count_in_box.setSuffix(" bars")
        self.count_in_box.setSpecialValueText("no count-in")
        self.count_in_box.setToolTip("Bars of clicks before the music starts when Play is pressed")
        for button, color in ((self.loop_button, "#f9a825"), (self.metronome_button, "#43a047")):
            button.setStyleSheet(f"QToolButton {{ padding: 2px 8px; border: 1px solid #b0bec5; border-radius: 3px; }}"
                                 f"QToolButton:checked {{ background: {color}; color: white; border-color: {color}; "
                                 "font-weight: bold; }")
        for widget in (self.loop_button, self.metronome_button, self.count_in_box):
            transport.addWidget(widget)
        self.section_box = QComboBox()  # the piece's named sections: choosing one goes there
        self.section_box.setObjectName("transport-sections")
        self.section_box.setToolTip("Go to a section of the piece")
        self.section_box.setEnabled(False)
        # wide enough for its longest entry: a fixed width cut "exposition (1:1:000)" to "expositic"
        self.section_box.setSizeAdjustPolicy(QComboBox.SizeAdjustPolicy.AdjustToContents)
        transport.addWidget(self.section_box)
        self.time_label = SteadyLabel(170)
        font = QFontDatabase.systemFont(QFontDatabase.SystemFont.FixedFont)
        font.setPointSize(18)
        font.setWeight(QFont.Weight.Bold)
        self.time_label.setFont(font)
        self.time_label.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.time_label.setStyleSheet("background:#263238; color:#b9f6ca; padding:2px 8px; border-radius:4px;")
        self.format_box = QComboBox()
        for kind in TIME_FORMATS:
            self.format_box.addItem(FORMAT_LABELS[kind], kind)
        self.format_box.setCurrentIndex(TIME_FORMATS.index(self.fmt.kind))
        self.rate_box = QComboBox()
        for rate in FRAME_RATES:
            self.rate_box.addItem(f"{rate} fps", rate)
        self.rate_box.setCurrentIndex(FRAME_RATES.index(self.settings.frame_rate))
        transport.addStretch(1)
        transport.addWidget(self.time_label)
        transport.addWidget(self.format_box)
        transport.addWidget(self.rate_box)

        self.time_bar = TimeBar()
        self.start_edit, self.end_edit = QLineEdit(), QLineEdit()
        self.loop_start_edit, self.loop_end_edit = QLineEdit(), QLineEdit()
        self.loop_start_edit.setToolTip("Where the loop starts (the time format above)")
        self.loop_end_edit.setToolTip("Where the loop ends and playback wraps to its start")
        self.loop_start_edit.setObjectName("loop-start")
        self.loop_end_edit.setObjectName("loop-end")
        self.start_edit.setToolTip("Where playback starts (and rewind returns to)")
        self.end_edit.setToolTip("Where playback stops; empty = the end of the piece")
        self.interval_box = QDoubleSpinBox()
        self.interval_box.setRange(1, 1000)
        self.interval_box.setDecimals(0)
        self.interval_box.setSuffix(" ms")
        self.interval_box.setValue(self.settings.interval_ms)
        self.interval_box.setToolTip("Update interval (increment) of the Conductor")
        self.tempo_box = QDoubleSpinBox()
        self.tempo_box.setRange(MIN_BPM, MAX_BPM)
        self.tempo_box.setDecimals(1)
        self.tempo_box.setSuffix(" bpm")
        self.tempo_box.setValue(DEFAULT_BPM)
        self.tempo_box.setToolTip("Master tempo (overrides the piece's tempo while set)")
        self.sync_box = QComboBox()
        for source in SYNC_SOURCES:
            self.sync_box.addItem(SYNC_LABELS[source], source)
        self.sync_box.setCurrentIndex(SYNC_SOURCES.index(self.settings.sync_source))
        self.sync_box.setToolTip("Sync source: may be changed while playing")
        self.sync_port_box = QComboBox()
        self.sync_port_box.setToolTip(_PORT_TIPS[False])
        self.output_box = QComboBox()
        self.output_box.setToolTip(_PORT_TIPS[True])
        for box in (self.sync_port_box, self.output_box):
            box.setSizeAdjustPolicy(QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
            box.setMinimumContentsLength(16)
        self.refresh_button = QToolButton()
        self.refresh_button.setIcon(self.style().standardIcon(QStyle.StandardPixmap.SP_BrowserReload))
        self.refresh_button.setToolTip("Look for MIDI ports again")
        for edit in (self.start_edit, self.end_edit, self.loop_start_edit, self.loop_end_edit):
            edit.setMaximumWidth(150)
        fields = QHBoxLayout()
        for label, widget, stretch in (("Start", self.start_edit, 0), ("End", self.end_edit, 0),
                                       ("Loop from", self.loop_start_edit, 0), ("to", self.loop_end_edit, 0),
                                       ("Increment", self.interval_box, 0), ("Tempo", self.tempo_box, 0),
                                       ("Sync", self.sync_box, 0), ("from", self.sync_port_box, 1),
                                       ("Output", self.output_box, 1)):
            fields.addWidget(QLabel(label))
            fields.addWidget(widget, stretch)
            fields.addSpacing(6)
        fields.addWidget(self.refresh_button)

        self.status_label = SteadyLabel(150)
        self.status_label.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.status_label.setAutoFillBackground(True)
        bold = self.status_label.font()
        bold.setBold(True)
        self.status_label.setFont(bold)
        self.status_label.setMargin(6)
        self.status_label.setToolTip("Conductor status: stopped, playing, locked to sync, or free-wheeling")
        self.load_label = SteadyLabel(150)
        transport.addSpacing(12)
        transport.addWidget(self.status_label)
        transport.addWidget(self.load_label)

        for label in (self.time_label, self.status_label, self.load_label):
            label.setSizePolicy(QSizePolicy.Policy.Preferred, QSizePolicy.Policy.Fixed)
        self.setSizePolicy(QSizePolicy.Policy.Preferred, QSizePolicy.Policy.Maximum)
        root = QVBoxLayout(self)
        root.setContentsMargins(6, 4, 6, 4)
        root.setSpacing(4)
        root.addLayout(transport)
        root.addWidget(self.time_bar)
        root.addLayout(fields)
        self.fill_ports([], [])
        self._enable_sync_port()

    def _connect(self) -> None:
        b, bridge = self.buttons, self.bridge
        b["play"].clicked.connect(bridge.play)
        b["pause"].clicked.connect(bridge.pause)
        b["stop"].clicked.connect(bridge.stop)
        b["rewind"].clicked.connect(bridge.rewind)
        b["step"].clicked.connect(bridge.step)
        self.time_bar.locateRequested.connect(bridge.locate)
        self.time_bar.locateRequested.connect(self._show_position)  # at once; the engine confirms
        self.time_bar.loopRequested.connect(self.set_loop)
        self.loop_button.toggled.connect(self._loop_toggled)
        self.loop_start_edit.editingFinished.connect(self._loop_edited)
        self.loop_end_edit.editingFinished.connect(self._loop_edited)
        self.metronome_button.toggled.connect(self._metronome_changed)
        self.count_in_box.valueChanged.connect(self._metronome_changed)
        self.section_box.activated.connect(self._section_chosen)
        self.format_box.currentIndexChanged.connect(self._format_changed)
        self.rate_box.currentIndexChanged.connect(self._format_changed)
        self.sync_box.currentIndexChanged.connect(self._sync_changed)
        self.sync_port_box.currentIndexChanged.connect(self._sync_changed)
        self.output_box.activated.connect(self._output_chosen)
        self.refresh_button.clicked.connect(bridge.refresh_ports)
        self.start_edit.editingFinished.connect(self._range_edited)
        self.end_edit.editingFinished.connect(self._range_edited)
        self.interval_box.valueChanged.connect(self._interval_changed)
        self.tempo_box.editingFinished.connect(lambda: bridge.set_tempo(self.tempo_box.value()))
        bridge.positionChanged.connect(lambda beats, _s: self._show_position(beats))
        bridge.stateChanged.connect(self._show_state)
        bridge.countIn.connect(self._show_count_in)
        bridge.loadChanged.connect(self._show_load)
        bridge.performanceReady.connect(self.set_performance)
        bridge.portsListed.connect(self.fill_ports)
        bridge.outputChanged.connect(self._output_opened)
        bridge.midiUnavailable.connect(self.show_no_midi)

    # ---- from the engine
    def set_performance(self, performance) -> None:
        from .engine_bridge import section_spans

        try:
            meter = Meter(performance.of_type(TimeSignature))
        except LSysError:
            meter = Meter()
        self.fmt = TimeFormat(self.fmt.kind, self.fmt.rate.label, performance.tempo_map(), meter)
        self.length_beats = performance.end_beats
        self.time_bar.set_length(max(self.length_beats, 1.0))
        self.time_bar.sections = [(start, text) for start, _stop, text in section_spans(performance)]
        self.section_box.clear()
        for start, text in self.time_bar.sections:
            self.section_box.addItem(f"{text} ({self.fmt.format(start)})", start)
        self.section_box.setEnabled(bool(self.time_bar.sections))
        tempos = performance.tempos()
        if tempos and not self.bridge.tempo_bpm:
            self.tempo_box.blockSignals(True)
            self.tempo_box.setValue(tempos[0].bpm)
            self.tempo_box.blockSignals(False)
        self._refresh_fields()
        self._show_position(self.bridge.position_beats)
        self._metronome_changed()  # the new piece's bars accent the clicks

    def _section_chosen(self, index: int) -> None:
        beats = self.section_box.itemData(index)
        if beats is not None:
            self.bridge.locate(float(beats))
            self._show_position(float(beats))

    def show_no_midi(self, reason: str) -> None:
        """No MIDI system: the boxes say so (rather than offer a virtual port that goes nowhere); the
        built-in synthesiser is still offered, and is what plays."""
        for box, text in ((self.output_box, NO_OUTPUT), (self.sync_port_box, "no MIDI input")):
            box.blockSignals(True)
            box.clear()
            if box is self.output_box:
                box.addItem(SYNTH_LABEL, SYNTH_OUTPUT)
            box.addItem(text, None)
            box.setToolTip(f"{reason}\nPress the refresh button to look again.")
            if box is self.output_box:
                box.setCurrentIndex(0 if self.bridge.output_name == SYNTH_LABEL else 1)
            box.blockSignals(False)

    def fill_ports(self, outputs: list[str], inputs: list[str]) -> None:
        for box, ports, first, saved in ((self.output_box, outputs, "LSys Studio (virtual port)",
                                          self.settings.output_port),
                                         (self.sync_port_box, inputs, "LSys Studio sync in (virtual port)",
                                          self.settings.sync_port)):
            box.blockSignals(True)
            box.clear()
            box.setToolTip(_PORT_TIPS[box is self.output_box])
            if box is self.output_box:
                box.addItem(SYNTH_LABEL, SYNTH_OUTPUT)
            box.addItem(first, "")
            for p in ports:
                box.addItem(p, p)
            builtin = box is self.output_box and saved == SYNTH_OUTPUT
            matches = [p for p in ports if saved and not builtin and saved.lower() in p.lower()]
            if builtin:
                pass
            elif saved and saved not in ports and len(matches) == 1:
                saved = matches[0]  # a unique part of a name is accepted, as on the command line
            elif saved and saved not in ports:
                box.addItem(f"{saved} (absent)", saved)
            index = box.findData(saved)
            box.setCurrentIndex(max(index, 0))
            box.blockSignals(False)

    def _show_position(self, beats: float) -> None:
        self.time_label.setText(self.fmt.format(beats))
        self.time_bar.set_position(beats)

    def _show_state(self, state: str) -> None:
        self.state = state
        color = STATE_COLORS.get(state, "#607d8b")
        text = _WAITING_TEXT.get(self.bridge.sync_source, "WAITING") if state == "waiting" else None
        if state == "playing" and getattr(self, "_counting_in", 0):
            text = "COUNT-IN"
        self.status_label.setText(text or _STATE_TEXT.get(state, state.upper()))
        palette = self.status_label.palette()  # a palette, not a style sheet: no re-polish while playing
        palette.setColor(QPalette.ColorRole.Window, QColor(color))
        palette.setColor(QPalette.ColorRole.WindowText, QColor("white"))
        self.status_label.setPalette(palette)
        self.buttons["play"].setEnabled(state == "stopped")
        self.buttons["pause"].setEnabled(True)

    def _show_count_in(self, seconds: float) -> None:
        """Play began with a count-in: the status says so until the music starts."""
        self.status_label.setText("COUNT-IN")
        self._counting_in = getattr(self, "_counting_in", 0) + 1
        QTimer.singleShot(round(1000 * seconds), self._count_in_over)

    def _count_in_over(self) -> None:
        self._counting_in -= 1
        if not self._counting_in:
            self._show_state(self.state)

    def _show_load(self, load: float) -> None:
        self.load = load
        warn = " — cannot keep up" if load > 1.0 else ""
        self.load_label.setText(f"engine load {100 * load:.0f}%{warn}")

    # ---- from the user
    def _format_changed(self, _index: int = 0) -> None:
        kind, rate = self.format_box.currentData(), self.rate_box.currentData()
        self.settings.time_format, self.settings.frame_rate = kind, rate
        self.fmt = TimeFormat(kind, rate, self.fmt.tempo, self.fmt.meter)
        self.rate_box.setEnabled(kind == "smpte")
        self._refresh_fields()
        self._show_position(self.bridge.position_beats)

    def _refresh_fields(self) -> None:
        start, end = self.bridge.range_beats
        self.start_edit.setText(self.fmt.format(start))
        self.end_edit.setText(self.fmt.format(end) if end is not None else "")
        self.end_edit.setPlaceholderText(f"end: {self.fmt.format(self.length_beats)}")
        loop = self.time_bar.loop
        self.loop_start_edit.setText("" if loop is None else self.fmt.format(loop[0]))
        self.loop_end_edit.setText("" if loop is None else self.fmt.format(loop[1]))
        self.loop_start_edit.setPlaceholderText("drag the bar")

    # ---- the loop and the metronome
    def set_loop(self, start: float, end: float, on: bool = True) -> None:
        """Show and use the loop ``[start, end)`` beats (``on``: looping now)."""
        self.time_bar.loop, self.time_bar.loop_on = (float(start), float(end)), on
        self.loop_button.blockSignals(True)
        self.loop_button.setChecked(on)
        self.loop_button.blockSignals(False)
        self.bridge.set_loop(float(start), float(end), on)
        self.time_bar.update()
        self._refresh_fields()

    def _loop_toggled(self, on: bool) -> None:
        loop = self.time_bar.loop
        if loop is None:  # nothing dragged yet: the bar around the playhead
            bar = float(self.fmt.meter.signature_at(self.bridge.position_beats).bar_length)
            first = self.bridge.position_beats // bar * bar
            loop = (first, first + bar)
        self.set_loop(*loop, on=on)

    def _loop_edited(self) -> None:
        try:
            start = self.fmt.parse(self.loop_start_edit.text())
            end = self.fmt.parse(self.loop_end_edit.text())
        except (LSysError, ValueError, ZeroDivisionError) as exc:
            if self.loop_start_edit.text().strip() and self.loop_end_edit.text().strip():
                self.bridge.message.emit("error", f"Conductor: loop: {exc}", None)
                self._refresh_fields()
            return
        if end <= start:
            self.bridge.message.emit("error", "Conductor: the loop must end after it starts", None)
            self._refresh_fields()
            return
        if self.time_bar.loop != (start, end):
            self.set_loop(start, end, on=True)

    def _metronome_changed(self, *_args) -> None:
        self.bridge.set_metronome(self.metronome_button.isChecked(), self.count_in_box.value(), self.fmt.meter)

    def clear_range(self) -> None:
        """A new piece: no range or loop on the time bar or in the fields (the bridge forgot them too)."""
        self.time_bar.start_beats, self.time_bar.end_beats = 0.0, None
        self.time_bar.loop, self.time_bar.loop_on = None, False
        self.loop_button.blockSignals(True)
        self.loop_button.setChecked(False)
        self.loop_button.blockSignals(False)
        self.time_bar.update()
        self._refresh_fields()

    def _range_edited(self) -> None:
        try:
            start = self.fmt.parse(self.start_edit.text()) if self.start_edit.text().strip() else 0.0
            end = self.fmt.parse(self.end_edit.text()) if self.end_edit.text().strip() else None
        except (LSysError, ValueError, ZeroDivisionError) as exc:
            self.bridge.message.emit("error", f"Conductor: {exc}", None)
            self._refresh_fields()
            return
        if end is not None and end <= start:
            self.bridge.message.emit("error", "Conductor: the end must come after the start", None)
            self._refresh_fields()
            return
        self.bridge.set_range(start, end)
        self.time_bar.start_beats, self.time_bar.end_beats = start, end
        self.time_bar.update()

    def _interval_changed(self, ms: float) -> None:
        self.settings.interval_ms = int(ms)
        self.bridge.set_interval(ms / 1000)

    def _enable_sync_port(self) -> None:
        """The sync port matters only while following MIDI Time Code or MIDI clock."""
        self.sync_port_box.setEnabled(self.sync_box.currentData() in ("mtc", "clock"))

    def _sync_changed(self, _index: int = 0) -> None:
        self._enable_sync_port()
        source = self.sync_box.currentData()
        port = self.sync_port_box.currentData() or None
        self.settings.sync_source = source
        self.settings.sync_port = port or ""
        self.bridge.set_sync(source, port)
        self._show_state(self.state)  # "waiting for timecode" becomes "... for MIDI clock" and back

    def _output_chosen(self, _index: int) -> None:
        name = self.output_box.currentData()
        if name is None:  # "no MIDI output": nothing to open
            return
        self.settings.output_port = name
        self.bridge.set_output(name)

    def _output_opened(self, name: str) -> None:
        index = self.output_box.findData(SYNTH_OUTPUT if name == SYNTH_LABEL else name)
        if index < 0 and name:
            index = self.output_box.findText(name)
        if index >= 0:
            self.output_box.setCurrentIndex(index)
