"""The gene splicer (thesis 9.6.2.1): the program as a tree — the root system, its systems and modules —
with remove, insert, replace, duplicate and drag-and-drop of branches, and a library of systems and
modules from ``grammars/`` and a user folder to splice in.

The widgets are generic over the model-tree adapters of :mod:`lsys_studio.lang.tree_edit`; an edit emits
``edited(new_model, label, new_text)`` — the document's text with only the edited node's characters changed —
and the window makes it one undoable step of the document. A cell's text
opens in a small editor of its own (Figure 9-25) for replacing it.
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QMimeData, Qt, Signal
from PySide6.QtGui import QDrag
from PySide6.QtWidgets import (
    QAbstractItemView,
    QDialog,
    QDialogButtonBox,
    QHBoxLayout,
    QLabel,
    QMessageBox,
    QSplitter,
    QStyle,
    QToolButton,
    QTreeWidget,
    QTreeWidgetItem,
    QVBoxLayout,
    QWidget,
)

from lsys_studio.errors import LSysError, SourceError
from lsys_studio.lang.tree_edit import LSystemAdapter, Node, adapter_for, library_entries

from .editor import SourceEditor
from .worker import Worker

__all__ = ["CellTree", "LibraryPanel", "FragmentDialog", "FRAGMENT_MIME", "library_entries", "splitter_with_library"]

FRAGMENT_MIME = "application/x-lsys-studio-fragment"
_ROLE_NODE = Qt.ItemDataRole.UserRole
_ROLE_TEXT = Qt.ItemDataRole.UserRole + 1
_ICONS = {"system": QStyle.StandardPixmap.SP_DirIcon, "program": QStyle.StandardPixmap.SP_DirIcon,
          "lsystem": QStyle.StandardPixmap.SP_DirIcon, "module": QStyle.StandardPixmap.SP_FileIcon,
          "production": QStyle.StandardPixmap.SP_FileIcon, "axiom": QStyle.StandardPixmap.SP_FileDialogStart,
          "player": QStyle.StandardPixmap.SP_MediaVolume}


def ask_reprint(parent: QWidget, label: str, yes) -> QMessageBox:
    """Ask before an edit re-prints the whole program (the edited part was written by a macro, so it
    cannot be spliced in place): ``yes()`` runs only on the composer's Yes. The box is window-modal and
    does not block (tests answer it through its buttons)."""
    box = QMessageBox(QMessageBox.Icon.Question, label,
                      f"{label}: the edited part is written by a macro (or is not where the text says), so it "
                      "cannot be changed in place. Re-print the whole program? Its comments and blank lines "
                      "would be lost and its macros expanded (Undo brings them back).",
                      QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No, parent)
    box.setDefaultButton(QMessageBox.StandardButton.No)
    box.setWindowModality(Qt.WindowModality.WindowModal)
    box.buttonClicked.connect(lambda b: yes() if box.standardButton(b) == QMessageBox.StandardButton.Yes else None)
    box.open()
    return box


class _Tree(QTreeWidget):
    """A tree whose drops are turned into model edits (nothing moves until the model says so)."""

    dropped = Signal(object, object, str)  # source (Node or fragment text), target Node, where

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setHeaderHidden(True)
        self.setDragEnabled(True)
        self.setAcceptDrops(True)
        self.setDropIndicatorShown(True)
        self.setDragDropMode(QAbstractItemView.DragDropMode.DragDrop)
        self.setDefaultDropAction(Qt.DropAction.MoveAction)
        self.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)

    def mimeData(self, items) -> QMimeData:  # noqa: N802 - Qt's name
        data = super().mimeData(items)
        if items:
            data.setData("application/x-lsys-studio-node", b"1")
        return data

    def dragEnterEvent(self, event) -> None:  # noqa: N802 - Qt's name
        if event.source() is self or event.mimeData().hasFormat(FRAGMENT_MIME):
            event.acceptProposedAction()
            super().dragEnterEvent(event)
        else:
            event.ignore()

    def dragMoveEvent(self, event) -> None:  # noqa: N802 - Qt's name
        super().dragMoveEvent(event)
        if event.source() is self or event.mimeData().hasFormat(FRAGMENT_MIME):
            event.acceptProposedAction()

    def dropEvent(self, event) -> None:  # noqa: N802 - Qt's name
        target_item = self.itemAt(event.position().toPoint())
        target = target_item.data(0, _ROLE_NODE) if target_item is not None else None
        pos = self.dropIndicatorPosition()
        where = {QAbstractItemView.DropIndicatorPosition.AboveItem: "before",
                 QAbstractItemView.DropIndicatorPosition.BelowItem: "after",
                 QAbstractItemView.DropIndicatorPosition.OnItem: "into"}.get(pos, "into")
        if isinstance(target, Node) and where == "into" and not target.container:
            where = "after"
        if event.source() is self:
            source_item = self.currentItem()
            source = source_item.data(0, _ROLE_NODE) if source_item is not None else None
        else:
            source = bytes(event.mimeData().data(FRAGMENT_MIME)).decode("utf-8")
        event.setDropAction(Qt.DropAction.IgnoreAction)
        event.accept()
        if source is not None:
            self.dropped.emit(source, target, where)


class CellTree(QWidget):
    """The program's tree with editing buttons; works for ``.cell`` and ``.lsys`` models alike."""

    edited = Signal(object, str, str)  # new model, undo label, new text
    reprinted = Signal(str)  # an edit had to print the whole program again: what the composer lost
    nodeActivated = Signal(object)  # Node double-clicked: show its text
    nodeSelected = Signal(object)
    failed = Signal(str, object)  # message, SourceError or None

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.model = None
        self.adapter = LSystemAdapter()
        self.root_node: Node | None = None
        self.tree = _Tree()
        self.buttons: dict[str, QToolButton] = {}
        bar = QHBoxLayout()
        bar.setContentsMargins(0, 0, 0, 0)
        for name, icon, tip in (("insert", QStyle.StandardPixmap.SP_FileDialogNewFolder, "Insert after the selection…"),
                                ("replace", QStyle.StandardPixmap.SP_FileDialogDetailedView, "Replace the selection…"),
                                ("duplicate", QStyle.StandardPixmap.SP_FileLinkIcon, "Duplicate the selection"),
                                ("remove", QStyle.StandardPixmap.SP_TrashIcon, "Remove the selection (Del)")):
            b = QToolButton()
            b.setIcon(self.style().standardIcon(icon))
            b.setToolTip(tip)
            b.setText(name.capitalize())
            b.setToolButtonStyle(Qt.ToolButtonStyle.ToolButtonTextBesideIcon)
            b.setAutoRaise(True)
            bar.addWidget(b)
            self.buttons[name] = b
        bar.addStretch(1)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addLayout(bar)
        layout.addWidget(self.tree, 1)
        self.buttons["insert"].clicked.connect(lambda: self.open_fragment_editor("insert"))
        self.buttons["replace"].clicked.connect(lambda: self.open_fragment_editor("replace"))
        self.buttons["duplicate"].clicked.connect(self.duplicate_selected)
        self.buttons["remove"].clicked.connect(self.remove_selected)
        self.tree.itemDoubleClicked.connect(self._double_clicked)
        self.tree.currentItemChanged.connect(self._current_changed)
        self.tree.dropped.connect(self._dropped)
        self._dialog: FragmentDialog | None = None

    # ---- content
    def set_model(self, model) -> None:
        """Show ``model``; expansion and selection are kept where the same paths still exist."""
        selected = self.selected_node()
        expanded = {item.data(0, _ROLE_NODE).path for item in self._items() if item.isExpanded()}
        first = self.model is None
        self.model, self.adapter = model, adapter_for(model)
        self.root_node = self.adapter.tree(model)
        self.tree.clear()
        top = self._item(self.root_node)
        self.tree.addTopLevelItem(top)
        for item in self._items():
            node = item.data(0, _ROLE_NODE)
            item.setExpanded(first or node.path in expanded or len(node.path) < 1)
        if first:
            self.tree.expandAll()
        if selected is not None:
            self.select_path(selected.path)
        self._update_buttons()

    def _item(self, node: Node) -> QTreeWidgetItem:
        item = QTreeWidgetItem([node.label])
        item.setData(0, _ROLE_NODE, node)
        item.setIcon(0, self.style().standardIcon(_ICONS.get(node.kind, QStyle.StandardPixmap.SP_FileIcon)))
        item.setToolTip(0, node.tooltip or node.label)
        flags = item.flags() | Qt.ItemFlag.ItemIsDropEnabled
        if node.removable:
            flags |= Qt.ItemFlag.ItemIsDragEnabled
        else:
            flags &= ~Qt.ItemFlag.ItemIsDragEnabled
        item.setFlags(flags)
        for child in node.children:
            item.addChild(self._item(child))
        return item

    def _items(self):
        stack = [self.tree.topLevelItem(i) for i in range(self.tree.topLevelItemCount())]
        while stack:
            item = stack.pop()
            yield item
            stack.extend(item.child(i) for i in range(item.childCount()))

    def item_for(self, path: tuple) -> QTreeWidgetItem | None:
        return next((i for i in self._items() if i.data(0, _ROLE_NODE).path == tuple(path)), None)

    def select_path(self, path: tuple | None) -> bool:
        item = self.item_for(path) if path is not None else None
        if item is None:
            return False
        self.tree.setCurrentItem(item)
        self.tree.scrollToItem(item)
        return True

    def select_source(self, source: str | None) -> bool:
        """Select the node a note's ``source`` names (piano-roll click); False when none matches."""
        if self.model is None:
            return False
        return self.select_path(self.adapter.find_source(self.model, source))

    def selected_node(self) -> Node | None:
        item = self.tree.currentItem()
        return item.data(0, _ROLE_NODE) if item is not None else None

    def labels(self) -> list[str]:
        """Every node's label, depth first (what the composer sees)."""
        return [i.text(0) for i in self._items()]

    # ---- edits
    def _apply(self, label: str, edit) -> bool:
        if self.model is None:
            return False
        try:
            new = edit()
        except SourceError as exc:
            self.failed.emit(f"{label}: the result is not a valid program", exc)
            return False
        except (LSysError, ValueError, IndexError, StopIteration) as exc:
            self.failed.emit(f"{label}: {exc}", None)
            return False
        self._emit(new, label)
        return True

    def _emit(self, edit, label: str) -> None:
        if not edit.reprinted:
            self.edited.emit(edit.model, label, edit.text)
            return

        def yes() -> None:
            self.reprinted.emit(f"{label}: the program was re-printed: comments were lost and macros expanded")
            self.edited.emit(edit.model, label, edit.text)
        self.reprint_box = ask_reprint(self, label, yes)

    def remove_selected(self) -> bool:
        node = self.selected_node()
        if node is None or not node.removable:
            return False
        # structural: removing a cell others name leaves the program with errors (marked in the editor)
        # until the composer splices something in its place, as deleting text would
        return self._apply(f"Remove {node.kind} {node.name}",
                           lambda: self.adapter.remove(self.model, node.path, check=False))

    def duplicate_selected(self) -> bool:
        node = self.selected_node()
        if node is None or not node.removable:
            return False
        return self._apply(f"Duplicate {node.kind} {node.name}",
                           lambda: self.adapter.duplicate(self.model, node.path))

    def insert_text(self, text: str, where: str = "after", anchor: Node | None = None) -> bool:
        """Splice program text after (before, into) ``anchor`` (default: the selection, else the root)."""
        node = anchor or self.selected_node() or self.root_node
        if node is None:
            return False
        if not node.path:
            where = "into"
        return self._apply("Insert", lambda: self.adapter.insert(self.model, node.path, text, where))

    def replace_selected(self, text: str) -> bool:
        node = self.selected_node()
        if node is None or not node.path:
            return False
        return self._apply(f"Replace {node.kind} {node.name}",
                           lambda: self.adapter.replace(self.model, node.path, text))

    def move(self, node: Node, target: Node, where: str) -> bool:
        if node.path == target.path:
            return False
        return self._apply(f"Move {node.kind} {node.name}",
                           lambda: self.adapter.move(self.model, node.path, target.path, where))

    def _dropped(self, source, target, where: str) -> None:
        target = target or self.root_node
        if isinstance(source, Node):
            self.move(source, target, where)
        else:
            self.insert_text(str(source), where if target.path else "into", target)

    # ---- the cell editor (Figure 9-25)
    def open_fragment_editor(self, mode: str) -> FragmentDialog | None:
        node = self.selected_node()
        if self.model is None or (mode == "replace" and (node is None or not node.path)):
            return None
        text = self.adapter.source_of(self.model, node.path) if mode == "replace" else ""
        title = f"Replace {node.kind} {node.name}" if mode == "replace" else "Insert after the selection"

        def apply(fragment: str):
            try:
                if mode == "replace":
                    new = self.adapter.replace(self.model, node.path, fragment)
                else:
                    anchor = node or self.root_node
                    new = self.adapter.insert(self.model, anchor.path, fragment, "into" if not anchor.path else "after")
            except SourceError as exc:
                return exc
            self._emit(new, title)
            return None

        self._dialog = FragmentDialog(title, text, self.adapter.kind, apply, self)
        self._dialog.show()
        return self._dialog

    # ---- signals
    def _double_clicked(self, item: QTreeWidgetItem, _column: int) -> None:
        self.nodeActivated.emit(item.data(0, _ROLE_NODE))

    def _current_changed(self, current, _previous) -> None:
        self._update_buttons()
        if current is not None:
            self.nodeSelected.emit(current.data(0, _ROLE_NODE))

    def _update_buttons(self) -> None:
        node = self.selected_node()
        can = node is not None and node.removable
        self.buttons["remove"].setEnabled(can)
        self.buttons["duplicate"].setEnabled(can)
        self.buttons["replace"].setEnabled(node is not None and bool(node.path))
        self.buttons["insert"].setEnabled(self.model is not None)


