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

__all__ = ["Edit", "SpliceError", "Splice", "cut", "put", "substitute", "node_source", "apply_edits"]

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
            return Edit(dataclasses.replace(unchecked(), source_text=""), new)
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
