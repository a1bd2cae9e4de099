"""Program text with positions: comment removal, cpp-like ``#define`` macros (thesis 6.1), locations.

The preprocessor keeps line numbers and maps every column of the expanded text back to the
column of the original text, so that an error inside a macro expansion still points at the
place the composer wrote.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from lsys_studio.errors import Diagnostic, SourceError

__all__ = ["Source", "Macro", "preprocess", "setting_error", "MAX_NESTING"]

MAX_NESTING = 128  # deepest ( / [ / { nesting accepted; deeper input is refused before parsing
MAX_MACRO_OUTPUT = 100_000  # characters all macro expansions of a program may write (a "macro bomb" doubles)
_MAX_EXPANSION_DEPTH = 64
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@dataclass(frozen=True, slots=True)
class Macro:
    """A ``#define``: object-like when ``params`` is None, else function-like."""

    name: str
    params: tuple[str, ...] | None
    body: str
    line: int


@dataclass
class Source:
    """A program's original text, its expanded text, and the column map between them."""

    text: str
    name: str = "<string>"
    folder: Path | None = None
    expanded: str = ""
    colmaps: list[list[int]] = field(default_factory=list)
    macros: dict[str, Macro] = field(default_factory=dict)

    @property
    def lines(self) -> list[str]:
        return self.text.splitlines()

    def original_column(self, line: int, column: int) -> int:
        """1-based column in the original line for a 1-based column of the expanded line."""
        if 1 <= line <= len(self.colmaps):
            cmap = self.colmaps[line - 1]
            if not cmap:
                return column
            if 1 <= column <= len(cmap):
                return cmap[column - 1] + 1
            return cmap[-1] + 1 + (column - len(cmap))
        return column

    def _lines_of(self, text: str) -> list[str]:
        """``text.split("\\n")``, split once per text (spans are asked for every statement)."""
        cache = self.__dict__.setdefault("_split_cache", {})
        lines = cache.get(id(text))
        if lines is None or lines[0] is not text:
            lines = cache[id(text)] = (text, text.split("\n"))
        return lines[1]

    def _from_macro(self, line: int, column: int) -> bool:
        """The expanded character at (line, column) was written by a macro body, not by the composer."""
        cmap = self.colmaps[line - 1] if 1 <= line <= len(self.colmaps) else []
        if not cmap or not 1 <= column <= len(cmap):
            return False
        at = cmap[column - 1]
        original = self._lines_of(self.text)[line - 1]
        shared = (column > 1 and cmap[column - 2] == at) or (column < len(cmap) and cmap[column] == at)
        expanded = self._lines_of(self.expanded)[line - 1]
        return shared or at >= len(original) or original[at] != expanded[column - 1]

    def original_span(self, line: int, column: int, end_line: int, end_column: int) -> tuple[int, int, int, int]:
        """A node's span in the original text from its expanded start and exclusive end (lark's meta), or
        ``()`` when it cannot be mapped cleanly: it ends inside a macro expansion or starts within one."""
        if self._from_macro(end_line, end_column - 1):
            return ()
        cmap = self.colmaps[line - 1] if 1 <= line <= len(self.colmaps) else []
        if self._from_macro(line, column) and column > 1 and cmap[column - 2] == cmap[column - 1]:
            return ()
        return (line, self.original_column(line, column), end_line,
                self.original_column(end_line, end_column - 1) + 1)

    def diag(self, message: str, line: int, column: int, length: int = 1, severity: str = "error",
             expanded: bool = True) -> Diagnostic:
        """A Diagnostic at a position; ``expanded`` says the column counts in the expanded text."""
        lines = self.lines
        line = max(1, min(line, max(1, len(lines))))
        col = self.original_column(line, column) if expanded else column
        src = lines[line - 1] if lines else ""
        col = max(1, min(col, len(src) + 1))
        return Diagnostic(message, self.name, line, col, src, max(1, length), severity)

    def error(self, message: str, line: int, column: int, length: int = 1, expanded: bool = True) -> SourceError:
        return SourceError(self.diag(message, line, column, length, "error", expanded))


_COMMENT_OR_STRING = re.compile(r'["/]')
_STRING_END = re.compile(r'["\n]')


