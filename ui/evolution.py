"""The evolution window (thesis 10.4, 11.8): the population as a grid of thumbnails (piano roll for music,
a projected drawing of the turtle geometry for form), each playable; pointing at the grid mixes what is
heard towards the nearest child (only that child when the pointer is on it); choose the next parent, mate
two, undo a generation, save any child, and adjust the mutation probabilities at any time.

Breeding, rendering (a pool of worker processes) and opening the MIDI port run in one engine thread; the
window only posts work and shows results, so it never waits on development.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6.QtCore import QEvent, QLineF, QObject, QPointF, QRectF, Qt, Signal, Slot
from PySide6.QtGui import QAction, QColor, QFontMetrics, QPainter, QPen
from PySide6.QtWidgets import (
    QDockWidget,
    QDoubleSpinBox,
    QFileDialog,
    QFrame,
    QGridLayout,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QLineEdit,
    QMainWindow,
    QPlainTextEdit,
    QScrollArea,
    QToolButton,
    QTreeWidget,
    QTreeWidgetItem,
    QVBoxLayout,
    QWidget,
)

from lsys_studio.evolve import (
    GROUPS,
    OPERATORS,
    PARENT,
    AuditionMix,
    Population,
    Probabilities,
    RenderOptions,
    proximity_weights,
)

from .engine_bridge import audition_conductor
from .pianoroll import player_color
from .settings import evolved_folder
from .view3d import geometry_arrays
from .worker import Worker

__all__ = ["EvolutionWindow", "ChildTile", "PopulationGrid", "RatesPanel", "COLUMNS"]

COLUMNS = 6  # tiles per row: the parent first (top left, as in the thesis's Figure 10-6), then its children
_TILE_W, _TILE_H = 196, 176
_MAX_SEGMENTS = 4000  # a form thumbnail draws at most this many segments


class RollThumb(QWidget):
    """A piano-roll thumbnail: each note a bar (time across, pitch up), coloured by channel."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.rows = np.zeros(0)
        self.setMinimumHeight(60)

    def set_roll(self, rows) -> None:
        self.rows = rows
        self.update()

    def paintEvent(self, _event) -> None:  # noqa: N802 - Qt's name
        p = QPainter(self)
        p.fillRect(self.rect(), QColor("#fbfcfe"))
        rows = self.rows
        if len(rows):
            end = float((rows["start"] + rows["duration"]).max()) or 1.0
            lo, hi = int(rows["pitch"].min()) - 1, int(rows["pitch"].max()) + 1
            w, h = self.width(), self.height()
            sx, sy = w / end, h / max(hi - lo, 1)
            for ch in np.unique(rows["channel"]):
                sel = rows[rows["channel"] == ch]
                p.setPen(Qt.PenStyle.NoPen)
                p.setBrush(player_color(int(ch) - 1))
                for r in sel[:20_000]:
                    p.drawRect(QRectF(r["start"] * sx, h - (r["pitch"] - lo + 1) * sy,
                                      max(r["duration"] * sx - 0.5, 0.6), max(sy, 1.0)))
        p.end()


