"""The strip of live controls (thesis 11.8): one slider for each name the program binds to a live input.

A slider shows the name's value (its default first); a controller moving on the live input moves it too
(``show_values``, fed by the bridge's ``liveMoved``), and with no controller connected the mouse moves it:
``moved(name, value)`` goes to the bridge, which hands it to the playing development from its next step.
A ``notes()`` binding has no slider: it says which notes it listens to. The strip hides when nothing is bound.
"""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import QHBoxLayout, QLabel, QSlider, QVBoxLayout, QWidget

from lsys_studio.music.live import LIVE_SOURCES, LiveBinding

__all__ = ["LiveStrip", "STEPS"]

STEPS = 1000  # slider positions over a name's range


class LiveStrip(QWidget):
    """Sliders for the program's live names (module docstring)."""

    moved = Signal(str, float)  # name, value: the composer moved a slider

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._layout = QHBoxLayout(self)
        self._layout.setContentsMargins(4, 2, 4, 2)
        self.sliders: dict[str, QSlider] = {}
        self.labels: dict[str, QLabel] = {}
        self.bindings: dict[str, LiveBinding] = {}
        self._quiet = False
        self.setVisible(False)

    def set_bindings(self, bindings: list[LiveBinding], values: dict[str, float] | None = None) -> None:
        """One control per binding (kept values where a name stays bound)."""
        while self._layout.count():
            item = self._layout.takeAt(0)
            if item.widget() is not None:
                item.widget().deleteLater()
        self.sliders, self.labels, self.bindings = {}, {}, {b.name: b for b in bindings}
        for b in bindings:
            box = QWidget()
            column = QVBoxLayout(box)
            column.setContentsMargins(2, 0, 2, 0)
            label = QLabel()
            label.setToolTip(f"{b.text()}  ({LIVE_SOURCES[b.source]})")
            column.addWidget(label)
            self.labels[b.name] = label
            if b.source != "notes":
                slider = QSlider(Qt.Orientation.Horizontal)
                slider.setRange(0, STEPS)
                slider.setMinimumWidth(110)
                slider.setToolTip(label.toolTip())
                slider.valueChanged.connect(lambda pos, name=b.name: self._slid(name, pos))
                column.addWidget(slider)
                self.sliders[b.name] = slider
            self._layout.addWidget(box)
            self._show(b.name, (values or {}).get(b.name, b.default))
        self._layout.addStretch(1)
        self.setVisible(bool(bindings))

    def value(self, name: str) -> float:
        """The value a slider stands at."""
        b = self.bindings[name]
        return b.low + (b.high - b.low) * self.sliders[name].value() / STEPS

    def show_values(self, values: dict[str, float]) -> None:
        """A controller moved these names: the sliders follow (without echoing back)."""
        for name, value in values.items():
            if name in self.sliders:
                self._show(name, value)

    def _show(self, name: str, value: float) -> None:
        b = self.bindings[name]
        if name in self.sliders:
            span = b.high - b.low
            pos = 0 if span == 0 else round((value - b.low) / span * STEPS)
            self._quiet = True
            try:
                self.sliders[name].setValue(max(0, min(STEPS, pos)))
            finally:
                self._quiet = False
            self.labels[name].setText(f"{name} = {value:.3g}")
        else:
            where = f" (channel {b.channel})" if b.channel is not None else ""
            self.labels[name].setText(f"{name}: the notes played{where}")

    def _slid(self, name: str, _pos: int) -> None:
        value = self.value(name)
        self.labels[name].setText(f"{name} = {value:.3g}")
        if not self._quiet:
            self.moved.emit(name, value)