def _strip_comments(src: Source) -> str:
    """Replace comments by spaces (newlines kept) so positions do not move. A string runs to its closing
    quote or the end of its line; the text between strings and comments is copied a chunk at a time."""
    text = src.text
    if "/" not in text:
        return text
    out: list[str] = []
    i, n = 0, len(text)
    line, col = 1, 1
    while i < n:
        m = _COMMENT_OR_STRING.search(text, i)
        k = m.start() if m is not None else n
        if k > i:
            seg = text[i:k]
            out.append(seg)
            nl = seg.count("\n")
            if nl:
                line += nl
                col = len(seg) - seg.rfind("\n")
            else:
                col += len(seg)
            i = k
            if i >= n:
                break
        c = text[i]
        if c == '"':
            e = _STRING_END.search(text, i + 1)
            j = e.start() if e is not None else n
            out.append(text[i:j + 1])
            col += j + 1 - i
            i = j + 1
            continue
        if i + 1 < n and text[i + 1] == "/":
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
            continue
        if i + 1 < n and text[i + 1] == "*":
            j = text.find("*/", i + 2)
            if j < 0:
                raise src.error("unterminated block comment: '/*' has no closing '*/'", line, col, 2, expanded=False)
            chunk = text[i:j + 2]
            out.append("".join("\n" if ch == "\n" else " " for ch in chunk))
            nl = chunk.count("\n")
            if nl:
                line += nl
                col = len(chunk) - chunk.rfind("\n")
            else:
                col += len(chunk)
            i = j + 2
            continue
        out.append(c)
        col += 1
        i += 1
    return "".join(out)


_DEFINE = re.compile(r"^\s*#\s*define\s+([A-Za-z_][A-Za-z0-9_]*)(\(([^)]*)\))?\s*(.*)$")


def _parse_directive(src: Source, raw: str, lineno: int) -> Macro:
    m = _DEFINE.match(raw)
    if not m:
        word = raw.strip().split()[0] if raw.strip() else "#"
        if word.startswith("#define") or word == "#":
            raise src.error("malformed #define: expected '#define NAME value' or '#define NAME(args) body'",
                            lineno, raw.find("#") + 1, expanded=False)
        raise src.error(f"unsupported directive '{word}' (only #define is supported)", lineno,
                        raw.find("#") + 1, len(word), expanded=False)
    name, has_params, params, body = m.group(1), m.group(2), m.group(3), m.group(4)
    plist = None
    if has_params is not None:
        plist = tuple(p.strip() for p in params.split(",")) if params.strip() else ()
        for p in plist:
            if not _IDENT.fullmatch(p):
                raise src.error(f"macro parameter '{p}' is not a name", lineno, raw.find("(") + 1, expanded=False)
    return Macro(name, plist, body.rstrip(), lineno)


def _split_args(text: str, start: int) -> tuple[list[str], int] | None:
    """Split ``(a, (b, c))`` starting at ``text[start] == '('``; return args and index after ')'."""
    depth, args, cur = 0, [], []
    i = start
    while i < len(text):
        c = text[i]
        if c == "(":
            depth += 1
            if depth > 1:
                cur.append(c)
        elif c == ")":
            depth -= 1
            if depth == 0:
                args.append("".join(cur).strip())
                return args, i + 1
            cur.append(c)
        elif c == "," and depth == 1:
            args.append("".join(cur).strip())
            cur = []
        else:
            cur.append(c)
        i += 1
    return None


def _substitute(body: str, binding: dict[str, str]) -> str:
    return _IDENT.sub(lambda mm: binding.get(mm.group(0), mm.group(0)), body)


