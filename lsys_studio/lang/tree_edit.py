"""Model-tree adapters: a program model seen as a tree of nodes, and edits that make a new model.

The studio's gene splicer (``ui/cell_tree.py``) is generic over these; they know no GUI. ``.cell`` programs are systems holding
modules and systems (thesis 9.2); ``.lsys`` programs are the axiom, productions, ``lsystem`` blocks and
players. An edit (an :class:`Edit`) changes only the edited node's characters of the composer's text
(:mod:`lsys_studio.lang.source_splice`) and parses the result again, so a tree edit and the same edit typed in the editor
give the same model, and a fragment that does not fit is refused with its diagnostics (lines counted
within the fragment). The ``_Printed*`` classes make the new program with the language printer instead:
the fallback for a node written by a macro, whose ``Edit`` says ``reprinted``.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from pathlib import Path

from lsys_studio.errors import Diagnostic, LSysError, SourceError
from lsys_studio.lang.cell_model import CellProgram, ModuleDef, SystemDef, cells_text
from lsys_studio.lang.loader import kind_of_file, parse_program
from lsys_studio.lang.lsystem_model import LSystem, ModuleTemplate, Pattern, PlayerSpec, Production, word_text
from lsys_studio.lang.program import Program
from lsys_studio.lang.source_splice import (
    Edit,
    Splice,
    SpliceError,
    apply_edits,
    before_close,
    cut,
    node_source,
    option_splices,
    option_text,
    put,
    substitute,
)
from lsys_studio.music.gm import GM_PROGRAMS

__all__ = ["Node", "SpliceError", "LSystemAdapter", "CellAdapter", "Edit", "adapter_for", "library_entries",
           "voice_edit"]

SENTINEL = "lsysStudioSplice"


@dataclass(frozen=True)
class Node:
    """One box of the tree: ``kind`` (program, system, module, axiom, production, lsystem, player)."""

    kind: str
    name: str
    label: str
    path: tuple
    line: int = 0
    column: int = 0
    children: tuple[Node, ...] = ()
    container: bool = False  # other nodes can be put into it
    removable: bool = True
    tooltip: str = ""

    def walk(self):
        yield self
        for c in self.children:
            yield from c.walk()

    def find(self, path: tuple) -> Node | None:
        return next((n for n in self.walk() if n.path == path), None)


def _splice(model, text: str, fragment: str, kind: str) -> object:
    """Parse ``text`` (a printed program holding one SENTINEL line or block) with ``fragment`` in its place."""
    lines = text.splitlines()
    at = next(i for i, line in enumerate(lines) if SENTINEL in line)
    indent = re.match(r"\s*", lines[at]).group(0)
    end = at
    if lines[at].rstrip().endswith("{"):  # a block sentinel: up to its closing brace
        end = next(j for j in range(at + 1, len(lines)) if lines[j].startswith(indent + "}"))
    body = [indent + ln if ln.strip() else ln for ln in fragment.strip("\n").splitlines()]
    new = lines[:at] + body + lines[end + 1:]
    try:
        return parse_program("\n".join(new) + "\n", kind, model.name, model.folder)
    except SourceError as exc:
        first, count = at + 1, len(body)
        diags = []
        for d in exc.diagnostics:
            if first <= d.line < first + count:
                d = dataclasses.replace(d, line=d.line - at, column=max(1, d.column - len(indent)),
                                        file="fragment")
            diags.append(d)
        raise SpliceError(diags) from None


def _reparse(model: Program):
    try:
        return parse_program(model.to_text(), model.kind, model.name, model.folder)
    except SourceError as exc:
        raise SpliceError(list(exc.diagnostics)) from None


def _fragment_kind(fragment: str) -> str:
    head = fragment.lstrip().split(None, 1)[0] if fragment.strip() else ""
    head = head.split("{")[0]
    return {"lsystem": "lsystem", "player": "player", "axiom": "axiom"}.get(head, "production")


class _PrintedLSystem:
    """``.lsys``: program → axiom, productions, lsystem blocks (→ their axiom and productions), players."""

    kind = "lsys"

    def tree(self, model) -> Node:
        return Node("program", Path(model.name).name, Path(model.name).name, (),
                    children=self._children(model, ()), container=True, removable=False,
                    tooltip="the whole program")

    def _children(self, m, base: tuple) -> tuple[Node, ...]:
        out = []
        if m.axiom:
            first = m.axiom[0]
            out.append(Node("axiom", "axiom", f"axiom: {word_text(m.axiom)}", (*base, ("axiom", 0)),
                            first.line, first.column, removable=False))
        for i, p in enumerate(m.productions):
            out.append(Node("production", p.strict.name, p.to_text(), (*base, ("production", i)), p.line,
                            p.column, tooltip=f"production {i + 1} of {m.name if not base else base[-1]}"))
        if not base:
            for j, (name, block) in enumerate(m.systems):
                path = (("lsystem", j),)
                line = min((p.line for p in block.productions if p.line), default=0)
                out.append(Node("lsystem", name, f"lsystem {name}", path, max(line - 1, 0), 1,
                                self._children(block, path), container=True))
            for k, p in enumerate(m.players):
                out.append(Node("player", p.name, p.to_text(), (("player", k),), p.line, p.column))
        return tuple(out)

    # ---- reading
    def _owner(self, model, path: tuple):
        """(container model, setter(new container) -> new program) for the node list ``path`` is in."""
        if path and path[0][0] == "lsystem" and len(path) > 1:
            j = path[0][1]
            name, block = model.systems[j]

            def put(new_block):
                systems = list(model.systems)
                systems[j] = (name, new_block)
                return model.with_changes(systems=tuple(systems))
            return block, put
        return model, lambda new: new

    def text_of(self, model, path: tuple) -> str:
        if not path:
            return model.to_text()
        owner, _put = self._owner(model, path)
        kind, i = path[-1]
        if kind == "axiom":
            return f"axiom: {word_text(owner.axiom)};"
        if kind == "production":
            return owner.productions[i].to_text()
        if kind == "player":
            return model.players[i].to_text()
        name, block = model.systems[i]
        return LSystem(axiom=(), systems=((name, block),), settings=model.settings, seed=model.seed).to_text()

    # ---- editing
    def remove(self, model, path: tuple, *, check: bool = True):
        owner, put = self._owner(model, path)
        kind, i = path[-1]
        if kind == "production":
            new = put(owner.with_changes(productions=owner.productions[:i] + owner.productions[i + 1:]))
        elif kind == "player":
            new = model.with_changes(players=model.players[:i] + model.players[i + 1:])
        elif kind == "lsystem":
            new = model.with_changes(systems=model.systems[:i] + model.systems[i + 1:])
        else:
            raise SpliceError(Diagnostic(f"the {kind} cannot be removed", model.name))
        return _reparse(new) if check else new

    def insert(self, model, anchor: tuple, fragment: str, where: str = "after"):
        """Put ``fragment`` (statements) before/after the node at ``anchor``, or into it (a container)."""
        fkind = _fragment_kind(fragment)
        sentinel_p = Production(Pattern(SENTINEL), ())
        if fkind == "lsystem":
            j = len(model.systems)
            if anchor and anchor[0][0] == "lsystem" and len(anchor) == 1 and where != "into":
                j = anchor[0][1] + (where == "after")
            systems = list(model.systems)
            systems.insert(j, (SENTINEL, LSystem(axiom=(), productions=(sentinel_p,))))
            return _splice(model, model.with_changes(systems=tuple(systems)).to_text(), fragment, "lsys")
        if fkind == "player":
            k = len(model.players)
            if anchor and anchor[-1][0] == "player" and where != "into":
                k = anchor[-1][1] + (where == "after")
            players = list(model.players)
            players.insert(k, PlayerSpec(SENTINEL))
            return _splice(model, model.with_changes(players=tuple(players)).to_text(), fragment, "lsys")
        if fkind == "axiom" and anchor and anchor[-1][0] == "axiom":
            return self.replace(model, anchor, fragment)
        if where == "into" or not anchor or anchor[-1][0] not in ("production", "axiom"):
            container = anchor if (anchor and anchor[-1][0] == "lsystem") else ()
            owner, put = self._owner(model, (*container, ("production", 0)))
            i = len(owner.productions)
        else:
            owner, put = self._owner(model, anchor)
            kind, i = anchor[-1]
            i = 0 if kind == "axiom" else i + (where == "after")
        productions = list(owner.productions)
        productions.insert(i, sentinel_p)
        return _splice(model, put(owner.with_changes(productions=tuple(productions))).to_text(), fragment, "lsys")

    def replace(self, model, path: tuple, fragment: str):
        owner, put = self._owner(model, path)
        kind, i = path[-1]
        if kind == "axiom":
            marked = put(owner.with_changes(axiom=(ModuleTemplate(SENTINEL),))).to_text()
            marked = re.sub(rf"^(\s*)axiom: {SENTINEL};", rf"\g<1>{SENTINEL}", marked, flags=re.M)
            return _splice(model, marked, fragment, "lsys")
        removed = self.remove(model, path, check=False)
        siblings = [n for n in self.tree(removed).walk() if n.path[:-1] == path[:-1] and n.kind == kind]
        if i > 0 and siblings:
            return self.insert(removed, (*path[:-1], (kind, i - 1)), fragment, "after")
        if siblings:
            return self.insert(removed, (*path[:-1], (kind, 0)), fragment, "before")
        return self.insert(removed, path[:-1], fragment, "into")

    def _source(self, model, path: tuple) -> str:
        """The node's text to copy: printed here; the program's own text in :class:`LSystemAdapter`."""
        return self.text_of(model, path)

    def duplicate(self, model, path: tuple):
        text = self._source(model, path)
        kind, i = path[-1]
        if kind == "lsystem":
            name = model.systems[i][0]
            text = re.sub(rf"\blsystem {re.escape(name)}\b", f"lsystem {_unique(name, [n for n, _ in model.systems])}",
                          text, count=1)
        if kind == "player":
            name = model.players[i].name
            text = re.sub(rf"\bplayer {re.escape(name)}\b", f"player {_unique(name, [p.name for p in model.players])}",
                          text, count=1)
        return self.insert(model, path, text, "after")

    def move(self, model, path: tuple, anchor: tuple, where: str):
        if anchor[:len(path)] == path:
            raise SpliceError(Diagnostic("a node cannot be moved into itself", model.name))
        text = self.text_of(model, path)
        removed = self.remove(model, path, check=False)
        return self.insert(removed, _shift(anchor, path), text, where)

    def find_source(self, model, source: str | None) -> tuple | None:
        """The node a note's provenance names (the production or axiom at ``· line N``, see
        :mod:`lsys_studio.develop.provenance`, or a predecessor name)."""
        if not source:
            return None
        m = re.search(r"(?:^|· )line (\d+)", source)
        block = re.match(r"(?!axiom:)([A-Za-z_]\w*): ", source)  # "motif: ..." names an lsystem block's maker
        kind = "axiom" if source[block.end() if block else 0:].startswith("axiom:") else "production"
        root = self.tree(model)
        within = next((n for n in root.children if n.kind == "lsystem" and block and n.name == block.group(1)), root)
        for node in within.walk():  # the kind too: an axiom and a production may share a line
            if m and node.line == int(m.group(1)) and node.kind == kind:
                return node.path
        for node in root.walk():
            if node.kind in ("production", "lsystem", "player") and node.name == source:
                return node.path
        return None


def _shift(anchor: tuple, removed: tuple) -> tuple:
    """``anchor`` after the node at ``removed`` left its list (same list, later index: one less)."""
    n = len(removed)
    if len(anchor) >= n and anchor[:n - 1] == removed[:n - 1]:
        a, r = anchor[n - 1], removed[n - 1]
        same = (a[0] == r[0]) if isinstance(a, tuple) else True
        ai = a[1] if isinstance(a, tuple) else a
        ri = r[1] if isinstance(r, tuple) else r
        if same and ai > ri:
            step = (a[0], ai - 1) if isinstance(a, tuple) else ai - 1
            return (*anchor[:n - 1], step, *anchor[n:])
    return anchor


def _unique(name: str, taken) -> str:
    k = 2
    while f"{name}_{k}" in taken:
        k += 1
    return f"{name}_{k}"


class _PrintedCell:
    """``.cell``: the root system → its systems and modules, nested as the program nests them."""

    kind = "cell"

    def tree(self, model) -> Node:
        root = model.root
        return Node("system", "root", f"root system ({Path(model.name).name})", (),
                    children=self._children(root, ()), container=True, removable=False,
                    tooltip="the root system: its pool holds the top-level system")

    def _children(self, system, base: tuple) -> tuple[Node, ...]:
        out = []
        for i, item in enumerate(system.items):
            if not isinstance(item, ModuleDef | SystemDef):
                continue
            params = ", ".join(p.name for p in item.params)
            label = f"{item.kind} {item.name}({params})" if item.params else f"{item.kind} {item.name}"
            if isinstance(item, SystemDef):
                tip = f"axiom: {cells_text(item.axiom)}" if item.axiom else "system"
                out.append(Node("system", item.name, label, (*base, i), item.line, item.column,
                                self._children(item, (*base, i)), container=True, tooltip=tip))
            else:
                tip = f"{len(item.rules)} rules, {len(item.geom)} geom commands"
                out.append(Node("module", item.name, label, (*base, i), item.line, item.column, tooltip=tip))
        return tuple(out)

    def _item(self, model, path: tuple):
        node = model.root
        for i in path:
            node = node.items[i]
        return node

    def _with_items(self, model, parent_path: tuple, items: tuple):
        """A new program whose system at ``parent_path`` holds ``items``."""
        def rebuild(system, rest: tuple):
            if not rest:
                return dataclasses.replace(system, items=items)
            i = rest[0]
            new_items = list(system.items)
            new_items[i] = rebuild(system.items[i], rest[1:])
            return dataclasses.replace(system, items=tuple(new_items))
        return dataclasses.replace(model, root=rebuild(model.root, parent_path))

    def text_of(self, model, path: tuple) -> str:
        if not path:
            return model.to_text()
        item = self._item(model, path)
        return CellProgram(SystemDef("root", items=(item,))).to_text()

    def remove(self, model, path: tuple, *, check: bool = True):
        if not path:
            raise SpliceError(Diagnostic("the root system cannot be removed", model.name))
        parent = self._item(model, path[:-1])
        items = parent.items[:path[-1]] + parent.items[path[-1] + 1:]
        new = self._with_items(model, path[:-1], items)
        return _reparse(new) if check else new

    def insert(self, model, anchor: tuple, fragment: str, where: str = "after"):
        if where == "into" or not anchor:
            parent_path = anchor
            index = len(self._item(model, anchor).items)
        else:
            parent_path, index = anchor[:-1], anchor[-1] + (where == "after")
        parent = self._item(model, parent_path)
        items = list(parent.items)
        items.insert(index, ModuleDef(SENTINEL))
        return _splice(model, self._with_items(model, parent_path, tuple(items)).to_text(), fragment, "cell")

    def replace(self, model, path: tuple, fragment: str):
        parent = self._item(model, path[:-1])
        items = list(parent.items)
        items[path[-1]] = ModuleDef(SENTINEL)
        return _splice(model, self._with_items(model, path[:-1], tuple(items)).to_text(), fragment, "cell")

    def duplicate(self, model, path: tuple):
        item = self._item(model, path)
        parent = self._item(model, path[:-1])
        taken = [getattr(i, "name", "") for i in parent.items]
        copy = dataclasses.replace(item, name=_unique(item.name, taken))
        return self.insert(model, path, CellProgram(SystemDef("root", items=(copy,))).to_text(), "after")

    def move(self, model, path: tuple, anchor: tuple, where: str):
        if anchor[:len(path)] == path:
            raise SpliceError(Diagnostic("a system cannot be moved into itself", model.name))
        text = self.text_of(model, path)
        removed = self.remove(model, path, check=False)
        return self.insert(removed, _shift(anchor, path), text, where)

    def find_source(self, model, source: str | None) -> tuple | None:
        """The node a note's provenance names: ``sonata::exposition::A`` or a bare cell name."""
        if not source:
            return None
        parts = [p for p in re.split(r"::|/|\.", source.split(" ")[0]) if p]
        tree = self.tree(model)
        best = None
        for node in tree.walk():
            if parts and node.name == parts[-1]:
                best = node.path
                names = [tree.find(node.path[:k]).name for k in range(1, len(node.path) + 1)]
                if names[-len(parts):] == parts:
                    return node.path
        return best


