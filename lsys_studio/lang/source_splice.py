"""Tree edits as splices of the composer's own text: only the edited node's characters change.

A node's span (``(line, column, end line, end column)`` in the original text, end exclusive, recorded by
the parsers) says where it is; removing, replacing or inserting next to it edits those characters and
keeps every comment, blank line and ``#define`` elsewhere. The result is parsed again as typed text is.
"""

from __future__ import annotations

import dataclasses
import re
import textwrap
from dataclasses import dataclass

from lsys_studio.errors import SourceError
from lsys_studio.lang.loader import parse_program

__all__ = ["Edit", "SpliceError", "Splice", "cut", "put", "substitute", "node_source", "apply_edits",
           "option_splices", "option_text"]

_COMMENTS = re.compile(r"//.*|/\*.*?\*/")


class SpliceError(SourceError):
    """An edit whose result is not a valid program; diagnostics are relative to the fragment when they
    fall inside it."""


@dataclass(frozen=True)
class Edit:
    """A tree edit's outcome: the new model, the document's new text, and whether the whole program had to
    be re-printed (its comments and macros lost) because the node could not be found in the text."""

    model: object
    text: str
    reprinted: bool = False


@dataclass(frozen=True)
class Splice:
    """Characters ``start:end`` of the text become ``text``; ``fragment`` marks the composer's fragment."""

    start: int
    end: int
    text: str
    fragment: bool = False


def _offset(text: str, line: int, column: int) -> int:
    starts = [0, *(m.end() for m in re.finditer("\n", text))]
    return starts[line - 1] + column - 1


def _bounds(text: str, span: tuple) -> tuple[int, int]:
    return _offset(text, span[0], span[1]), _offset(text, span[2], span[3])


def _line_of(text: str, at: int) -> tuple[int, int]:
    """(start, end) of the line holding offset ``at``; end is the newline's offset (or the text's end)."""
    start = text.rfind("\n", 0, at) + 1
    end = text.find("\n", at)
    return start, len(text) if end < 0 else end


def _code(chunk: str) -> bool:
    """Whether ``chunk`` (part of one line) holds program text other than comments, or opens a comment."""
    rest = _COMMENTS.sub("", chunk)
    return bool(rest.strip())


def _indent(text: str, at: int) -> str:
    start, _end = _line_of(text, at)
    return re.match(r"[ \t]*", text[start:]).group(0)


def _lines(fragment: str, indent: str) -> str:
    body = textwrap.dedent(fragment.strip("\n")).splitlines()
    return "\n".join(indent + ln if ln.strip() else ln for ln in body)


def node_source(text: str, span: tuple) -> str:
    """The node's own text, as written (comments and macro names inside it kept), dedented."""
    a, b = _bounds(text, span)
    return textwrap.dedent(_indent(text, a) + text[a:b])


def cut(text: str, span: tuple) -> Splice:
    """Remove the node, and its line when nothing else is left on it."""
    a, b = _bounds(text, span)
    start, end = _line_of(text, a)
    _s2, end2 = _line_of(text, b)
    before, after = text[start:a], text[b:end2]
    if not before.strip() and not after.strip():
        return Splice(start, min(end2 + 1, len(text)), "")
    if not before.strip():
        return Splice(a, b + len(after) - len(after.lstrip()), "")
    return Splice(a - (len(before) - len(before.rstrip())), b, "")


def substitute(text: str, span: tuple, fragment: str) -> Splice:
    """Replace the node's characters by ``fragment`` (its later lines indented like the node)."""
    a, b = _bounds(text, span)
    lines = _lines(fragment, _indent(text, a))
    return Splice(a, b, lines.lstrip(" \t"), True)