def _expand(src: Source, text: str, lineno: int, hidden: frozenset[str], depth: int,
            base_cols: list[int] | None, budget: list[int] | None = None,
            use: tuple[int, str] | None = None) -> tuple[str, list[int]]:
    """Expand macros in one line; returns the text and, per output char, its original column (0-based).
    ``budget`` holds the characters macro bodies may still write (shared by the whole program), so
    that definitions which double at every level stop with an error instead of filling memory."""
    budget = budget if budget is not None else [MAX_MACRO_OUTPUT]
    if depth > _MAX_EXPANSION_DEPTH:
        raise src.error("macro expansion nested too deeply (a macro that expands into itself?)", lineno, 1,
                        expanded=False)
    out: list[str] = []
    cols: list[int] = []
    i, n = 0, len(text)

    def col_of(k: int) -> int:
        return base_cols[k] if base_cols is not None and k < len(base_cols) else k

    while i < n:
        c = text[i]
        if c == '"':
            j = text.find('"', i + 1)
            j = n - 1 if j < 0 else j
            for k in range(i, j + 1):
                out.append(text[k])
                cols.append(col_of(k))
            i = j + 1
            continue
        m = _IDENT.match(text, i) if (c.isalpha() or c == "_") and (i == 0 or not (text[i - 1].isalnum()
                                                                                     or text[i - 1] == "_")) else None
        if m is None:
            out.append(c)
            cols.append(col_of(i))
            i += 1
            continue
        name = m.group(0)
        macro = src.macros.get(name)
        end = m.end()
        if macro is None or name in hidden:
            out.append(name)
            cols.extend(col_of(k) for k in range(i, end))
            i = end
            continue
        at = col_of(i)
        if macro.params is None:
            body = macro.body
            after = end
        else:
            j = end
            while j < n and text[j] in " \t":
                j += 1
            if j >= n or text[j] != "(":
                out.append(name)
                cols.extend(col_of(k) for k in range(i, end))
                i = end
                continue
            split = _split_args(text, j)
            if split is None:
                raise src.error(f"macro '{name}': missing ')' after its arguments", lineno, at + 1, len(name),
                                expanded=False)
            args, after = split
            if args == [""] and not macro.params:
                args = []
            if len(args) != len(macro.params):
                raise src.error(f"macro '{name}' takes {len(macro.params)} argument(s), got {len(args)}",
                                lineno, at + 1, len(name), expanded=False)
            body = _substitute(macro.body, dict(zip(macro.params, args, strict=True)))
        budget[0] -= len(body)
        if budget[0] < 0:
            where, outer = use or (at, name)
            raise src.error(f"macro '{outer}' expands to too much text (all macros of a program may write at "
                            f"most {MAX_MACRO_OUTPUT:,} characters)", lineno, where + 1, len(outer),
                            expanded=False)
        expanded, _ = _expand(src, body, lineno, hidden | {name}, depth + 1, None, budget, use or (at, name))
        out.append(expanded)
        cols.extend([at] * len(expanded))
        i = after
    return "".join(out), cols


_BRACKET = re.compile(r"[(\[{)\]}]")


_NOT_BRACKET = re.compile(r"[^(\[{)\]}\n]+")
_ONE_KIND = str.maketrans("[{]}", "(())")


def _line_brackets(brackets: str) -> tuple[int, int]:
    """(unmatched closings, unmatched openings) of one line's brackets (all written '(' ')'); as many passes
    as the line nests deep (the caller has seen it nests at most MAX_NESTING deep)."""
    rest = brackets
    while "()" in rest:
        rest = rest.replace("()", "")
    closes = rest.count(")")
    return closes, len(rest) - closes


def _line_peaks(brackets: str) -> tuple[int, int]:
    """(M, P) of one line's brackets (all written '(' ')'): entered at depth d, the exact scan (a ')' at depth
    0 closes nothing) reaches at most max(d + M, P) on the line, M the highest prefix balance and P the
    highest rise above an earlier low."""
    bal = low = top = rise = 0
    for c in brackets:
        if c == "(":
            bal += 1
            if bal > top:
                top = bal
            if bal - low > rise:
                rise = bal - low
        else:
            bal -= 1
            if bal < low:
                low = bal
    return top, rise


def _nesting_within_limit(text: str) -> bool:
    """True when no point of ``text`` is nested deeper than MAX_NESTING, decided line by line (a line's
    brackets, reduced, are ``)^a (^b``: from depth d it ends at max(d - a, 0) + b; it cannot go beyond d
    plus its openings, and where that bound is passed its peaks (:func:`_line_peaks`) tell exactly); False
    where the limit is passed and the exact scan must find where."""
    depth = 0
    seen: dict[str, tuple[int, int]] = {}
    peaks: dict[str, tuple[int, int]] = {}
    for line in _NOT_BRACKET.sub("", text).translate(_ONE_KIND).split("\n"):
        if not line:
            continue
        if depth + line.count("(") > MAX_NESTING:
            known = peaks.get(line)
            if known is None:
                known = peaks[line] = _line_peaks(line)
            if depth + known[0] > MAX_NESTING or known[1] > MAX_NESTING:
                return False
        known = seen.get(line)
        if known is None:
            known = seen[line] = _line_brackets(line)
        closes, left = known
        depth = max(depth - closes, 0) + left
    return True