class LSystemAdapter(_PrintedLSystem):
    """``.lsys`` tree edits as splices of the program's own text (see :mod:`.source_splice`)."""

    def _span(self, model, path: tuple) -> tuple:
        owner, _put = self._owner(model, path)
        kind, i = path[-1]
        if kind == "axiom":
            return owner.axiom_span
        if kind == "production":
            return owner.productions[i].span
        if kind == "player":
            return model.players[i].span
        return model.systems[i][1].span

    def _source(self, model, path: tuple) -> str:
        span = self._span(model, path) if model.source_text else ()
        return node_source(model.source_text, span) if span else self.text_of(model, path)

    def _place(self, model, anchor: tuple, fragment: str, where: str) -> Splice | None:
        """Where ``insert`` puts ``fragment`` in the text, as the printer would order it; None: not found."""
        text, fkind = model.source_text, _fragment_kind(fragment)
        if fkind in ("lsystem", "player"):
            if anchor and anchor[-1][0] == fkind and len(anchor) == 1 and where != "into":
                span = self._span(model, anchor)
                return put(text, span, fragment, where) if span else None
            blocks = [b.span for _n, b in model.systems]
            players = [p.span for p in model.players]
            if not all(blocks + players):
                return None
            if fkind == "lsystem" and blocks:
                return put(text, blocks[-1], fragment, "after")
            if fkind == "lsystem" and players:
                return put(text, players[0], fragment, "before")
            if fkind == "player" and players:
                return put(text, players[-1], fragment, "after")
            return put(text, None, fragment, "after")
        if where == "into" or not anchor or anchor[-1][0] not in ("production", "axiom"):
            container = anchor if (anchor and anchor[-1][0] == "lsystem") else ()
            owner, _put = self._owner(model, (*container, ("production", 0)))
            spans = [p.span for p in owner.productions] or [owner.axiom_span]
            return put(text, spans[-1], fragment, "after") if all(spans) else None
        span = self._span(model, anchor)
        if not span:
            return None
        return put(text, span, fragment, "after" if anchor[-1][0] == "axiom" else where)

    def _edit(self, model, path, splices, fallback, unchecked=None) -> Edit:
        if model.source_text and all(s is not None for s in splices):
            return apply_edits(model, splices, "lsys", unchecked)
        new = fallback(_PrintedLSystem())
        return Edit(new, new.to_text(), reprinted=True)

    def remove(self, model, path: tuple, *, check: bool = True) -> Edit:
        kind, _i = path[-1]
        if kind == "axiom":
            raise SpliceError(Diagnostic(f"the {kind} cannot be removed", model.name))
        span = self._span(model, path) if model.source_text else ()
        return self._edit(model, path, [cut(model.source_text, span) if span else None],
                          lambda p: p.remove(model, path, check=check),
                          None if check else lambda: _PrintedLSystem().remove(model, path, check=False))

    def insert(self, model, anchor: tuple, fragment: str, where: str = "after") -> Edit:
        if _fragment_kind(fragment) == "axiom" and anchor and anchor[-1][0] == "axiom":
            return self.replace(model, anchor, fragment)
        splice = self._place(model, anchor, fragment, where) if model.source_text else None
        return self._edit(model, anchor, [splice], lambda p: p.insert(model, anchor, fragment, where))

    def replace(self, model, path: tuple, fragment: str) -> Edit:
        span = self._span(model, path) if model.source_text else ()
        return self._edit(model, path, [substitute(model.source_text, span, fragment) if span else None],
                          lambda p: p.replace(model, path, fragment))

    def source_of(self, model, path: tuple) -> str:
        """The node's text as the composer wrote it (macro names, comments and spellings kept); the printed
        text when the node is not written where its span says."""
        return self._source(model, path) if path else (model.source_text or model.to_text())

    def voice(self, model, player: str, values: dict) -> Edit:
        """Set player options by splicing only their values into the ``player`` statement (:func:`voice_edit`)."""
        return voice_edit(model, player, values, "lsys")

    def move(self, model, path: tuple, anchor: tuple, where: str) -> Edit:
        if anchor[:len(path)] == path:
            raise SpliceError(Diagnostic("a node cannot be moved into itself", model.name))
        text = self._source(model, path)
        span = self._span(model, path) if model.source_text else ()
        splices = [cut(model.source_text, span) if span else None,
                   self._place(model, anchor, text, where) if span else None]
        return self._edit(model, path, splices, lambda p: p.move(model, path, anchor, where))