def put(text: str, span: tuple | None, fragment: str, where: str, indent: str | None = None) -> Splice:
    """Insert ``fragment`` on lines of its own after or before the node (indented like it), or at the end
    of the text when ``span`` is None; next to it on the same line when other statements share that line."""
    if span is None:
        lead = "" if not text or text.endswith("\n") else "\n"
        return Splice(len(text), len(text), lead + _lines(fragment, indent or "") + "\n", True)
    a, b = _bounds(text, span)
    pad = _indent(text, a) if indent is None else indent
    start, _e = _line_of(text, a)
    _s, end = _line_of(text, b)
    if where == "after":
        rest = text[b:end]
        if _code(rest) or "/*" in _COMMENTS.sub("", rest):
            return Splice(b, b, " " + _inline(fragment) if _inline(fragment) else
                          "\n" + _lines(fragment, pad) + "\n" + pad, True)
        if end == len(text):
            return Splice(end, end, "\n" + _lines(fragment, pad) + "\n", True)
        return Splice(end + 1, end + 1, _lines(fragment, pad) + "\n", True)
    if _code(text[start:a]):
        return Splice(a, a, _inline(fragment) + " " if _inline(fragment) else
                      "\n" + _lines(fragment, pad) + "\n" + pad, True)
    return Splice(start, start, _lines(fragment, pad) + "\n", True)


def _inline(fragment: str) -> str:
    """A one-line fragment without comments, to share a line with other statements; else ''."""
    one = fragment.strip()
    return "" if "\n" in one or "//" in one or "/*" in one else one


def before_close(text: str, span: tuple, fragment: str) -> Splice:
    """Insert ``fragment`` as the last item inside the braces of the node at ``span``."""
    a, b = _bounds(text, span)
    close = text.rfind("}", a, b)
    start, _e = _line_of(text, close)
    if _code(text[start:close]) and _inline(fragment):
        return Splice(close, close, " " + _inline(fragment) + " ", True)
    return Splice(start, start, _lines(fragment, _indent(text, a) + "    ") + "\n", True)


def _position(text: str, at: int) -> tuple[int, int]:
    line = text.count("\n", 0, at) + 1
    return line, at - (text.rfind("\n", 0, at) + 1) + 1


def _moved_spans(model, old: str, new: str, splices: list[Splice]):
    """``model`` (made by the printer's edit, whose nodes still carry spans in ``old``) with ``new`` as its
    text and every span moved to where the splices put its characters, so later tree edits of a program
    left with errors still splice the composer's text."""
    order = sorted(splices, key=lambda s: (s.start, s.end))

    def moved(at: int) -> int:
        shift = 0
        for s in order:
            if at >= s.end:
                shift += len(s.text) - (s.end - s.start)
            elif at > s.start:
                return s.start + shift
        return at + shift

    def span(sp: tuple) -> tuple:
        if not sp:
            return sp
        a, b = _bounds(old, sp)
        return (*_position(new, moved(a)), *_position(new, moved(b)))

    def walk(obj):
        if isinstance(obj, tuple):
            items = tuple(walk(o) for o in obj)
            return items if any(x is not y for x, y in zip(items, obj, strict=True)) else obj
        if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
            return obj
        changes = {}
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if f.name in ("span", "axiom_span") and isinstance(value, tuple):
                changes[f.name] = span(value)
            elif isinstance(value, tuple) and value:
                w = walk(value)
                if w is not value:
                    changes[f.name] = w
        return dataclasses.replace(obj, **changes) if changes else obj

    return dataclasses.replace(walk(model), source_text=new)