def _check_nesting(src: Source, text: str) -> None:
    """Refuse nesting deeper than MAX_NESTING at the opening bracket that goes too deep (a text with fewer
    openings than that cannot, and is not scanned; one whose lines cannot is not scanned bracket by
    bracket)."""
    if text.count("(") + text.count("[") + text.count("{") <= MAX_NESTING or _nesting_within_limit(text):
        return
    depth = 0
    for m in _BRACKET.finditer(text):
        if m.group() in "([{":
            depth += 1
            if depth > MAX_NESTING:
                at = m.start()
                line = text.count("\n", 0, at) + 1
                col = at - (text.rfind("\n", 0, at) + 1) + 1
                raise src.error(f"nesting deeper than {MAX_NESTING} levels of '(', '[' or '{{'", line, col)
        elif depth:
            depth -= 1


def preprocess(text: str, name: str = "<string>", folder: Path | None = None) -> Source:
    """Strip comments, collect and apply ``#define`` macros, refuse absurd nesting. A leading byte-order
    mark (which some editors write) is not part of the program."""
    text = text[1:] if text.startswith("\ufeff") else text
    src = Source(text=text, name=name, folder=folder)
    stripped = _strip_comments(src)
    out_lines: list[str] = []
    colmaps: list[list[int]] = []
    lines = stripped.split("\n")
    lineno = 0
    budget = [MAX_MACRO_OUTPUT]
    while lineno < len(lines):
        raw = lines[lineno]
        lineno += 1
        if raw.lstrip().startswith("#"):
            full, first = raw, lineno
            while full.endswith("\\") and lineno < len(lines):
                full = full[:-1] + " " + lines[lineno]
                out_lines.append("")
                colmaps.append([])
                lineno += 1
            macro = _parse_directive(src, full, first)
            src.macros[macro.name] = macro
            out_lines.append("")
            colmaps.append([])
            continue
        if src.macros:
            expanded, cols = _expand(src, raw, lineno, frozenset(), 0, None, budget)
        else:
            expanded, cols = raw, []
        out_lines.append(expanded)
        colmaps.append(cols if expanded != raw else [])
    src.expanded = "\n".join(out_lines)
    src.colmaps = colmaps
    _check_nesting(src, src.expanded)
    return src


def setting_error(text: str, name: str, folder: Path | None, key: str, message: str,
                  fallback: str | None = None) -> SourceError:
    """An error at the program's own ``set KEY`` statement in force (the last outside any block), else at its
    ``FALLBACK:`` statement (``axiom``, say) when given, else at its first line: where a limit that the
    setting (or the command line) chose is reported."""
    src = preprocess(text, name, folder)  # comments gone, columns mapped back
    found = _statement(src, rf"\bset\s+{re.escape(key)}\b[^;]*;?")
    if found is None and fallback is not None:
        found = _statement(src, rf"\b{re.escape(fallback)}\s*:[^;]*;?")
    if found is None:
        return SourceError(Diagnostic(message, name, 1, 1, (text.splitlines() or [""])[0]))
    return SourceError(src.diag(message, *found, expanded=False))


def _statement(src: Source, pattern: str) -> tuple[int, int, int] | None:
    """(line, first column, length) in the text as written of the last match of ``pattern`` outside blocks."""
    statement = re.compile(rf"[{{}}]|{pattern}")
    depth, found = 0, None
    for number, line in enumerate(src.expanded.split("\n"), 1):
        for m in statement.finditer(line):
            if m.group() in "{}":
                depth += 1 if m.group() == "{" else -1
            elif depth == 0:
                first, last = src.original_column(number, m.start() + 1), src.original_column(number, m.end())
                found = number, first, last - first + 1
    return found