class FragmentDialog(QDialog):
    """Edits one cell's (or production's) text; OK splices it in, or marks what is wrong and stays open."""

    def __init__(self, title: str, text: str, kind: str, apply, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle(title)
        self.apply = apply
        self.editor = SourceEditor(kind)
        self.editor.setPlainText(text)
        self.editor.setMinimumSize(520, 260)
        self.error = QLabel()
        self.error.setStyleSheet("color:#c62828;")
        self.error.setWordWrap(True)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel)
        buttons.accepted.connect(self.try_accept)
        buttons.rejected.connect(self.reject)
        layout = QVBoxLayout(self)
        layout.addWidget(self.editor, 1)
        layout.addWidget(self.error)
        layout.addWidget(buttons)

    def try_accept(self) -> bool:
        problem = self.apply(self.editor.toPlainText())
        if problem is None:
            self.accept()
            return True
        inside = [d for d in problem.diagnostics if d.file == "fragment"]
        self.editor.set_diagnostics(inside)
        self.error.setText("\n".join(f"{d.line}:{d.column}: {d.message}" if d.file == "fragment"
                                     else d.message for d in problem.diagnostics))
        return False


# ---------------------------------------------------------------- the library


_LIBRARY_CACHE: dict[tuple, list] = {}


def _library_key(folders: list[Path]) -> tuple:
    """The folders and the names and modification times of their programs: a change reloads."""
    out = []
    for folder in folders:
        if folder.is_dir():
            out.append((str(folder), tuple((p.name, p.stat().st_mtime_ns) for p in sorted(folder.iterdir())
                                           if p.suffix in (".cell", ".lsys"))))
    return tuple(out)