def apply_edits(model, splices: list[Splice], kind: str, unchecked=None) -> Edit:
    """Apply the splices to the model's text and parse the result; errors inside the fragment are counted
    from its first line (file "fragment"), as the composer wrote it. With ``unchecked`` (a function giving
    the edited model), a result that does not parse is kept as typed text with errors would be: the tree
    shows that model, which no longer knows where its nodes are in the text."""
    text = model.source_text
    new = text
    for s in sorted(splices, key=lambda s: (s.start, s.end), reverse=True):
        new = new[:s.start] + s.text + new[s.end:]
    frag = next((s for s in splices if s.fragment), None)
    try:
        return Edit(parse_program(new, kind, model.name, model.folder), new)
    except SourceError as exc:
        if unchecked is not None:
            return Edit(_moved_spans(unchecked(), text, new, splices), new)
        if frag is None:
            raise SpliceError(list(exc.diagnostics)) from None
        at = frag.start + sum(len(s.text) - (s.end - s.start) for s in splices if s is not frag and s.end <= frag.start)
        lead = len(frag.text) - len(frag.text.lstrip("\n"))
        first = new.count("\n", 0, at + lead) + 1
        count = frag.text.strip("\n").count("\n") + 1
        col0 = at + lead - (new.rfind("\n", 0, at + lead) + 1)
        diags = []
        for d in exc.diagnostics:
            if first <= d.line < first + count:
                shift = col0 if d.line == first else len(_indent(new, _offset(new, d.line, 1)))
                d = dataclasses.replace(d, line=d.line - first + 1, column=max(1, d.column - shift),
                                        file="fragment")
            diags.append(d)
        raise SpliceError(diags) from None


def _statement_parts(text: str, a: int, b: int) -> list[tuple[int, int]] | None:
    """Offsets of the comma-separated parts of the statement ``text[a:b]`` (its ``;`` excluded), skipping
    strings, comments and brackets; None when the statement is not closed by a ``;`` of its own."""
    parts, start, depth, i = [], a, 0, a
    while i < b:
        c = text[i]
        if c == '"':
            j = text.find('"', i + 1, b)
            if j < 0:
                return None
            i = j + 1
            continue
        if text.startswith("//", i):
            j = text.find("\n", i, b)
            i = b if j < 0 else j
            continue
        if text.startswith("/*", i):
            j = text.find("*/", i + 2, b)
            if j < 0:
                return None
            i = j + 2
            continue
        if c in "([{":
            depth += 1
        elif c in ")]}":
            depth -= 1
        elif depth == 0 and c in ",;":
            parts.append((start, i))
            start = i + 1
            if c == ";":
                return parts
        i += 1
    return None


def option_splices(text: str, span: tuple, head: str, values: dict[str, str]) -> list[Splice] | None:
    """Splices setting options of the statement at ``span`` (``head NAME..., option value, ...;``): an
    option already written has only its value's characters replaced; a new one is appended before the
    ``;``. ``values`` maps option names to the text to write. None when the statement's text is not
    written out where its span says (a macro wrote it), so it cannot be edited in place."""
    a, _b = _bounds(text, span)
    parts = _statement_parts(text, a, len(text))
    if not parts or not re.match(rf"\s*{re.escape(head)}\b", text[parts[0][0]:parts[0][1]]):
        return None
    found: dict[str, tuple[int, int]] = {}
    for s, e in parts[1:]:
        code = _COMMENTS.sub(lambda m: " " * len(m.group(0)), text[s:e])
        m = re.match(r"\s*([A-Za-z_]\w*)\s+(\S.*?)\s*$", code, re.S)
        if m is None:
            return None
        found[m.group(1)] = (s + m.start(2), s + m.end(2))
    splices, added = [], []
    for option, value in values.items():
        if option in found:
            vs, ve = found[option]
            if text[vs:ve] != value:
                splices.append(Splice(vs, ve, value))
        else:
            added.append(f", {option} {value}")
    if added:
        end = parts[-1][1]
        splices.append(Splice(end, end, "".join(added)))
    return splices


def option_text(text: str, span: tuple, head: str, option: str) -> str | None:
    """The characters of ``option``'s value in the statement at ``span`` as written; None when absent."""
    a, _b = _bounds(text, span)
    parts = _statement_parts(text, a, len(text)) or []
    for s, e in parts[1:]:
        m = re.match(rf"\s*{re.escape(option)}\s+(\S.*?)\s*$", _COMMENTS.sub("", text[s:e]), re.S)
        if m:
            return m.group(1)
    return None
