"""From lark's "unexpected token, expected one of ..." to the mistake a composer made (both languages).

Lark notices a mistake where the text stops making sense, which is often after it: a missing ';' at
the end of a line lets the next statement read as more of the same word. So before any message is
chosen, :func:`find_repair` tries the few one-token repairs the expected-token set allows (a ';' at
the end of the last token or of an earlier line, a ')' where lark stopped) and keeps the one that lets
the parser get furthest. The repaired parse tree then names the statement the token belongs to.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

from lark import Token, Tree
from lark.exceptions import LarkError, UnexpectedInput, UnexpectedToken

from lsys_studio.errors import Diagnostic
from lsys_studio.lang.source import Source

__all__ = ["Repair", "find_repair", "repair_diagnostic", "describe_expected", "OPERATORS"]

OPERATORS = ("OROP", "ANDOP", "EQOP", "RELOP", "ADDOP", "MULOP", "POWOP", "UNOP")
_LINES_BACK = 3  # a ';' may be missing at the end of this many non-blank lines before the error
_INSERTABLE = {"SEMI": ";", "RPAR": ")"}  # terminals a repair may insert, and their text
MAX_REPAIR_TEXT = 100_000  # characters: a longer text is not re-parsed (each try parses all of it again)


@dataclass(frozen=True, slots=True)
class Repair:
    """One inserted token that mends the parse: its terminal, where (1-based, expanded text), and the
    parse-tree nodes holding it, innermost first (empty when the rest of the text still fails)."""

    terminal: str
    line: int
    column: int
    holders: tuple[Tree, ...] = ()

    @property
    def decisive(self) -> bool:
        """Sure enough to outrank the hand-written rules: the whole text parses, or a ')' was missing."""
        return bool(self.holders) or self.terminal == "RPAR"


def repair_diagnostic(src: Source, repair: Repair, statement: Callable[[tuple[Tree, ...]], str | None]) -> Diagnostic:
    """The message for a repair; ``statement`` names the statement a ';' ends ("the axiom"), if it can."""
    if repair.terminal == "RPAR":
        return src.diag("missing ')'", repair.line, repair.column)
    what = statement(repair.holders) if repair.holders else None
    message = f"expected ';' after {what}" if what else "missing ';' at the end of the statement"
    return src.diag(message, repair.line, repair.column)


def describe_expected(expected: Iterable[str], words: Mapping[str, str]) -> str:
    """Lark's expected terminals as words ("';', a name, an operator"), at most six of them."""
    names: list[str] = []
    for t in sorted(set(expected)):
        base = t.rsplit("__", 1)[-1]
        if base in OPERATORS:
            text = "an operator"
        else:
            text = words.get(base, f"'{base.lower()}'" if base.isupper() and len(base) < 8 else base)
        if text not in names:
            names.append(text)
    if len(names) > 6:
        names = names[:6] + ["..."]
    return ", ".join(names)


def _offset(lines: list[str], line: int, column: int) -> int:
    return sum(len(x) + 1 for x in lines[:line - 1]) + column - 1


def _error_offset(exc: Exception, lines: list[str], size: int) -> int | None:
    if isinstance(exc, UnexpectedToken) and exc.token.type == "$END":
        return size
    if isinstance(exc, UnexpectedInput) and getattr(exc, "line", -1) > 0:
        return _offset(lines, exc.line, exc.column)
    return None


def _candidates(exc: UnexpectedToken, lines: list[str]) -> list[tuple[str, int, int]]:
    """(terminal, line, column) insertions worth trying, nearest the error first."""
    expected = {t.rsplit("__", 1)[-1] for t in exc.expected}
    tok = exc.token
    prev = exc.token_history[-1] if getattr(exc, "token_history", None) else None
    out: list[tuple[str, int, int]] = []
    if "RPAR" in expected and tok.type != "$END":
        out.append(("RPAR", tok.line, tok.column))
    if "SEMI" in expected and prev is not None:
        out.append(("SEMI", prev.end_line, prev.end_column))
    first = len(lines) + 1 if tok.type == "$END" else tok.line
    seen = 0
    for k in range(min(first - 1, len(lines)), 0, -1):  # ends of earlier lines: a ';' left off there
        text = lines[k - 1].rstrip()
        if not text:
            continue
        out.append(("SEMI", k, len(text) + 1))
        seen += 1
        if seen == _LINES_BACK:
            break
    return list(dict.fromkeys(out))


def _holders(tree: Tree, terminal: str, line: int, column: int) -> tuple[Tree, ...]:
    """The nodes holding the token of ``terminal`` at (line, column), innermost first."""
    path: list[Tree] = []

    def walk(node: Tree) -> bool:
        path.append(node)
        for ch in node.children:
            if isinstance(ch, Token):
                if ch.type.rsplit("__", 1)[-1] == terminal and (ch.line, ch.column) == (line, column):
                    return True
            elif isinstance(ch, Tree) and walk(ch):
                return True
        path.pop()
        return False

    return tuple(reversed(path)) if walk(tree) else ()


def find_repair(parse: Callable[[str], Tree], text: str, exc: UnexpectedToken) -> Repair | None:
    """The one-token insertion that lets ``parse`` get furthest past where ``exc`` stopped it, if any."""
    if len(text) > MAX_REPAIR_TEXT:  # the hand-written rules still place the error
        return None
    lines = text.split("\n")
    stop = _error_offset(exc, lines, len(text))
    if stop is None:
        return None
    best: tuple[int, Repair] | None = None
    for terminal, line, column in _candidates(exc, lines):
        at = _offset(lines, line, column)
        if not 0 <= at <= len(text):
            continue
        piece = _INSERTABLE[terminal]
        mended = text[:at] + piece + text[at:]
        try:
            tree = parse(mended)
        except LarkError as again:
            reached = _error_offset(again, mended.split("\n"), len(mended))
            if reached is None:
                continue
            progress = reached - len(piece) - stop
            repair = Repair(terminal, line, column)
        except RecursionError:
            continue
        else:
            progress, repair = len(text) + 1, Repair(terminal, line, column, _holders(tree, terminal, line, column))
        if progress > 0 and (best is None or progress > best[0]):
            best = (progress, repair)
    return best[1] if best else None
