"""The players panel: each player's channel and General-MIDI program (by name), mute, solo and volume.

Channel and program belong to the composition (they are exported), so changing them emits
``voicingChanged`` and the window turns it into an undoable edit of the program. Mute and solo go straight
to the engine's mixer and are also saved with the program (``flagsChanged``: the window splices
``mute 1``/``solo 1`` into that player's statement, so the file reopens as it was left and the render
matches what is heard). Volume and pan are monitoring, as on a DAW's mixer, and are not saved.
"""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QColor
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QHeaderView,
    QSlider,
    QSpinBox,
    QTableWidget,
    QTableWidgetItem,
    QWidget,
)

from lsys_studio.music.gm import GM_PROGRAMS

from .engine_bridge import ChannelMix

__all__ = ["PlayersPanel", "COLUMNS", "PLAYER_COLORS", "player_color"]

COLUMNS = ("Player", "Channel", "Program", "Mute", "Solo", "Volume", "Pan")
#: One colour per player, in order of appearance (colour-blind-safe palette, then repeats); the piano
#: roll, the players panel and the evolution window's thumbnails all use it.
PLAYER_COLORS = ("#0072b2", "#e69f00", "#009e73", "#cc79a7", "#d55e00", "#56b4e9", "#8c6d31", "#7f3c8d")


def player_color(index: int) -> QColor:
    return QColor(PLAYER_COLORS[index % len(PLAYER_COLORS)])


class PlayersPanel(QTableWidget):
    """One row per player of the current piece."""

    voicingChanged = Signal(str, int, int)  # player, channel 1-16, program 0-127
    mixChanged = Signal(str, object)  # player, ChannelMix
    flagsChanged = Signal(str, bool, bool)  # player, mute, solo: toggled by the composer (saved in the program)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(0, len(COLUMNS), parent)
        self.setHorizontalHeaderLabels(list(COLUMNS))
        self.verticalHeader().setVisible(False)
        header = self.horizontalHeader()
        for i in range(len(COLUMNS)):
            header.setSectionResizeMode(i, QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(2, QHeaderView.ResizeMode.Stretch)
        self.players: list = []
        self.mix: dict[str, ChannelMix] = {}

    def set_players(self, players: list) -> None:
        """Show ``players`` (PlayerInfo: name, channel, program); keeps the mix of players that stay."""
        self.players = list(players)
        self.mix = {p.name: self.mix.get(p.name, ChannelMix()) for p in self.players}
        self.setRowCount(len(self.players))
        for row, p in enumerate(self.players):
            name = QTableWidgetItem(p.name)
            name.setFlags(name.flags() & ~Qt.ItemFlag.ItemIsEditable)
            name.setForeground(player_color(row))
            self.setItem(row, 0, name)
            channel = QSpinBox()
            channel.setRange(1, 16)
            channel.setValue(p.channel)
            channel.setToolTip("MIDI channel (10 is General MIDI drums)")
            channel.valueChanged.connect(lambda _v, r=row: self._voicing(r))
            self.setCellWidget(row, 1, channel)
            program = QComboBox()
            for number, (gm_name, _cls) in enumerate(GM_PROGRAMS):
                program.addItem(f"{number + 1} {gm_name}", number)
            program.setCurrentIndex(p.program)
            program.currentIndexChanged.connect(lambda _v, r=row: self._voicing(r))
            self.setCellWidget(row, 2, program)
            m = self.mix[p.name]
            for col, value, tip in ((3, m.mute, "Mute this player"), (4, m.solo, "Hear only the soloed players")):
                box = QCheckBox()
                box.setChecked(value)
                box.setToolTip(tip)
                box.toggled.connect(lambda _v, r=row: self._mixed(r))
                self.setCellWidget(row, col, box)
            volume = QSlider(Qt.Orientation.Horizontal)
            volume.setRange(0, 100)
            volume.setValue(round(m.volume * 100))
            volume.setMinimumWidth(90)
            volume.setToolTip("Monitor volume (scales controller 7)")
            volume.valueChanged.connect(lambda _v, r=row: self._mixed(r))
            self.setCellWidget(row, 5, volume)
            pan = QSlider(Qt.Orientation.Horizontal)
            pan.setRange(-100, 100)
            pan.setValue(round(m.pan * 100))
            pan.setMinimumWidth(70)
            pan.setToolTip("Monitor pan: moves the music's own pan (controller 10) left or right; centre = as written")
            pan.valueChanged.connect(lambda _v, r=row: self._mixed(r))
            self.setCellWidget(row, 6, pan)

    def row_of(self, player: str) -> int:
        return next(i for i, p in enumerate(self.players) if p.name == player)

    def _voicing(self, row: int) -> None:
        self.voicingChanged.emit(self.players[row].name, self.cellWidget(row, 1).value(),
                                 self.cellWidget(row, 2).currentData())

    def _mixed(self, row: int) -> None:
        name = self.players[row].name
        before = self.mix.get(name, ChannelMix())
        mix = ChannelMix(self.cellWidget(row, 3).isChecked(), self.cellWidget(row, 4).isChecked(),
                         self.cellWidget(row, 5).value() / 100, self.cellWidget(row, 6).value() / 100)
        self.mix[name] = mix
        self.mixChanged.emit(name, mix)
        if (mix.mute, mix.solo) != (before.mute, before.solo):
            self.flagsChanged.emit(name, mix.mute, mix.solo)

    def set_flags(self, flags: dict[str, tuple[bool, bool]]) -> None:
        """Show the program's stored mute and solo ({player: (mute, solo)}; players not named: neither) and
        send them to the mixer, without treating them as the composer's toggles."""
        for row, p in enumerate(self.players):
            mute, solo = flags.get(p.name, (False, False))
            for col, on in ((3, mute), (4, solo)):
                box = self.cellWidget(row, col)
                if box is not None and box.isChecked() != on:
                    box.blockSignals(True)
                    box.setChecked(on)
                    box.blockSignals(False)
            old = self.mix.get(p.name, ChannelMix())
            if (old.mute, old.solo) != (mute, solo):
                self.mix[p.name] = ChannelMix(mute, solo, old.volume, old.pan)
                self.mixChanged.emit(p.name, self.mix[p.name])