class LibraryPanel(QWidget):
    """Systems and modules of other programs, to drag onto the tree (or splice with the button)."""

    spliceRequested = Signal(str)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.tree = QTreeWidget()
        self.tree.setHeaderHidden(True)
        self.tree.setDragEnabled(True)
        self.tree.setDragDropMode(QAbstractItemView.DragDropMode.DragOnly)
        self.tree.startDrag = self._start_drag  # type: ignore[method-assign]
        self.splice_button = QToolButton()
        self.splice_button.setText("Splice in")
        self.splice_button.setToolTip("Insert the chosen system, module or production after the tree's selection "
                                      "(or drag it onto the tree)")
        self.splice_button.setToolButtonStyle(Qt.ToolButtonStyle.ToolButtonTextOnly)
        self.splice_button.clicked.connect(self._splice)
        self.status = QLabel("loading library…")
        self.status.setWordWrap(True)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addWidget(self.tree, 1)
        row = QHBoxLayout()
        row.addWidget(self.status, 1)
        row.addWidget(self.splice_button)
        layout.addLayout(row)
        self._loader = Worker("library", self, shared=True)  # one library thread for every window
        self._loader.done.connect(self._loaded)
        self.folders: list[Path] = []

    def load(self, folders: list[Path]) -> None:
        """Read the folders' programs in the library's worker thread (once per process and state of the
        files) and show them when parsed."""
        self.folders = [Path(f) for f in folders if f]
        key = _library_key(self.folders)
        cached = _LIBRARY_CACHE.get(key)
        if cached is not None:
            self._fill(cached)
            return
        self.status.setText("loading library…")
        folders = list(self.folders)

        def work() -> list:
            entries = _LIBRARY_CACHE.get(key)
            if entries is None:
                entries = _LIBRARY_CACHE[key] = library_entries(folders)
            return entries

        self._loader.submit("library", work)

    def _loaded(self, _name: str, entries) -> None:
        if isinstance(entries, BaseException):
            self.status.setText(f"cannot read the library: {entries}")
            return
        self._fill(entries)

    def _fill(self, entries: list) -> None:
        self.tree.clear()
        groups: dict[str, QTreeWidgetItem] = {}
        count = 0
        for folder, name, parts in entries:
            group = groups.get(folder)
            if group is None:
                group = groups[folder] = QTreeWidgetItem([f"{folder}/"])
                group.setIcon(0, self.style().standardIcon(QStyle.StandardPixmap.SP_DirIcon))
                self.tree.addTopLevelItem(group)
            file_item = QTreeWidgetItem([name])
            group.addChild(file_item)
            for kind, label, text in parts:
                child = QTreeWidgetItem([label])
                child.setData(0, _ROLE_TEXT, text)
                child.setToolTip(0, text)
                child.setIcon(0, self.style().standardIcon(_ICONS.get(kind, QStyle.StandardPixmap.SP_FileIcon)))
                file_item.addChild(child)
                count += 1
            group.setExpanded(True)
        self.status.setText(f"{count} parts of {len(entries)} programs")
        self.status.setToolTip(f"{count} systems, modules and productions in {len(entries)} programs of "
                               + ", ".join(str(f) for f in self.folders))

    def fragment(self) -> str | None:
        item = self.tree.currentItem()
        return item.data(0, _ROLE_TEXT) if item is not None else None

    def _splice(self) -> None:
        text = self.fragment()
        if text:
            self.spliceRequested.emit(text)

    def _start_drag(self, _actions) -> None:
        text = self.fragment()
        if not text:
            return
        data = QMimeData()
        data.setData(FRAGMENT_MIME, text.encode("utf-8"))
        data.setText(text)
        drag = QDrag(self.tree)
        drag.setMimeData(data)
        drag.exec(Qt.DropAction.CopyAction)


def splitter_with_library(tree: CellTree, library: LibraryPanel) -> QSplitter:
    """The tree above its library, as the gene splicer lays them out."""
    split = QSplitter(Qt.Orientation.Vertical)
    split.addWidget(tree)
    split.addWidget(library)
    split.setStretchFactor(0, 3)
    split.setStretchFactor(1, 2)
    return split
