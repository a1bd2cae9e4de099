"""The messages panel: program diagnostics, engine warnings and errors, in one list.

Diagnostics of the current text replace each other as the composer types (origin "check"); engine
messages (origin "engine") accumulate, newest last, up to a limit. Double-clicking a message that has
a place in the program emits ``locate(line, column, length)``.
"""

from __future__ import annotations

import time

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QColor
from PySide6.QtWidgets import QHeaderView, QTreeWidget, QTreeWidgetItem, QWidget

from lsys_studio.errors import Diagnostic

__all__ = ["MessagesPanel", "MAX_ENGINE_MESSAGES"]

MAX_ENGINE_MESSAGES = 500
_COLORS = {"error": "#c62828", "warning": "#b26a00", "info": "#37474f"}


class MessagesPanel(QTreeWidget):
    """A list of (severity, where, message) rows."""

    locate = Signal(int, int, int)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setColumnCount(3)
        self.setHeaderLabels(["", "where", "message"])
        self.setRootIsDecorated(False)
        self.setUniformRowHeights(True)
        self.setAlternatingRowColors(True)
        header = self.header()
        header.setSectionResizeMode(0, QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(1, QHeaderView.ResizeMode.ResizeToContents)
        header.setStretchLastSection(True)
        self.itemDoubleClicked.connect(self._double_clicked)

    def set_diagnostics(self, diagnostics: list[Diagnostic]) -> None:
        """Replace the program's diagnostics (errors and warnings of the latest check)."""
        for i in reversed(range(self.topLevelItemCount())):
            if self.topLevelItem(i).data(0, Qt.ItemDataRole.UserRole + 1) == "check":
                self.takeTopLevelItem(i)
        for index, d in enumerate(diagnostics):
            self.insertTopLevelItem(index, self._item(d.severity, f"{_short(d.file)}:{d.line}:{d.column}",
                                                      d.message, "check", d))

    def add(self, severity: str, text: str, diagnostic: Diagnostic | None = None) -> None:
        """An engine message (warning, error, info)."""
        where = (f"{_short(diagnostic.file)}:{diagnostic.line}:{diagnostic.column}" if diagnostic is not None
                 else time.strftime("%H:%M:%S"))
        self.addTopLevelItem(self._item(severity, where, text, "engine", diagnostic))
        engine = [i for i in range(self.topLevelItemCount())
                  if self.topLevelItem(i).data(0, Qt.ItemDataRole.UserRole + 1) == "engine"]
        for i in reversed(engine[:-MAX_ENGINE_MESSAGES]):
            self.takeTopLevelItem(i)
        self.scrollToBottom()

    def rows(self) -> list[tuple[str, str, str]]:
        """(severity, where, message) of every row, top to bottom."""
        return [(self.topLevelItem(i).text(0), self.topLevelItem(i).text(1), self.topLevelItem(i).text(2))
                for i in range(self.topLevelItemCount())]

    def _item(self, severity: str, where: str, text: str, origin: str, d: Diagnostic | None) -> QTreeWidgetItem:
        item = QTreeWidgetItem([severity, where, text])
        item.setForeground(0, QColor(_COLORS.get(severity, "#37474f")))
        item.setData(0, Qt.ItemDataRole.UserRole, d)
        item.setData(0, Qt.ItemDataRole.UserRole + 1, origin)
        item.setToolTip(2, d.format() if d is not None else text)
        return item

    def _double_clicked(self, item: QTreeWidgetItem, _column: int) -> None:
        d = item.data(0, Qt.ItemDataRole.UserRole)
        if isinstance(d, Diagnostic) and d.line > 0:
            self.locate.emit(d.line, d.column, d.length)


def _short(file: str) -> str:
    return file.rsplit("/", 1)[-1]