class FormThumb(QWidget):
    """A drawing of turtle geometry seen obliquely from the front (x across, y up, z receding)."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.lines: list[QLineF] = []
        self.points: list[QPointF] = []
        self.bounds = QRectF(0, 0, 1, 1)
        self.setMinimumHeight(60)

    def set_geometry(self, geometry) -> None:
        self.lines, self.points = [], []
        if geometry is not None:
            segs, _c, centres, _pc = geometry_arrays(geometry)
            flat = np.concatenate([segs, centres]) if len(centres) else segs
            if len(flat):
                xy = np.stack([flat[:, 0] + 0.35 * flat[:, 2], flat[:, 1] + 0.2 * flat[:, 2]], axis=1)
                lo, hi = xy.min(axis=0), xy.max(axis=0)
                self.bounds = QRectF(lo[0], lo[1], max(hi[0] - lo[0], 1e-9), max(hi[1] - lo[1], 1e-9))
                pairs = xy[:len(segs)].reshape(-1, 2, 2)
                step = max(1, len(pairs) // _MAX_SEGMENTS)
                self.lines = [QLineF(a[0], a[1], b[0], b[1]) for a, b in pairs[::step]]
                self.points = [QPointF(x, y) for x, y in xy[len(segs):][:_MAX_SEGMENTS]]
        self.setVisible(bool(self.lines or self.points))
        self.update()

    def paintEvent(self, _event) -> None:  # noqa: N802 - Qt's name
        p = QPainter(self)
        p.fillRect(self.rect(), QColor("#101418"))
        if self.lines or self.points:
            b = self.bounds
            scale = 0.92 * min(self.width() / b.width(), self.height() / b.height())
            p.translate(self.width() / 2, self.height() / 2)
            p.scale(scale, -scale)
            p.translate(-b.center().x(), -b.center().y())
            pen = QPen(QColor("#9fd3a8"))
            pen.setCosmetic(True)
            p.setPen(pen)
            p.drawLines(self.lines)
            p.drawPoints(self.points)
        p.end()


class ChildTile(QFrame):
    """One individual: its id and state, music and form thumbnails, and a button to hear it alone."""

    clicked = Signal(int)
    playRequested = Signal(int)

    def __init__(self, index: int, child, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.index, self.child = index, child
        self.selected = False
        self.setFixedSize(_TILE_W, _TILE_H)
        self.setFrameShape(QFrame.Shape.StyledPanel)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 3, 4, 4)
        layout.setSpacing(2)
        head = QHBoxLayout()
        ph = child.phenotype
        role = "parent" if index == 0 else child.summary()
        self.title = QLabel(f"<b>{child.id}</b> · {role}")
        self.title.setToolTip(child.summary())
        head.addWidget(self.title, 1)
        self.play = QToolButton()
        self.play.setText("▶")
        self.play.setToolTip("Hear this child alone")
        self.play.clicked.connect(lambda: self.playRequested.emit(self.index))
        head.addWidget(self.play)
        layout.addLayout(head)
        changes = child.genotype.changes or child.genotype.operations
        first = changes[0] if changes else ("the program you started from" if index == 0 else "")
        self.change = QLabel()  # the first musical change, whole in the tooltip
        small = self.change.font()
        small.setPointSizeF(max(6.0, small.pointSizeF() * 0.85))
        self.change.setFont(small)
        self.change.setText(QFontMetrics(small).elidedText(first, Qt.TextElideMode.ElideRight, _TILE_W - 12))
        self.change.setStyleSheet("color: #445;")
        layout.addWidget(self.change)
        self.roll = RollThumb()
        self.roll.set_roll(ph.piano_roll())
        layout.addWidget(self.roll, 1)
        self.form = FormThumb()
        self.form.set_geometry(ph.form)
        layout.addWidget(self.form, 1)
        changes = child.genotype.changes or child.genotype.operations
        self.setToolTip(child.summary() + ("\n" + "\n".join(changes) if changes else "\nthe program you started from"))
        self._style()

    def set_selected(self, on: bool) -> None:
        self.selected = on
        self._style()

    def _style(self) -> None:
        colour = "#1f77d0" if self.selected else "#c8cfd8"
        width = 3 if self.selected else 1
        self.setStyleSheet(f"ChildTile {{ border: {width}px solid {colour}; border-radius: 4px; background: white; }}")

    def mousePressEvent(self, event) -> None:  # noqa: N802 - Qt's name
        if event.button() == Qt.MouseButton.LeftButton:
            self.clicked.emit(self.index)
        super().mousePressEvent(event)


class PopulationGrid(QWidget):
    """The tiles in rows; reports the pointer position over itself (and over its tiles) in its own coordinates."""

    pointerMoved = Signal(QPointF)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.tiles: list[ChildTile] = []
        self.columns = COLUMNS
        self.grid = QGridLayout(self)
        self.grid.setSpacing(10)
        self.grid.setAlignment(Qt.AlignmentFlag.AlignTop | Qt.AlignmentFlag.AlignLeft)
        self.setMouseTracking(True)

    def set_children(self, children) -> list[ChildTile]:
        for t in self.tiles:
            self.grid.removeWidget(t)
            t.setParent(None)
            t.deleteLater()
        self.tiles = []
        for i, child in enumerate(children):
            tile = ChildTile(i, child, self)
            self.grid.addWidget(tile, i // self.columns, i % self.columns)
            for w in (tile, *tile.findChildren(QWidget)):
                w.setMouseTracking(True)
                w.installEventFilter(self)
            self.tiles.append(tile)
        return self.tiles

    def reflow(self, width: int) -> None:
        """As many tiles a row as ``width`` holds (at most COLUMNS), so no column hides behind a scrollbar;
        the parent stays first, top left."""
        step = _TILE_W + self.grid.spacing()
        columns = max(1, min(COLUMNS, (width - 2 * self.grid.contentsMargins().left() + self.grid.spacing()) // step))
        if columns == self.columns:
            return
        self.columns = columns
        for t in self.tiles:
            self.grid.removeWidget(t)
        for i, t in enumerate(self.tiles):
            self.grid.addWidget(t, i // columns, i % columns)

    def tile_rects(self) -> list[tuple[float, float, float, float]]:
        return [(t.x(), t.y(), t.width(), t.height()) for t in self.tiles]

    def eventFilter(self, obj: QObject, event: QEvent) -> bool:  # noqa: N802 - Qt's name
        if event.type() == QEvent.Type.MouseMove and isinstance(obj, QWidget):
            self.pointerMoved.emit(QPointF(obj.mapTo(self, event.position().toPoint())))
        return False

    def mouseMoveEvent(self, event) -> None:  # noqa: N802 - Qt's name
        self.pointerMoved.emit(event.position())
        super().mouseMoveEvent(event)


class RatesPanel(QWidget):
    """Mutation probabilities by group (a factor for the whole group keeps the ratios inside it) and by
    operator, an overall factor, and psi (the mutable symbols)."""

    changed = Signal()

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        self.tree = QTreeWidget()
        self.tree.setHeaderLabels(["operator", "probability"])
        header = self.tree.header()  # the operator's text gives way (its tooltip has it all), never the rate
        header.setStretchLastSection(False)
        header.setSectionResizeMode(0, QHeaderView.ResizeMode.Stretch)
        header.setSectionResizeMode(1, QHeaderView.ResizeMode.Fixed)
        self.tree.setColumnWidth(1, 90)
        self.rates: dict[str, QDoubleSpinBox] = {}
        self.groups: dict[str, QDoubleSpinBox] = {}
        for group in GROUPS:
            item = QTreeWidgetItem(self.tree, [f"{group} (factor)"])
            self.groups[group] = self._spin(item, 1.0, 0.0, 10.0)
            for op in (o for o in OPERATORS if o.group == group):
                child = QTreeWidgetItem(item, [f"{op.key} {op.doc}"])
                child.setToolTip(0, f"{op.doc} (tried once per {op.per})")
                self.rates[op.key] = self._spin(child, op.default, 0.0, 1.0)
        layout.addWidget(self.tree, 1)
        row = QHBoxLayout()
        row.addWidget(QLabel("overall ×"))
        self.scale = QDoubleSpinBox()
        self.scale.setRange(0.0, 10.0)
        self.scale.setSingleStep(0.25)
        self.scale.setValue(1.0)
        self.scale.valueChanged.connect(self.changed)
        row.addWidget(self.scale)
        layout.addLayout(row)
        self.psi = QLineEdit()
        self.psi.setPlaceholderText("mutable symbols (psi), e.g. C E G [ ] — empty: all")
        self.psi.editingFinished.connect(self.changed)
        layout.addWidget(self.psi)

    def _spin(self, item: QTreeWidgetItem, value: float, low: float, high: float) -> QDoubleSpinBox:
        spin = QDoubleSpinBox()
        spin.setRange(low, high)
        spin.setDecimals(3)
        spin.setSingleStep(0.01 if high <= 1 else 0.25)
        spin.setValue(value)
        spin.valueChanged.connect(self.changed)
        self.tree.setItemWidget(item, 1, spin)
        return spin

    def probabilities(self) -> Probabilities:
        p = Probabilities().with_rates({k: s.value() for k, s in self.rates.items()}).scaled(self.scale.value())
        for group, spin in self.groups.items():
            p = p.with_group(group, spin.value())
        return p

    def psi_symbols(self) -> tuple[str, ...] | None:
        text = self.psi.text().split()
        return tuple(text) if text else None


class EvolutionWindow(QMainWindow):
    """Breed, audition, select, mate, undo and save. ``tiles``, ``selected`` and the action methods are
    public for scripts and tests; ``generationShown`` tells when a generation is on screen."""

    generationShown = Signal(object)
    message = Signal(str)

    def __init__(self, germinal, *, output_port: str | None = "", seed: int = 0, children: int = 16,
                 options: RenderOptions | None = None, workers: int | None = None, save_folder: str | Path = "",
                 parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("LSys Studio — evolution")
        self.germinal, self.output_port = germinal, output_port
        self.population: Population | None = None
        self._args = dict(children=children, seed=seed, options=options or RenderOptions(time_limit=5.0),
                          workers=workers)
        self.generation = None
        self.selected: list[int] = []
        self.mix: AuditionMix | None = None
        self.conductor = None
        self.port = None
        self.following = False  # the mix follows the pointer
        self._audition = 0  # which audition request is current
        self._last_pointer: QPointF | None = None
        self.engine = Worker("evolution", self)
        self.engine.done.connect(self._done)
        self._build(save_folder)
        width, height = COLUMNS * (_TILE_W + 10) + 380, 3 * (_TILE_H + 10) + 260
        screen = self.screen().availableGeometry() if self.screen() is not None else None
        if screen is not None:  # never larger than the screen: the grid reflows into what there is
            width, height = min(width, screen.width()), min(height, screen.height())
        self.resize(width, height)

    def eventFilter(self, obj: QObject, event: QEvent) -> bool:  # noqa: N802 - Qt's name
        if event.type() == QEvent.Type.Resize and obj is self._scroll.viewport():
            self.grid.reflow(self._scroll.viewport().width())
        return super().eventFilter(obj, event)

    # ---- layout
    def _build(self, save_folder) -> None:
        self.grid = PopulationGrid()
        self.grid.pointerMoved.connect(self._pointer)
        scroll = QScrollArea()
        scroll.setWidgetResizable(True)
        scroll.setWidget(self.grid)
        scroll.viewport().installEventFilter(self)
        self._scroll = scroll
        self.setCentralWidget(scroll)
        self.rates = RatesPanel()
        self.rates.changed.connect(self._rates_changed)
        dock = QDockWidget("Mutation", self)
        dock.setObjectName("mutation")
        dock.setWidget(self.rates)
        self.addDockWidget(Qt.DockWidgetArea.RightDockWidgetArea, dock)
        self.listing = QPlainTextEdit()
        self.listing.setReadOnly(True)
        self.listing.setMaximumBlockCount(2000)
        dock = QDockWidget("Generations", self)
        dock.setObjectName("generations")
        dock.setWidget(self.listing)
        self.addDockWidget(Qt.DockWidgetArea.BottomDockWidgetArea, dock)
        self.actions_: dict[str, QAction] = {}
        bar = self.addToolBar("Evolution")
        bar.setObjectName("evolution")
        for key, text, slot, tip in (
            ("breed", "Breed", self.breed, "Mutate the germinal genotype into the first generation"),
            ("next", "Next generation", self.next_generation, "The selected child becomes the parent"),
            ("mate", "Mate two", self.mate, "Children of the two selected, crossed and mutated"),
            ("undo", "Undo generation", self.undo, "Back to the previous generation"),
            ("audition", "Audition", self.set_audition, "Hear the population: point at a child to hear it"),
            ("stop", "Stop", self.stop_audition, "Stop hearing"),
            ("save", "Save selected", self.save_selected, "Write the selected children and their lineage"),
        ):
            action = QAction(text, self)
            action.setStatusTip(tip)
            action.setObjectName(key)
            action.triggered.connect(slot)
            bar.addAction(action)
            self.actions_[key] = action
        self.actions_["audition"].setCheckable(True)
        self.save_folder = QLineEdit(str(save_folder or evolved_folder()))
        self.save_folder.setMinimumWidth(240)
        bar.addWidget(QLabel(" save to "))
        bar.addWidget(self.save_folder)
        browse = QAction("…", self)
        browse.triggered.connect(self._browse)
        bar.addAction(browse)
        self.message.connect(lambda text: self.statusBar().showMessage(text, 6000))
        self._enable()

    def _enable(self) -> None:
        busy = self.engine.jobs > 0
        have = self.generation is not None
        a = self.actions_
        a["breed"].setEnabled(not busy and not have)
        a["next"].setEnabled(not busy and have and len(self.selected) == 1)
        a["mate"].setEnabled(not busy and have and len(self.selected) == 2)
        a["undo"].setEnabled(not busy and have)
        a["save"].setEnabled(have and bool(self.selected))
        a["audition"].setEnabled(have)

    @property
    def tiles(self) -> list[ChildTile]:
        return self.grid.tiles

    def busy(self) -> bool:
        return self.engine.jobs > 0

    # ---- actions
    def breed(self) -> None:
        self._submit("generation", self._first)

    def next_generation(self) -> None:
        if len(self.selected) == 1:
            index = self._child_index(self.selected[0])
            self._submit("generation", lambda: self.population.select(index))

    def mate(self) -> None:
        if len(self.selected) == 2:
            a, b = (self._child_index(i) for i in self.selected)
            self._submit("generation", lambda: self.population.mate(a, b))

    def undo(self) -> None:
        self._submit("generation", self._undo)

    def save_selected(self, folder: str | Path | None = None) -> list[Path]:
        folder = Path(folder or self.save_folder.text()).expanduser()
        saved = [self.population.save(self.tiles[i].child, folder) for i in self.selected]
        self.message.emit(f"saved {', '.join(p.name for p in saved)} to {folder}")
        return saved

    def select_tile(self, index: int) -> None:
        """Toggle tile ``index`` (0 = the parent); at most two are selected (the older one gives way)."""
        if index in self.selected:
            self.selected.remove(index)
        else:
            self.selected = [*self.selected, index][-2:]
        for t in self.tiles:
            t.set_selected(t.index in self.selected)
        self._enable()

    # ---- engine-thread work
    def _submit(self, name: str, fn) -> None:
        self.engine.submit(name, fn)
        self._enable()

    def _first(self):
        if self.population is None:
            self.population = Population(self.germinal, probabilities=self.rates_probabilities,
                                         psi=self.rates_psi, **self._args)
        return self.population.breed()

    def _undo(self):
        gen = self.population.undo()
        return gen if gen is not None else self.population.breed()

    def _child_index(self, tile: int) -> int:
        return PARENT if tile == 0 else tile - 1

    @Slot(str, object)
    def _done(self, name: str, result) -> None:
        if isinstance(result, BaseException):
            self.message.emit(f"{name}: {result}")
            self.listing.appendPlainText(f"error: {result}")
        elif name == "generation":
            self._show(result)
        elif name == "audition":
            token, mix, conductor, self.port = result
            if token != self._audition:
                self.engine.submit("stopped", conductor.close)
            else:
                self.mix, self.conductor = mix, conductor
                self._pointer_weights()
        self._enable()

    def _show(self, gen) -> None:
        self.generation = gen
        self.selected = []
        self.grid.set_children([gen.parent, *gen.children])
        for t in self.tiles:
            t.clicked.connect(self.select_tile)
            t.playRequested.connect(self.play_alone)
        self.listing.appendPlainText(gen.listing())
        if self.conductor is not None:
            self._start_audition(self.following, None)
        self.generationShown.emit(gen)

    # ---- mutation settings (used by the next generation)
    @property
    def rates_probabilities(self) -> Probabilities:
        return self.rates.probabilities()

    @property
    def rates_psi(self):
        return self.rates.psi_symbols()

    def _rates_changed(self) -> None:
        if self.population is not None:
            self.population.probabilities = self.rates.probabilities()
            self.population.psi = self.rates.psi_symbols()

    # ---- hearing
    def set_audition(self, on: bool = True) -> None:
        """Pointer audition on (the mix follows the pointer over the grid) or off (silence)."""
        self.actions_["audition"].setChecked(bool(on))
        if on:
            self._start_audition(True, None)
        else:
            self.stop_audition()

    def play_alone(self, tile: int) -> None:
        """Hear one child (or the parent, tile 0) alone."""
        self._start_audition(False, tile)

    def stop_audition(self) -> None:
        self.following = False
        self._audition += 1  # a conductor still being made for the old request is closed when it arrives
        self.actions_["audition"].setChecked(False)
        old, self.conductor, self.mix = self.conductor, None, None
        if old is not None:
            self.engine.submit("stopped", old.close)  # closing waits for its thread: not on the GUI thread

    def _start_audition(self, follow: bool, solo: int | None) -> None:
        if self.generation is None:
            return
        self.following = follow
        self._audition += 1
        token = self._audition
        performances = [t.child.phenotype.performance for t in self.tiles]
        old, self.conductor, self.mix = self.conductor, None, None
        self.engine.submit("audition", lambda: (token, *self._make_conductor(old, performances, solo)))
        self._enable()

    def _make_conductor(self, old, performances, solo):
        if old is not None:
            old.close()
        return audition_conductor(performances, solo, self.port, self.output_port)

    def _pointer(self, pos: QPointF) -> None:
        self._last_pointer = pos
        self._pointer_weights()

    def _pointer_weights(self) -> None:
        pos = self._last_pointer
        if self.mix is None or not self.following or pos is None:
            return
        weights = proximity_weights((pos.x(), pos.y()), self.grid.tile_rects())
        if len(weights) == len(self.mix.performances):
            self.mix.set_weights(weights)

    def _browse(self) -> None:
        name = QFileDialog.getExistingDirectory(self, "Save children to", self.save_folder.text())
        if name:
            self.save_folder.setText(name)

    # ---- closing
    def closeEvent(self, event) -> None:  # noqa: N802 - Qt's name
        self.stop_audition()
        self.engine.shutdown(wait=True)
        if self.population is not None:
            self.population.close()
        if self.port is not None:
            self.port.close()
        event.accept()