class CellAdapter(_PrintedCell):
    """``.cell`` tree edits as splices of the program's own text (see :mod:`.source_splice`)."""

    def voice(self, model, player: str, values: dict) -> Edit:
        """Set player options by splicing only their values into the ``player`` statement (:func:`voice_edit`)."""
        return voice_edit(model, player, values, "cell")

    def _span(self, model, path: tuple) -> tuple:
        return self._item(model, path).span if path and model.source_text else ()

    def _place(self, model, anchor: tuple, fragment: str, where: str) -> Splice | None:
        text = model.source_text
        if not text:
            return None
        if where != "into" and anchor:
            span = self._span(model, anchor)
            return put(text, span, fragment, where) if span else None
        parent = self._item(model, anchor)
        defs = [i.span for i in parent.items if isinstance(i, ModuleDef | SystemDef)]
        if not all(defs):
            return None
        if defs:
            return put(text, defs[-1], fragment, "after")
        if not anchor:
            return put(text, None, fragment, "after")
        span = self._span(model, anchor)
        return before_close(text, span, fragment) if span else None

    def _edit(self, model, splices, fallback, unchecked=None) -> Edit:
        if model.source_text and all(s is not None for s in splices):
            return apply_edits(model, splices, "cell", unchecked)
        new = fallback(_PrintedCell())
        return Edit(new, new.to_text(), reprinted=True)

    def remove(self, model, path: tuple, *, check: bool = True) -> Edit:
        if not path:
            raise SpliceError(Diagnostic("the root system cannot be removed", model.name))
        span = self._span(model, path)
        return self._edit(model, [cut(model.source_text, span) if span else None],
                          lambda p: p.remove(model, path, check=check),
                          None if check else lambda: _PrintedCell().remove(model, path, check=False))

    def insert(self, model, anchor: tuple, fragment: str, where: str = "after") -> Edit:
        return self._edit(model, [self._place(model, anchor, fragment, where)],
                          lambda p: p.insert(model, anchor, fragment, where))

    def replace(self, model, path: tuple, fragment: str) -> Edit:
        span = self._span(model, path)
        return self._edit(model, [substitute(model.source_text, span, fragment) if span else None],
                          lambda p: p.replace(model, path, fragment))

    def source_of(self, model, path: tuple) -> str:
        """The item's text as the composer wrote it (macro names, comments and spellings kept); the printed
        text when it is not written where its span says."""
        span = self._span(model, path)
        return node_source(model.source_text, span) if span else self.text_of(model, path)

    def duplicate(self, model, path: tuple) -> Edit:
        item = self._item(model, path)
        span = self._span(model, path)
        if not span:
            return self._edit(model, [None], lambda p: p.duplicate(model, path))
        taken = [getattr(i, "name", "") for i in self._item(model, path[:-1]).items]
        text = re.sub(rf"\b({item.kind}\s+){re.escape(item.name)}\b", rf"\g<1>{_unique(item.name, taken)}",
                      node_source(model.source_text, span), count=1)
        return self.insert(model, path, text, "after")

    def move(self, model, path: tuple, anchor: tuple, where: str) -> Edit:
        if anchor[:len(path)] == path:
            raise SpliceError(Diagnostic("a system cannot be moved into itself", model.name))
        span = self._span(model, path)
        text = node_source(model.source_text, span) if span else ""
        splices = [cut(model.source_text, span) if span else None,
                   self._place(model, anchor, text, where) if span else None]
        return self._edit(model, splices, lambda p: p.move(model, path, anchor, where))


def adapter_for(model: Program) -> LSystemAdapter | CellAdapter:
    """The adapter for a model's language (its :attr:`~lsys_studio.lang.program.Program.kind`)."""
    return CellAdapter() if model.kind == "cell" else LSystemAdapter()


def library_entries(folders: list[Path]) -> list[tuple[str, str, list[tuple[str, str, str]]]]:
    """(folder label, file name, [(kind, label, text)]) for each program in ``folders``: its top-level
    systems and modules (.cell) or lsystem blocks and productions (.lsys). Unparsable files are skipped."""
    out = []
    for folder in folders:
        if not folder.is_dir():
            continue
        for path in sorted([*folder.glob("*.cell"), *folder.glob("*.lsys")]):
            try:
                model = parse_program(path.read_text(encoding="utf-8"), kind_of_file(path), str(path), path.parent)
            except (LSysError, OSError, UnicodeDecodeError, RecursionError):
                continue
            adapter = adapter_for(model)
            parts = []
            for node in adapter.tree(model).children:
                if node.kind in ("system", "module", "lsystem", "production"):
                    parts.append((node.kind, node.label, adapter.text_of(model, node.path)))
            out.append((folder.name, path.name, parts))
    return out


def voice_edit(model, player: str, values: dict, kind: str) -> Edit:
    """Set player options (``channel`` 1-16, ``program`` 0-127, ``mute``/``solo`` True or False, or any other
    option of the players statement with a number) of an ``.lsys`` or ``.cell`` (``kind``) program by
    splicing only their values into the ``player`` statement; a program is written as its quoted General MIDI
    name unless the composer wrote a plain number there, a flag as 1 or 0. A player without a statement gets
    one at the end of the text; a statement a macro wrote cannot be spliced (reprinted)."""
    index = next((i for i, s in enumerate(model.players) if s.name == player), None)
    spec = model.players[index] if index is not None else PlayerSpec(player)
    text = model.source_text
    written = {}
    for key, value in values.items():
        if key == "program":
            old = option_text(text, spec.span, "player", "program") if spec.span and text else None
            written[key] = (str(value + 1) if old and re.fullmatch(r"\d+", old)
                            else f'"{GM_PROGRAMS[value][0]}"')
        elif isinstance(value, bool):
            written[key] = "1" if value else "0"
        else:
            written[key] = f"{value:g}" if isinstance(value, float) else str(value)
    if index is None:
        splices = [put(text, None, f"player {player}" + "".join(f", {k} {v}" for k, v in written.items())
                       + ";", "after")] if text else [None]
    else:
        found = option_splices(text, spec.span, "player", written) if spec.span and text else None
        if found == []:
            return Edit(model, text)
        splices = found if found is not None else [None]
    specs = list(model.players)
    new_spec = dataclasses.replace(spec, **values)
    if index is None:
        specs.append(new_spec)
    else:
        specs[index] = new_spec
    if text and all(s is not None for s in splices):
        return apply_edits(model, splices, kind)
    new = model.with_changes(players=tuple(specs)) if hasattr(model, "with_changes") else \
        dataclasses.replace(model, players=tuple(specs))
    return Edit(new, new.to_text(), reprinted=True)
