"""A hand-written parser for ``.lsys`` text that builds exactly the tree lark builds from ``lsys.lark``.

Lark's LALR parser with position propagation runs at tens of KB/s and grows super-linearly; this
recursive-descent parser (one compiled regex per lexical context, the contexts lark's contextual
lexer would use, precedence climbing for expressions) builds the same :class:`lark.Tree` and
:class:`lark.Token` objects, with the same positions on statements, expressions and tokens, in one
linear pass. It only accepts text: on anything it cannot parse it raises :class:`FastParseError`
naming the top-level statement where it stopped, and :mod:`.lsys_parser` lets lark find and word the
error on a window of the text (see :func:`window_text`), so every message stays lark's.
"""

from __future__ import annotations

import dataclasses
import re

from lark import Token, Tree
from lark.tree import Meta

from lsys_studio.lang.expr import Binary, Call, Num, Str, Unary, Var
from lsys_studio.lang.functions import CONSTANTS
from lsys_studio.lang.lsystem_model import new_template

__all__ = ["fast_parse", "fast_parse_records", "FastParseError", "window_text", "Checked"]

_WS = r"[ \t\f\r\n]*"
_CALL_OPEN = r"(?:[A-Za-z][A-Za-z0-9_#&@]*+|[+\-&^\\\/|!%.,~$*@?])\("  # (possessive: '(' ends a run)
_RUN = r"[A-Za-z][A-Za-z0-9_#&@]*"
_SYMCHAR = r"[+\-&^\\\/|\[\]!%.,~$*@?']"
_NUMBER = r"(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
_RUN_P = r"[A-Za-z][A-Za-z0-9_#&@]*+"  # possessive: a match never ends inside a run or a name
_NAME_P = r"[A-Za-z_][A-Za-z0-9_]*+"
_SYMCHAR_NP = r"[+\-&^\\\/|\[\]!%.,~$*@?']"  # (SYMCHAR has no '(' or ')')

# Terminals in the order lark's lexer tries them (priority, then width): ARROW.3, then CALL_OPEN.2 before
# TCOMMA.2 (so ',(' opens a call), then RUN, SYMCHAR and the one-character punctuation.
_WORD = re.compile(_WS + rf"(?:(->)|({_CALL_OPEN})|(,)|({_RUN})|({_SYMCHAR})|([<>;():={{}}])|(\S))")
_W_ARROW, _W_CALL, _W_TCOMMA, _W_RUN, _W_SYM, _W_PUNCT = 1, 2, 3, 4, 5, 6
# The same for the model builder's words, with a call of one number or name ('F(1)', 'A(x)') as one match, and a
# call whose arguments are simple expressions on its line ('A(3, 4)', 'P(x+1)': _S_EXPR below) as another
_XWORD = None  # (compiled below, after _S_EXPR)
_X_ARROW, _X_CALL, _X_NUM, _X_NAME, _X_ARG_END, _X_LIST, _X_LIST_END, _X_TCOMMA, _X_RUN, _X_SYM, _X_PUNCT = \
    range(1, 12)
_OPERAND = re.compile(_WS + rf"(?:({_NUMBER})|(\"[^\"\n]*\")|({_NAME})|(\()|([-+!]))")
_OPERATOR = re.compile(_WS + r"(?:(->)|(\|\||\||&&|&|==|!=|<=|>=|<|>|[-+*/%^]))")
_PUNCT = re.compile(_WS + r"(?:(->)|([;:=(){}/,]))")
_RUNONLY = re.compile(_WS + rf"({_RUN})")
_NAMEONLY = re.compile(_WS + rf"({_NAME})")
_NUMONLY = re.compile(_WS + rf"({_NUMBER})")
_WSYM = re.compile(_WS + rf"(?:({_RUN})|({_SYMCHAR})|(;))")
_STRATEGY = re.compile(_WS + r"((?:first|random|specific-random|specific)\b)")
_MODE = re.compile(_WS + r"((?:all|final)\b)")
_LSYS_NAME = re.compile(_WS + rf"(?:({_CALL_OPEN})|({_NAME}))")
# 'module A, B, ...;' after its keyword (the model builder's path: one match for thousands of names)
_MODULE_LIST = re.compile(rf"{_WS}({_NAME_P}(?:{_WS},{_WS}{_NAME_P})*){_WS};")
_NAME_RE = re.compile(_NAME)
_END = re.compile(_WS + r"\Z")
_CALL_AFTER = re.compile(_WS + r"\(")  # a name then '(' (after white space): a call
_WS_CHARS = " \t\f\r\n"
# 'live NAME = SOURCE(...)': LIVE.2 outranks RUN where a statement starts ('live#' is LIVE then '#'), CALL_OPEN
# outranks LIVE ('live(x) = 1;' is a development function); LIVE_KEY.3 outranks NAME where an argument starts
_LIVE = re.compile(r"live\b")
_CALL_ONLY = re.compile(_WS + rf"({_CALL_OPEN})")
_LIVE_KEY = re.compile(_WS + r"((?:default|min|max|channel)\b(?!\s*\())")
_ONE_ARG = re.compile(rf"[ \t]*(?:({_NUMBER})|({_NAME}))[ \t]*\)")  # the commonest: 'F(1)', 'A(x)'
_INF = float("inf")
_DIGITS = frozenset("0123456789.")
# A simple expression: numbers and names (no call: no '(' after a name) joined by binary operators other
# than '^', on one line (its tokens' columns are offsets from the line's start). The operands are atomic, so
# a match never ends inside a number or a name; where an operator follows the match the expression goes on
# in a way the simple form does not cover, and the general parser reads it.
_S_OPERAND = rf"(?>{_NUMBER}|{_NAME_P}(?![ \t\f\r\n]*\())"
_S_OP = r"(?:\|\||\||&&|&|==|!=|<=|>=|<|>|-(?!>)|[+*/%])"
_S_EXPR = rf"{_S_OPERAND}(?:[ \t]*{_S_OP}[ \t]*{_S_OPERAND})*"
_SIMPLE_EXPR = re.compile(rf"[ \t\f\r\n]*({_S_EXPR})")
# a call's arguments when every one is simple: up to and including the ')'
_SIMPLE_LIST = re.compile(rf"[ \t]*(({_S_EXPR})(?:[ \t]*,[ \t]*{_S_EXPR})*)[ \t]*\)")
# the tokens of simple expressions: (white space before, number, name, operator, comma)
_S_TOKEN = re.compile(rf"([ \t]*)(?:({_NUMBER})|({_NAME})|({_S_OP})|(,))")
# A production on one line in its commonest form, in one match: one module as the predecessor (a run, or a call
# of names), a simple condition, a successor of runs, symbols other than '(' ')' and calls of simple arguments,
# and a simple weight. The successor's items are read again by _PS_ITEM: white space before; a run or symbol
# and, where it is a call, its '(' and either one argument of one or two operands (with the white space around
# each part) or its simple arguments and the white space after them; or a bracket or "'". Anything else
# (contexts, groups, timed modules, several lines, a general expression) is read by the general path.
_S_ARGS = rf"[ \t]*(?:{_S_EXPR}(?:[ \t]*,[ \t]*{_S_EXPR})*)?"
_CALLSYM = r"[+\-&^\\\/|!%.,~$*@?]"  # the symbols CALL_OPEN takes ('[', ']' and "'" take no parameters)
_PS_ITEM = re.compile(
    rf"([ \t]*)(?:({_RUN_P}|{_CALLSYM})(?:(\()(?:([ \t]*)({_S_OPERAND})([ \t]*)(?:({_S_OP})([ \t]*)({_S_OPERAND})"
    rf"([ \t]*))?\)|({_S_ARGS})([ \t]*)\)))?|([\[\]']))")
_PRODUCTION = re.compile(
    rf"({_RUN_P})(?:\(([ \t]*{_NAME_P}[ \t]*(?:,[ \t]*{_NAME_P}[ \t]*)*)\))?"
    rf"[ \t]*(?::[ \t]*({_S_EXPR})[ \t]*)?->"
    rf"((?:[ \t]*(?:(?:{_RUN_P}|{_CALLSYM})(?:\({_S_ARGS}[ \t]*\))?|[\[\]']))*)"
    rf"[ \t]*(?::[ \t]*({_S_EXPR})[ \t]*)?;")
_PARAM = re.compile(rf"[ \t,]*({_NAME})")
_XWORD = re.compile(_WS + rf"(?:(->)|({_CALL_OPEN})(?:[ \t]*(?:({_NUMBER})|({_NAME}))[ \t]*(\))|"
                    rf"[ \t]*({_S_EXPR}(?:[ \t]*,[ \t]*{_S_EXPR})*)[ \t]*(\)))?|(,)|({_RUN})|({_SYMCHAR})|"
                    rf"([<>;():={{}}])|(\S))")
_MT = new_template  # (the name the word readers use)


def _slot_setters(cls, names: str) -> tuple:
    fields = names.split()
    assert [f.name for f in dataclasses.fields(cls)] == fields, f"{cls.__name__}'s fields changed"
    return tuple(getattr(cls, f).__set__ for f in fields)  # (line and column: slots of Expr)


_BIN_SLOTS = _slot_setters(Binary, "line column op left right")
_NUM_SLOTS = _slot_setters(Num, "line column value")
_VAR_SLOTS = _slot_setters(Var, "line column name")


def _num(line: int, column: int, value: float, _new=object.__new__, _slots=_NUM_SLOTS) -> Num:
    """``Num(line, column, value)``, filled as :func:`_MT` fills a template (axioms hold many numbers)."""
    e = _new(Num)
    set_line, set_column, set_value = _slots
    set_line(e, line)
    set_column(e, column)
    set_value(e, value)
    return e


def _bin(line: int, column: int, op: str, left, right, _new=object.__new__, _slots=_BIN_SLOTS) -> Binary:
    """``Binary(line, column, op, left, right)``, filled as :func:`_num` fills a number."""
    e = _new(Binary)
    set_line, set_column, set_op, set_left, set_right = _slots
    set_line(e, line)
    set_column(e, column)
    set_op(e, op)
    set_left(e, left)
    set_right(e, right)
    return e


def _var(line: int, column: int, name: str, _new=object.__new__, _slots=_VAR_SLOTS) -> Var:
    """``Var(line, column, name)``, filled as :func:`_num` fills a number."""
    e = _new(Var)
    set_line, set_column, set_name = _slots
    set_line(e, line)
    set_column(e, column)
    set_name(e, name)
    return e

_OPS = {  # operator text -> (precedence level, lark token type)
    "||": (0, "expr__OROP"), "|": (0, "expr__OROP"), "&&": (1, "expr__ANDOP"), "&": (1, "expr__ANDOP"),
    "==": (2, "expr__EQOP"), "!=": (2, "expr__EQOP"), "<=": (3, "expr__RELOP"), ">=": (3, "expr__RELOP"),
    "<": (3, "expr__RELOP"), ">": (3, "expr__RELOP"), "+": (4, "expr__ADDOP"), "-": (4, "expr__ADDOP"),
    "*": (5, "expr__MULOP"), "/": (5, "expr__MULOP"), "%": (5, "expr__MULOP"),
}
_KEYWORDS = frozenset({"seed", "module", "equiv", "ignore", "resolve", "axiom", "set", "lsystem", "player",
                       "interpret", "meter", "sections"})

_new_str = str.__new__


def _constlike(e) -> bool:
    """A number, a signed number or a named constant: an operator over such operands only is a constant
    sub-expression the builder folds (``fold_constant_parts``), so the expression is not left unchecked."""
    t = type(e)
    return t is Num or (t is Unary and type(e.operand) is Num) or (t is Var and e.name in CONSTANTS)


def _simple_exprs(p, tokens: list, line: int, col: int) -> tuple[list, int]:
    """The Exprs of simple expressions separated by commas (``_S_TOKEN`` tuples, the first at column ``col``
    of ``line`` less its white space), and the deepest: the trees :meth:`_Parser._xbinary` builds, with the
    same names and dirt recorded on ``p``."""
    operands: list = []  # per expression: atoms and operators alternating
    exprs: list = []
    depth = 0
    names = p.xnames
    for ws, num, name, op, _comma in tokens:
        col += len(ws)
        if num:
            v = float(num)
            if v == _INF:
                p.xdirty = True
            operands.append(_num(line, col, v))
            col += len(num)
        elif name:
            names.append(name)
            operands.append(_var(line, col, name))
            col += len(name)
        elif op:
            operands.append(op)
            col += len(op)
        else:
            e, d = _climb(p, operands)
            exprs.append(e)
            if d > depth:
                depth = d
            operands = []
            col += 1
    e, d = _climb(p, operands)
    exprs.append(e)
    return exprs, (d if d > depth else depth)


def _climb(p, items: list) -> tuple:
    """The Expr of ``items`` (atom, operator, atom, ...) by precedence, left-associative, and its depth."""
    if len(items) == 1:
        return items[0], 0
    if len(items) == 3:
        left, op, right = items
        if _constlike(left) and _constlike(right):
            p.xdirty = True
        return _bin(left.line, left.column, op, left, right), 1
    at = [0]

    def level(lvl: int):
        i = at[0]
        left, depth = items[i], 0
        i += 1
        while i < len(items):
            op = items[i]
            olvl = _OPS[op][0]
            if olvl < lvl:
                break
            at[0] = i + 1
            right, d2 = level(olvl + 1)
            i = at[0]
            if _constlike(left) and _constlike(right):
                p.xdirty = True
            left = _bin(left.line, left.column, op, left, right)
            depth = (depth if depth > d2 else d2) + 1
        at[0] = i
        return left, depth

    return level(0)


class FastParseError(Exception):
    """The fast parser stopped: ``keep`` are the (start, end) ranges of the text lark needs to find the same
    first error at the same place (the enclosing blocks' headers, and everything from the statement before
    the one that failed onwards)."""

    def __init__(self, keep: list[tuple[int, int]]):
        super().__init__("syntax error")
        self.keep = keep


class _Fail(Exception):
    pass


def window_text(text: str, keep: list[tuple[int, int]]) -> str:
    """``text`` with every character outside ``keep`` except newlines made a space: lark parses it to the
    same first error at the same line and column as the whole text, in time proportional to what is kept."""
    out: list[str] = []
    at = 0
    for start, end in keep:
        if start > at:
            gap = text[at:start]
            out.append(re.sub(r"[^\n]", " ", gap))
        out.append(text[start:end])
        at = end
    if at < len(text):
        out.append(re.sub(r"[^\n]", " ", text[at:]))
    return "".join(out)


class _Parser:
    __slots__ = ("text", "lpos", "line", "lstart", "depth", "starts", "headers", "trees", "xnames", "xdirty",
                 "wpure", "wbalanced", "reuse", "records")

    def __init__(self, text: str, trees: bool):
        self.text = text
        self.trees = trees  # lark's trees everywhere, or expressions as Expr nodes and bare word tokens
        self.lpos = 0  # the offset up to which line and lstart are known
        self.line = 1
        self.lstart = 0  # offset of the first character of the current line
        self.depth = 0  # deepest expression (lark's check_expr_depth counting)
        self.starts: list[int] = []  # first offset of each statement at the current block level
        self.headers: list[tuple[int, int]] = []  # (start, end) of each enclosing 'lsystem ... {'
        # What the model builder need not check again (see :class:`Checked`): the names the expressions read
        # since a caller reset the list, and whether any part may fail a check or a fold (a call, a string,
        # a number too large, a constant sub-expression other than a signed number)
        self.xnames: list[str] = []
        self.xdirty = False
        # the last word read as templates: all its modules made (no run to split, no timed module), and
        # its '[' ']' balanced with no timed module in it (the runs left to split make no brackets)
        self.wpure = True
        self.wbalanced = True
        # top-level statements already read from the same text at the same place (see fast_parse), and
        # those read now: (start, end, tree, deepest expression)
        self.reuse: dict[int, tuple[int, Tree, int]] = {}
        self.records: list[tuple[int, int, Tree, int]] = []

    # ---- tokens and positions
    def _tok(self, typ: str, s: int, e: int) -> Token:
        text = self.text
        if s != self.lpos:
            lpos = self.lpos
            nl = text.count("\n", lpos, s)
            if nl:
                self.line += nl
                self.lstart = text.rfind("\n", lpos, s) + 1
            self.lpos = s
        value = text[s:e]
        t = _new_str(Token, value)
        t.type = typ
        t.value = value
        t.start_pos = s
        t.end_pos = e
        t.line = t.end_line = self.line
        t.column = s - self.lstart + 1
        t.end_column = e - self.lstart + 1
        return t

    def _lc(self, s: int) -> tuple[int, int]:
        """Line and column of offset ``s`` (at or after every position asked before)."""
        if s != self.lpos:
            text = self.text
            lpos = self.lpos
            nl = text.count("\n", lpos, s)
            if nl:
                self.line += nl
                self.lstart = text.rfind("\n", lpos, s) + 1
            self.lpos = s
        return self.line, s - self.lstart + 1

    @staticmethod
    def _meta(first, last) -> Meta:
        """A node's position from its first and last token or node (lark's propagate_positions)."""
        m = Meta()
        m.empty = False
        m.line, m.column, m.start_pos = first.line, first.column, first.start_pos
        m.end_line, m.end_column, m.end_pos = last.end_line, last.end_column, last.end_pos
        return m

    def _expect(self, pos: int, char: str, typ: str | None) -> tuple[Token | None, int]:
        """The punctuation ``char`` at ``pos`` (a Token when it is kept in the tree), and the offset after it."""
        m = _PUNCT.match(self.text, pos)
        if m is None or m.group(m.lastindex) != char:
            raise _Fail
        s, e = m.span(m.lastindex)
        return (self._tok(typ, s, e) if typ else None), e

    def _punct(self, pos: int) -> tuple[str | None, int, int]:
        m = _PUNCT.match(self.text, pos)
        if m is None:
            return None, pos, pos
        s, e = m.span(m.lastindex)
        return m.group(m.lastindex), s, e

    # ---- expressions
    def expr(self, pos: int) -> tuple[Tree, int]:
        if self.trees:
            tree, pos, depth = self._binary(pos, 0)
        else:
            tree, pos, depth, _line, _col, _m = self._xsimple(pos) or self._xbinary(pos, 0)
        if depth > self.depth:
            self.depth = depth
        return tree, pos

    # -- the same grammar building Expr nodes directly (what expr.from_tree makes of lark's trees)
    def _xsimple(self, pos: int):
        """:meth:`_xbinary` at level 0 for a simple expression (``_SIMPLE_EXPR``) in one match and one token
        scan, or None where the expression is not simple (nothing recorded)."""
        text = self.text
        m = _SIMPLE_EXPR.match(text, pos)
        if m is None:
            return None
        s, e = m.span(1)
        after = _OPERATOR.match(text, e)
        if after is not None and after.lastindex == 2:
            return None
        line, col = self._lc(s)
        exprs, depth = _simple_exprs(self, _S_TOKEN.findall(text, s, e), line, col)
        return exprs[0], e, depth, line, col, after

    def _xbinary(self, pos: int, level: int):
        """(Expr, offset after it, depth, line, column, the ``_OPERATOR`` match after it or None): each
        level hands the operator it stopped at to the one above, so no operator is matched twice."""
        left, pos, depth, line, col, m = self._xunary(pos)
        while True:
            if m is None or m.lastindex != 2:  # (a '^' was taken by _xunary)
                return left, pos, depth, line, col, m
            op = m.group(2)
            lvl = _OPS[op][0]
            if lvl < level:
                return left, pos, depth, line, col, m
            right, pos, d2, _l, _c, m = self._xbinary(m.end(2), lvl + 1)
            if _constlike(left) and _constlike(right):
                self.xdirty = True
            left = _bin(line, col, op, left, right)
            depth = (depth if depth > d2 else d2) + 1

    def _xunary(self, pos: int):
        text = self.text
        m = _OPERAND.match(text, pos)
        if m is None:
            raise _Fail
        k = m.lastindex
        if k != 5:  # the common case: an atom without unary operators, maybe no power
            atom, pos, depth, line, col = self._xatom(m, k)
            m = _OPERATOR.match(text, pos)
            if m is None or m.group(m.lastindex) != "^":
                return atom, pos, depth, line, col, m
            chain: list = [([], atom, pos, depth, line, col)]
            pos = m.end(m.lastindex)
        else:
            chain = []  # (unary operators before the atom, atom, offset after it, its depth, line, column)
        while True:
            unops: list = []
            while True:
                m = _OPERAND.match(text, pos)
                if m is None:
                    raise _Fail
                k = m.lastindex
                if k != 5:
                    break
                s = m.start(5)
                unops.append((m.group(5), *self._lc(s)))
                pos = s + 1
            chain.append((unops, *self._xatom(m, k)))
            pos = chain[-1][2]
            m = _OPERATOR.match(text, pos)
            if m is None or m.group(m.lastindex) != "^":
                break
            pos = m.end(m.lastindex)
        last = len(chain) - 1
        _u, acc, _p, depth, line, col = chain[last]
        for i in range(last, -1, -1):
            unops, atom, _p, datom, line, col = chain[i]
            if i < last:
                if _constlike(atom) and _constlike(acc):
                    self.xdirty = True
                acc = Binary(line, col, "^", atom, acc)
                depth = (datom if datom > depth else depth) + 1
            for op, uline, ucol in reversed(unops):
                if type(acc) is not Num and _constlike(acc):
                    self.xdirty = True
                acc = Unary(uline, ucol, op, acc)
                depth += 1
                line, col = uline, ucol
        return acc, pos, depth, line, col, m

    def _xatom(self, m: re.Match, k: int):
        """(Expr, offset after it, depth, line, column where it starts, parentheses included)."""
        s, e = m.span(k)
        line, col = self._lc(s)
        text = self.text
        if k == 1:
            v = float(text[s:e])
            if v == _INF:
                self.xdirty = True
            return _num(line, col, v), e, 0, line, col
        if k == 3:
            after = text[e:e + 1]
            if after == "(":
                pe = e + 1
            elif after and after in _WS_CHARS and (call := _CALL_AFTER.match(text, e)) is not None:
                pe = call.end()
            else:
                self.xnames.append(text[s:e])
                return _var(line, col, text[s:e]), e, 0, line, col
            self.xdirty = True
            args, pos, depth = self._xargs(pe)
            return Call(line, col, text[s:e], tuple(args or ())), pos, depth + 1, line, col
        if k == 2:
            self.xdirty = True
            return Str(line, col, text[s + 1:e - 1]), e, 0, line, col
        inner, pos, depth, _l, _c, _m = self._xbinary(e, 0)
        what, ps, pe = self._punct(pos)
        if what != ")":
            raise _Fail
        return inner, pe, depth + 1, line, col

    def _xargs(self, pos: int):
        """``[args] RPAR``: the argument Exprs (None when there are none), the offset after ')', the depth."""
        m = _ONE_ARG.match(self.text, pos)
        if m is not None:
            k = m.lastindex
            s = m.start(k)
            line, col = self._lc(s)
            if k == 1:
                v = float(m.group(1))
                if v == _INF:
                    self.xdirty = True
                return [_num(line, col, v)], m.end(), 0
            self.xnames.append(m.group(2))
            return [_var(line, col, m.group(2))], m.end(), 0
        m = _SIMPLE_LIST.match(self.text, pos)
        if m is not None:  # simple expressions only, on one line: one token scan
            s, e = m.span(1)
            line, col = self._lc(s)
            args, depth = _simple_exprs(self, _S_TOKEN.findall(self.text, s, e), line, col)
            if depth > self.depth:
                self.depth = depth
            return args, m.end(), depth
        what, ps, pe = self._punct(pos)
        if what == ")":
            return None, pe, 0
        args = []
        depth = 0
        while True:
            e, pos, d, _l, _c, _m = self._xbinary(pos, 0)
            if d > depth:
                depth = d
            args.append(e)
            what, ps, pe = self._punct(pos)
            if what == ",":
                pos = pe
                continue
            if what == ")":
                if depth > self.depth:
                    self.depth = depth
                return args, pe, depth
            raise _Fail

    def _call_module(self, s: int, e: int) -> tuple[Tree, int]:
        tok = self._tok("CALL_OPEN", s, e)
        if self.trees:
            args, rpar, e, _d = self._args(e)
            return Tree("call_module", [tok, args, rpar]), e
        args, e, _d = self._xargs(e)
        return Tree("call_module", [tok, Tree("args", args) if args else None, None]), e

    def _binary(self, pos: int, level: int) -> tuple[Tree, int, int]:
        left, pos, depth = self._unary(pos)
        text = self.text
        while True:
            m = _OPERATOR.match(text, pos)
            if m is None or m.lastindex != 2:
                return left, pos, depth
            op = m.group(2)
            if op == "^":  # only after an atom, handled in _unary
                return left, pos, depth
            lvl, typ = _OPS[op]
            if lvl < level:
                return left, pos, depth
            s, e = m.span(2)
            optok = self._tok(typ, s, e)
            right, pos, d2 = self._binary(e, lvl + 1)
            left = Tree("expr__binop", [left, optok, right], self._meta(left.meta, right.meta))
            depth = (depth if depth > d2 else d2) + 1

    def _unary(self, pos: int) -> tuple[Tree, int, int]:
        """``UNOP* atom (^ UNOP* atom)*``, right-associative powers, built without recursion."""
        text = self.text
        chain: list[tuple[list[Token], Tree]] = []  # (unary operators before the atom, atom)
        carets: list[Token] = []
        while True:
            unops: list[Token] = []
            while True:
                m = _OPERAND.match(text, pos)
                if m is None:
                    raise _Fail
                k = m.lastindex
                if k != 5:
                    break
                s, e = m.span(5)
                unops.append(self._tok("expr__UNOP", s, e))
                pos = e
            atom, pos, depth_atom = self._atom(m, k)
            chain.append((unops, atom, depth_atom))
            m = _OPERATOR.match(text, pos)
            if m is None or m.group(m.lastindex) != "^":
                break
            s, e = m.span(m.lastindex)
            carets.append(self._tok("expr__POWOP", s, e))
            pos = e
        unops, acc, depth = chain[-1]
        for i in range(len(chain) - 1, -1, -1):
            unops = chain[i][0]
            if i < len(chain) - 1:
                atom, datom = chain[i][1], chain[i][2]
                acc = Tree("expr__binop", [atom, carets[i], acc], self._meta(atom.meta, acc.meta))
                depth = (datom if datom > depth else depth) + 1
            for u in reversed(unops):
                acc = Tree("expr__unop", [u, acc], self._meta(u, acc.meta))
                depth += 1
        return acc, pos, depth

    def _atom(self, m: re.Match, k: int) -> tuple[Tree, int, int]:
        s, e = m.span(k)
        if k == 1:
            tok = self._tok("NUMBER", s, e)
            return Tree("expr__number", [tok], self._meta(tok, tok)), e, 0
        if k == 3:
            tok = self._tok("NAME", s, e)
            what, ps, pe = self._punct(e)
            if what != "(":
                return Tree("expr__var", [tok], self._meta(tok, tok)), e, 0
            lpar = self._tok("LPAR", ps, pe)
            args, rpar, pos, depth = self._args(pe)
            return Tree("expr__call", [tok, lpar, args, rpar], self._meta(tok, rpar)), pos, depth + 1
        if k == 2:
            tok = self._tok("STRING", s, e)
            return Tree("expr__string", [tok], self._meta(tok, tok)), e, 0
        # k == 4: a parenthesised expression
        lpar = self._tok("LPAR", s, e)
        inner, pos, depth = self._binary(e, 0)
        what, ps, pe = self._punct(pos)
        if what != ")":
            raise _Fail
        rpar = self._tok("RPAR", ps, pe)
        return Tree("expr__atom", [lpar, inner, rpar], self._meta(lpar, rpar)), pe, depth + 1

    def _args(self, pos: int) -> tuple[Tree | None, Token, int, int]:
        """``[args] RPAR`` after an opening parenthesis: the args tree (None when empty) and the ')'."""
        what, ps, pe = self._punct(pos)
        if what == ")":
            return None, self._tok("RPAR", ps, pe), pe, 0
        children: list = []
        depth = 0
        while True:
            e, pos, d = self._binary(pos, 0)
            if d > depth:
                depth = d
            children.append(e)
            what, ps, pe = self._punct(pos)
            if what == ",":
                children.append(self._tok("COMMA", ps, pe))
                pos = pe
                continue
            if what == ")":
                rpar = self._tok("RPAR", ps, pe)
                if depth > self.depth:
                    self.depth = depth
                return Tree("args", children, self._meta(children[0].meta, children[-1].meta)), rpar, pe, depth
            raise _Fail

    # ---- words
    def word(self, pos: int, first=None, templates: bool = False) -> tuple[list, int]:
        """Items of a word from ``pos`` up to (not including) the first token that cannot continue it.
        ``first`` is an already matched first item's regex match (statement starts).

        Without ``trees`` an item is a tuple ``(kind, text, line, column, args)`` (kind "run", "sym",
        "call_module", "(" or ")"; groups flattened into their parentheses, as the model builder reads them)
        or a ``timed`` tree. With ``templates`` (axioms and successors) a module whose reading needs no
        declared names (a symbol, a group's parenthesis, one letter, a call of one letter or symbol) is its
        :class:`ModuleTemplate` already; ``wpure`` and ``wbalanced`` then tell the builder what is left."""
        if not self.trees:
            return self._word_items(pos, first, templates)
        text = self.text
        trees = self.trees
        items: list = []
        stack: list[list] = []  # open groups: their children so far (trees), or their '(' (tuples)
        cur = items
        while True:
            if first is not None:
                m, first = first, None
            else:
                m = _WORD.match(text, pos)
                if m is None:
                    break
            k = m.lastindex
            s, e = m.span(k)
            if k == _W_ARROW and not items and not stack:
                # where a word starts, '->' cannot come (lark's lexer does not try it): it is the symbol '-'
                k, e = _W_SYM, s + 1
            if k == _W_RUN or k == _W_SYM or k == _W_TCOMMA:
                if trees:
                    tok = self._tok("RUN" if k == _W_RUN else ("SYMCHAR" if k == _W_SYM else "TCOMMA"), s, e)
                    cur.append(Tree("run" if k == _W_RUN else "sym", [tok]))
                else:
                    cur.append(("run" if k == _W_RUN else "sym", text[s:e], *self._lc(s), None))
            elif k == _W_CALL:
                if trees:
                    node, e = self._call_module(s, e)
                    cur.append(node)
                else:
                    line, col = self._lc(s)
                    args, after, _d = self._xargs(e)
                    cur.append(("call_module", text[s:e], line, col, tuple(args or ())))
                    e = after
            elif k == _W_PUNCT:
                c = m.group(k)
                if c == "(":
                    timed = self._timed(s, e)
                    if timed is not None:
                        cur.append(timed[0])
                        pos = timed[1]
                        continue
                    if trees:
                        group = [self._tok("LPAR", s, e)]
                        stack.append(cur)
                        cur.append(group)  # replaced by the group tree when it closes
                        cur = group
                    else:
                        stack.append(cur)
                        cur.append(("(", "(", *self._lc(s), None))
                elif c == ")" and stack:
                    if trees:
                        cur.append(self._tok("RPAR", s, e))
                        parent = stack.pop()
                        parent[-1] = Tree("group", cur)
                        cur = parent
                    else:
                        stack.pop()
                        cur.append((")", ")", *self._lc(s), None))
                else:
                    break
            else:
                break
            pos = e
        if stack:
            raise _Fail
        return items, (m.start(m.lastindex) if m is not None else pos)

    def _word_items(self, pos: int, first, templates: bool = False) -> tuple[list, int]:
        """:meth:`word` without ``trees`` (the model builder's path): the same items, read by one regex
        iterator (a call with one number or name in its parentheses is one match), with the line tracking
        in locals (a megabyte axiom is 400 000 items): the line changes only past the next newline."""
        text = self.text
        items: list = []
        append = items.append
        opened = 0  # open groups (their '(' and ')' are items of the flat list)
        if first is not None:
            pos = first.start(first.lastindex)
        lpos, line, lstart = self.lpos, self.line, self.lstart
        if pos > lpos:
            nl = self.text.count("\n", lpos, pos)
            if nl:
                line += nl
                lstart = text.rfind("\n", lpos, pos) + 1
            lpos = pos
        find = text.find
        nl = find("\n", lpos)
        if nl < 0:
            nl = len(text)
        pure = True
        brackets = 0  # '[' open, or -1 once a ']' came without one
        stop = None  # where the word ends: the offset of the token that cannot continue it
        while stop is None:
            m = None
            for m in _XWORD.finditer(text, pos):
                k = m.lastindex
                if templates and (k == _X_SYM or k == _X_RUN or k == _X_TCOMMA):  # the commonest first
                    s, e = m.span(k)
                    if s > nl:
                        line += text.count("\n", nl, s)
                        lstart = text.rfind("\n", nl, s) + 1
                        nl = find("\n", s)
                        if nl < 0:
                            nl = len(text)
                    if e - s == 1:  # a symbol, a ',' or one letter: its module
                        c = text[s]
                        if brackets >= 0 and (c == "[" or c == "]"):
                            brackets += 1 if c == "[" else -1
                        append(_MT(c, None, line, s - lstart + 1))
                    else:  # split by the declared names: the builder reads it
                        append(("run", text[s:e], line, s - lstart + 1, None))
                        pure = False
                    continue
                s = m.start(k) if k != _X_ARG_END and k != _X_LIST_END else m.start(_X_CALL)
                if s > nl:  # past a newline: find the line
                    line += text.count("\n", nl, s)
                    lstart = text.rfind("\n", nl, s) + 1
                    nl = find("\n", s)
                    if nl < 0:
                        nl = len(text)
                if k == _X_ARG_END:  # 'F(1)', 'A(x)'
                    head = m.group(_X_CALL)
                    if m.start(_X_NUM) >= 0:
                        v = float(m.group(_X_NUM))
                        if v == _INF:
                            self.xdirty = True
                        arg = _num(line, m.start(_X_NUM) - lstart + 1, v)
                    else:
                        self.xnames.append(m.group(_X_NAME))
                        arg = _var(line, m.start(_X_NAME) - lstart + 1, m.group(_X_NAME))
                    if templates and len(head) == 2:
                        append(_MT(head[0], (arg,), line, s - lstart + 1))
                    else:
                        append(("call_module", head, line, s - lstart + 1, (arg,)))
                        pure = False
                    continue
                if k == _X_LIST_END:  # 'A(3, 4)', 'P(x+1)': simple arguments, on this line
                    head = m.group(_X_CALL)
                    ls = m.start(_X_LIST)
                    args, depth = _simple_exprs(self, _S_TOKEN.findall(text, ls, m.end(_X_LIST)), line,
                                                ls - lstart + 1)
                    if depth > self.depth:
                        self.depth = depth
                    if templates and len(head) == 2:
                        append(_MT(head[0], tuple(args), line, s - lstart + 1))
                    else:
                        append(("call_module", head, line, s - lstart + 1, tuple(args)))
                        pure = False
                    continue
                if k == _X_RUN or k == _X_SYM or k == _X_TCOMMA:
                    if not templates:
                        append(("run" if k == _X_RUN else "sym", m.group(k), line, s - lstart + 1, None))
                    elif k == _X_RUN and m.end(k) - s > 1:  # split by the declared names: the builder reads it
                        append(("run", m.group(k), line, s - lstart + 1, None))
                        pure = False
                    else:
                        c = m.group(k)
                        if k == _X_SYM and brackets >= 0:
                            if c == "[":
                                brackets += 1
                            elif c == "]":
                                brackets -= 1
                        append(_MT(c, None, line, s - lstart + 1))
                    continue
                if k == _X_ARROW:
                    if items or opened:
                        stop = s
                        break
                    # where a word starts, '->' cannot come (lark's lexer does not try it): it is the symbol '-'
                    append(_MT("-", None, line, s - lstart + 1) if templates else
                           ("sym", "-", line, s - lstart + 1, None))
                    pos = s + 1
                    break
                if k == _X_CALL:  # its place before its arguments move the line tracking on
                    mline, mcol = line, s - lstart + 1
                    self.lpos, self.line, self.lstart = s, line, lstart
                    args, pos, _d = self._xargs(m.end(k))
                    lpos, line, lstart = self.lpos, self.line, self.lstart
                    head = m.group(k)
                    if templates and len(head) == 2:  # 'F(', '+(': the module is its one letter or symbol
                        append(_MT(head[0], tuple(args or ()), mline, mcol))
                    else:
                        append(("call_module", head, mline, mcol, tuple(args or ())))
                        pure = False
                    nl = find("\n", lpos)
                    if nl < 0:
                        nl = len(text)
                    break
                if k == _X_PUNCT:
                    c = m.group(k)
                    if c == "(":
                        self.lpos, self.line, self.lstart = s, line, lstart
                        timed = self._timed(s, m.end(k))
                        if timed is not None:
                            append(timed[0])
                            pure = False
                            brackets = -1  # its module may be a bracket: the builder checks them all
                            pos = timed[1]
                            lpos, line, lstart = self.lpos, self.line, self.lstart
                            nl = find("\n", lpos)
                            if nl < 0:
                                nl = len(text)
                            break
                        lpos, line, lstart = self.lpos, self.line, self.lstart
                        opened += 1
                    elif c == ")" and opened:
                        opened -= 1
                    else:
                        stop = s
                        break
                    append(_MT(c, None, line, s - lstart + 1) if templates else (c, c, line, s - lstart + 1, None))
                    continue
                stop = s  # anything else ends the word
                break
            else:  # only white space is left
                stop = m.end() if m is not None else pos
        self.lpos, self.line, self.lstart = lstart, line, lstart  # the line's start: its line is known
        if opened:
            raise _Fail
        self.wpure = pure
        self.wbalanced = brackets == 0
        return items, stop

    def _timed(self, ls: int, pos: int):
        """``( module , expr )`` with its '(' at ``ls``, or None when the group is not timed (nothing
        consumed; line tracking only moves forward, or is put back)."""
        text = self.text
        m = _WORD.match(text, pos)
        if m is None or m.lastindex not in (_W_RUN, _W_SYM, _W_CALL, _W_TCOMMA):
            return None
        k = m.lastindex
        s, after = m.span(k)
        if k == _W_CALL:  # find the end of the call's arguments by parsing them (again later if not timed)
            save = (self.lpos, self.line, self.lstart, self.depth)
            module, after = self._call_module(s, after)
            m2 = _WORD.match(text, after)
            if m2 is None or m2.lastindex != _W_TCOMMA:
                self.lpos, self.line, self.lstart, self.depth = save
                return None
            self.lpos, self.line, self.lstart, self.depth = save
        else:
            m2 = _WORD.match(text, after)
            if m2 is None or m2.lastindex != _W_TCOMMA:
                return None
        lpar = self._tok("LPAR", ls, ls + 1)
        if self.trees:
            if k == _W_CALL:
                module, after = self._call_module(s, m.end(k))
            else:
                typ = {_W_RUN: "RUN", _W_SYM: "SYMCHAR", _W_TCOMMA: "TCOMMA"}[k]
                module = Tree("run" if k == _W_RUN else "sym", [self._tok(typ, s, after)])
        elif k == _W_CALL:
            line, col = self._lc(s)
            args, _after, _d = self._xargs(m.end(k))
            module = ("call_module", m.group(k), line, col, tuple(args or ()))
        else:
            module = ("run" if k == _W_RUN else "sym", m.group(k), *self._lc(s), None)
        s, e = m2.span(_W_TCOMMA)
        comma = self._tok("TCOMMA", s, e)
        age, pos = self.expr(e)
        what, ps, pe = self._punct(pos)
        if what != ")":
            raise _Fail
        rpar = self._tok("RPAR", ps, pe)
        return Tree("timed", [lpar, module, comma, age, rpar]), pe

    # ---- statements
    def statements(self, pos: int, top: bool) -> tuple[list[Tree], int]:
        text = self.text
        stmts: list[Tree] = []
        outer_starts = self.starts
        self.starts = []
        while True:
            m = _WORD.match(text, pos)
            if m is None:
                if top and _END.match(text, pos):
                    self.starts = outer_starts
                    return stmts, len(text)
                raise _Fail
            k = m.lastindex
            s = m.start(k)
            if not top and k == _W_PUNCT and m.group(k) == "}":
                self.starts = outer_starts
                return stmts, s
            self.starts.append(s)
            if top:
                known = self.reuse.get(s)
                if known is not None:  # the same statement text at the same line and column
                    end, st, depth = known
                    self._lc(end)
                    if depth > self.depth:
                        self.depth = depth
                    self.records.append((s, end, st, depth))
                    stmts.append(st)
                    pos = end
                    continue
                outer_depth, self.depth = self.depth, 0
            if k == _W_RUN and m.group(k) in _KEYWORDS:
                st, pos = self.keyword(m.group(k), self._tok("", s, s), m.end(k))
            elif k == _W_RUN and m.group(k).startswith("live") and _LIVE.match(text, s):
                st, pos = self.live(self._tok("", s, s), s + 4)
            elif not self.trees:
                st, pos = self._xproduction(m, s)
            else:
                st, pos = self.production(m, self._tok("", s, s))  # the empty token: where it starts
            stmts.append(st)
            if top:
                self.records.append((s, pos, st, self.depth))
                if outer_depth > self.depth:
                    self.depth = outer_depth

    def _stmt(self, data: str, children: list, first: Token, last: Token) -> Tree:
        return Tree(data, children, self._meta(first, last))

    def _semi(self, pos: int) -> tuple[Token, int]:
        return self._expect(pos, ";", "SEMI")

    def keyword(self, kw: str, s: Token, pos: int) -> tuple[Tree, int]:
        """The statement the keyword ``kw`` opens (``s``: an empty token where it starts)."""
        text = self.text
        if kw == "axiom":
            _, pos = self._expect(pos, ":", None)
            self.xnames, self.xdirty = [], False
            items, pos = self.word(pos, None, True)
            if not items:
                raise _Fail
            word = Tree("word", items)
            if not self.trees:
                word.checked = self._checked()
            semi, pos = self._semi(pos)
            return self._stmt("axiom_stmt", [word, semi], s, semi), pos
        if kw == "set":
            m = _NAMEONLY.match(text, pos)
            if m is None:
                raise _Fail
            name = self._tok("NAME", *m.span(1))
            _, pos = self._expect(m.end(1), "=", None)
            e, pos = self.expr(pos)
            semi, pos = self._semi(pos)
            return self._stmt("set_stmt", [name, e, semi], s, semi), pos
        if kw == "seed":
            e, pos = self.expr(pos)
            semi, pos = self._semi(pos)
            return self._stmt("seed_stmt", [e, semi], s, semi), pos
        if kw == "module":
            if not self.trees:
                m = _MODULE_LIST.match(text, pos)
                if m is not None:  # the builder reads the names' text only: bare NAME tokens
                    names: list = []
                    for name in _NAME_RE.findall(text, *m.span(1)):
                        t = _new_str(Token, name)
                        t.type = "NAME"
                        t.value = name
                        names.append(t)
                    semi = self._tok("SEMI", m.end() - 1, m.end())
                    names.append(semi)
                    return self._stmt("module_stmt", names, s, semi), m.end()
            children: list = []
            while True:
                m = _NAMEONLY.match(text, pos)
                if m is None:
                    raise _Fail
                children.append(self._tok("NAME", *m.span(1)))
                what, ps, pe = self._punct(m.end(1))
                if what == ",":
                    children.append(self._tok("COMMA", ps, pe))
                    pos = pe
                    continue
                if what == ";":
                    semi = self._tok("SEMI", ps, pe)
                    children.append(semi)
                    return self._stmt("module_stmt", children, s, semi), pe
                raise _Fail
        if kw in ("equiv", "ignore"):
            children = []
            while True:
                m = _WSYM.match(text, pos)
                if m is None:
                    raise _Fail
                k = m.lastindex
                if k == 3:
                    if len(children) < (2 if kw == "equiv" else 1):
                        raise _Fail
                    semi = self._tok("SEMI", *m.span(3))
                    children.append(semi)
                    return self._stmt(f"{kw}_stmt", children, s, semi), m.end(3)
                children.append(self._tok("RUN" if k == 1 else "SYMCHAR", *m.span(k)))
                pos = m.end(k)
        if kw in ("resolve", "interpret"):
            m = (_STRATEGY if kw == "resolve" else _MODE).match(text, pos)
            if m is None:
                raise _Fail
            tok = self._tok("STRATEGY" if kw == "resolve" else "INTERPRET_MODE", *m.span(1))
            semi, pos = self._semi(m.end(1))
            return self._stmt(f"{kw}_stmt", [tok, semi], s, semi), pos
        if kw == "meter":
            m = _NUMONLY.match(text, pos)
            if m is None:
                raise _Fail
            num = self._tok("NUMBER", *m.span(1))
            _, pos = self._expect(m.end(1), "/", None)
            m = _NUMONLY.match(text, pos)
            if m is None:
                raise _Fail
            den = self._tok("NUMBER", *m.span(1))
            semi, pos = self._semi(m.end(1))
            return self._stmt("meter_stmt", [num, den, semi], s, semi), pos
        if kw == "sections":
            _, pos = self._expect(pos, ":", None)
            children = []
            while True:
                m = _RUNONLY.match(text, pos)
                if m is None:
                    break
                children.append(self._tok("RUN", *m.span(1)))
                pos = m.end(1)
            if not children:
                raise _Fail
            semi, pos = self._semi(pos)
            children.append(semi)
            return self._stmt("sections_stmt", children, s, semi), pos
        if kw == "player":
            m = _NAMEONLY.match(text, pos)
            if m is None:
                raise _Fail
            children = [self._tok("NAME", *m.span(1))]
            pos = m.end(1)
            what, ps, pe = self._punct(pos)
            system = None
            if what == ":":
                m = _NAMEONLY.match(text, pe)
                if m is None:
                    raise _Fail
                system = self._tok("NAME", *m.span(1))
                pos = m.end(1)
            children.append(system)
            while True:
                what, ps, pe = self._punct(pos)
                if what == ";":
                    semi = self._tok("SEMI", ps, pe)
                    children.append(semi)
                    return self._stmt("player_stmt", children, s, semi), pe
                if what != ",":
                    raise _Fail
                children.append(self._tok("COMMA", ps, pe))
                m = _NAMEONLY.match(text, pe)
                if m is None:
                    raise _Fail
                children.append(self._tok("NAME", *m.span(1)))
                e, pos = self.expr(m.end(1))
                children.append(e)
        # lsystem
        m = _LSYS_NAME.match(text, pos)
        if m is None:
            raise _Fail
        if m.lastindex == 1:
            node, pos = self._call_module(*m.span(1))
            children = node.children
            data = "lsystem_args_stmt"
        else:
            children = [self._tok("NAME", *m.span(2))]
            pos = m.end(2)
            data = "lsystem_stmt"
        _, pos = self._expect(pos, "{", None)
        self.headers.append((s.start_pos, pos))
        body, pos = self.statements(pos, False)
        self.headers.pop()
        m = _PUNCT.match(text, pos)
        if m is None or m.group(m.lastindex) != "}":
            raise _Fail
        close = self._tok("RBRACE", *m.span(m.lastindex))
        children.extend(body)
        return self._stmt(data, children, s, close), m.end(m.lastindex)

    def live(self, s: Token, pos: int) -> tuple[Tree, int]:
        """``live NAME = SOURCE([live_arg (, live_arg)*]);`` (lang/live_syntax.py reads it). Its arguments are
        always lark's trees (the statement is rare; live_binding reads an argument's position from its meta)."""
        text = self.text
        children: list = [self._tok("LIVE", s.start_pos, pos)]
        m = _NAMEONLY.match(text, pos)
        if m is None:
            raise _Fail
        children.append(self._tok("NAME", *m.span(1)))
        _, pos = self._expect(m.end(1), "=", None)
        m = _CALL_ONLY.match(text, pos)
        if m is None:
            raise _Fail
        children.append(self._tok("CALL_OPEN", *m.span(1)))
        pos = m.end(1)
        what, ps, pe = self._punct(pos)
        if what == ")":
            children += [None, self._tok("RPAR", ps, pe)]
        else:
            trees, self.trees = self.trees, True
            try:
                while True:
                    m = _LIVE_KEY.match(text, pos)
                    if m is not None:
                        key = self._tok("LIVE_KEY", *m.span(1))
                        e, pos = self.expr(m.end(1))
                        children.append(Tree("live_kw", [key, e], self._meta(key, e.meta)))
                    else:
                        e, pos = self.expr(pos)
                        children.append(Tree("live_pos", [e], self._meta(e.meta, e.meta)))
                    what, ps, pe = self._punct(pos)
                    if what == ",":
                        children.append(self._tok("COMMA", ps, pe))
                        pos = pe
                        continue
                    if what != ")":
                        raise _Fail
                    children.append(self._tok("RPAR", ps, pe))
                    break
            finally:
                self.trees = trees
        semi, pos = self._semi(pe)
        children.append(semi)
        return self._stmt("live_stmt", children, s, semi), pos

    def production(self, m: re.Match, s: Token) -> tuple[Tree, int]:
        """A production or a development function ``module = expr;`` (the statement starts with a word)."""
        items, pos = self.word(s.start_pos, m)
        if not items:
            raise _Fail
        what, ps, pe = self._punct_word(pos)
        if what == "=":
            head = items[0]
            if len(items) != 1 or (head[0] if type(head) is tuple else head.data) not in ("run", "sym", "call_module"):
                raise _Fail
            if type(head) is tuple:  # the development function's head as lark's tree: it is read as one
                head = self._head_tree(head)
                items = [head]
            e, pos = self.expr(pe)
            semi, pos = self._semi(pos)
            return self._stmt("devfn_stmt", [items[0], e, semi], s, semi), pos
        words = [Tree("word", items)]
        ops: list[Token] = []
        while what in ("<", ">"):
            if len(ops) == 2 or (ops and (ops[-1] == ">" or what == "<")):
                raise _Fail
            ops.append(self._tok("LT" if what == "<" else "GT", ps, pe))
            more, pos = self.word(pe)
            if not more:
                raise _Fail
            words.append(Tree("word", more))
            what, ps, pe = self._punct_word(pos)
        if not ops:
            pred = Tree("pred_plain", words)
        elif len(ops) == 2:
            pred = Tree("pred_both", [words[0], ops[0], words[1], ops[1], words[2]])
        else:
            pred = Tree("pred_left" if ops[0] == "<" else "pred_right", [words[0], ops[0], words[1]])
        cond = None
        if what == ":":
            cond, pos = self.expr(pe)
            what, ps, pe = self._punct_word(pos)
        if what != "->":
            raise _Fail
        arrow = self._tok("ARROW", ps, pe)
        items, pos = self.word(pe)
        succ = Tree("word", items) if items else None
        what, ps, pe = self._punct_word(pos)
        weight = None
        if what == ":":
            weight, pos = self.expr(pe)
            what, ps, pe = self._punct_word(pos)
        if what != ";":
            raise _Fail
        semi = self._tok("SEMI", ps, pe)
        return self._stmt("production", [pred, cond, arrow, succ, weight, semi], s, semi), pe

    def _checked(self) -> Checked:
        """What the expressions read since the last reset (the list handed over: later reads go to a new one)."""
        checked = Checked(self)
        self.xnames, self.xdirty = [], False
        return checked

    def _xproduction(self, m: re.Match, s: int) -> tuple[Tree, int]:
        """:meth:`production` for the model builder: no tokens (the builder reads none of a production's),
        the successor's modules made where they can be, and what the builder need not check again."""
        f = _PRODUCTION.match(self.text, s)
        if f is not None:
            return self._xproduction_line(f, s)
        line, col = self._lc(s)
        save = (self.lpos, self.line, self.lstart, self.depth)
        items, pos = self._word_items(s, m)
        if not items:
            raise _Fail
        what, ps, pe = self._punct_word(pos)
        if what == "=":  # a development function: read again as the trees it is read from
            self.lpos, self.line, self.lstart, self.depth = save
            return self.production(m, self._tok("", s, s))
        words = [Tree("word", items)]
        ops: list[str] = []
        while what in ("<", ">"):
            if len(ops) == 2 or (ops and (ops[-1] == ">" or what == "<")):
                raise _Fail
            ops.append(what)
            more, pos = self._word_items(pe, None)
            if not more:
                raise _Fail
            words.append(Tree("word", more))
            what, ps, pe = self._punct_word(pos)
        if not ops:
            pred = Tree("pred_plain", words)
        elif len(ops) == 2:
            pred = Tree("pred_both", [words[0], None, words[1], None, words[2]])
        else:
            pred = Tree("pred_left" if ops[0] == "<" else "pred_right", [words[0], None, words[1]])
        cond = cond_checked = None
        if what == ":":
            self.xnames, self.xdirty = [], False
            cond, pos = self.expr(pe)
            cond_checked = self._checked()
            what, ps, pe = self._punct_word(pos)
        if what != "->":
            raise _Fail
        self.xnames, self.xdirty = [], False
        items, pos = self._word_items(pe, None, True)
        succ = None
        if items:
            succ = Tree("word", items)
            succ.checked = self._checked()
        what, ps, pe = self._punct_word(pos)
        weight = None
        if what == ":":
            weight, pos = self.expr(pe)
            what, ps, pe = self._punct_word(pos)
        if what != ";":
            raise _Fail
        meta = Meta()
        meta.empty = False
        meta.line, meta.column, meta.start_pos = line, col, s
        meta.end_line, meta.end_column = self._lc(ps)
        meta.end_column += 1
        meta.end_pos = pe
        st = Tree("production", [pred, cond, None, succ, weight, None], meta)
        st.cond_checked = cond_checked
        return st, pe

    def _xproduction_line(self, f: re.Match, s: int) -> tuple[Tree, int]:
        """:meth:`_xproduction` of a production ``_PRODUCTION`` matched (one line, its commonest form): the
        same tree, the same names and dirt recorded, from one match and a scan of its successor's items."""
        text = self.text
        line, col = self._lc(s)
        lstart = s - col + 1
        head, params = f.group(1, 2)
        if params is None:
            pred = ("run", head, line, col, None)
        else:
            ps = f.start(2)
            if params.isidentifier():  # one name, no white space
                args = (_var(line, ps - lstart + 1, params),)
            else:
                args = tuple([_var(line, a.start(1) - lstart + 1, a.group(1)) for a in _PARAM.finditer(text, *f.span(2))])
            pred = ("call_module", head + "(", line, col, args)
        depth = 0
        cond = cond_checked = None
        cs, ce = f.span(3)
        if cs >= 0:
            self.xnames, self.xdirty = [], False
            self.wpure, self.wbalanced = params is None, True  # (what the predecessor's word left)
            exprs, depth = _simple_exprs(self, _S_TOKEN.findall(text, cs, ce), line, cs - lstart + 1)
            cond = exprs[0]
            cond_checked = self._checked()
        self.xnames, self.xdirty = [], False
        items: list = []
        c = f.start(4) - lstart + 1  # the column the next item's white space starts at
        pure, brackets, d = self._line_items(f.start(4), f.end(4), line, c, items, True, 0)
        if d > depth:
            depth = d
        self.wpure, self.wbalanced = pure, brackets == 0
        succ = None
        if items:
            succ = Tree("word", items)
            succ.checked = self._checked()
        weight = None
        ws_, we = f.span(5)
        if ws_ >= 0:
            exprs, d = _simple_exprs(self, _S_TOKEN.findall(text, ws_, we), line, ws_ - lstart + 1)
            weight = exprs[0]
            if d > depth:
                depth = d
        if depth > self.depth:
            self.depth = depth
        pe = f.end()
        meta = Meta()
        meta.empty = False
        meta.line, meta.column, meta.start_pos = line, col, s
        meta.end_line, meta.end_column, meta.end_pos = line, pe - lstart + 1, pe
        st = Tree("production", [Tree("pred_plain", [Tree("word", [pred])]), cond, None, succ, weight, None], meta)
        st.cond_checked = cond_checked
        return st, pe

    def _line_items(self, start: int, end: int, line: int, c: int, items: list, pure: bool, brackets: int):
        """Append to ``items`` the word items ``_PS_ITEM`` reads from ``start`` to ``end`` on ``line`` (``c``: the
        column at ``start``), made as :meth:`_word_items` makes them with ``templates``; (pure, brackets, the
        deepest argument) after them, ``brackets`` counted on as _word_items counts them."""
        append = items.append
        depth = 0
        names = self.xnames
        for ws, head, lpar, w1, a1, w2, op, w3, a2, w4, lst, tws, psym in _PS_ITEM.findall(self.text, start, end):
            c += len(ws)
            if lpar:
                ac = c + len(head) + 1
                if a1:  # one argument: an operand, or two joined by an operator
                    c1 = ac + len(w1)
                    if a1[0] in _DIGITS:
                        v = float(a1)
                        if v == _INF:
                            self.xdirty = True
                        x = _num(line, c1, v)
                    else:
                        names.append(a1)
                        x = _var(line, c1, a1)
                    if op:
                        c2 = c1 + len(a1) + len(w2) + len(op) + len(w3)
                        if a2[0] in _DIGITS:
                            v = float(a2)
                            if v == _INF:
                                self.xdirty = True
                            y = _num(line, c2, v)
                        else:
                            names.append(a2)
                            y = _var(line, c2, a2)
                        if _constlike(x) and _constlike(y):
                            self.xdirty = True
                        exprs = (_bin(line, c1, op, x, y),)
                        if depth < 1:
                            depth = 1
                        end = c2 + len(a2) + len(w4) + 1
                    else:
                        exprs = (x,)
                        end = c1 + len(a1) + len(w2) + 1
                else:
                    if lst.strip(" \t"):
                        exprs, d = _simple_exprs(self, _S_TOKEN.findall(lst), line, ac)
                        if d > depth:
                            depth = d
                        exprs = tuple(exprs)
                    else:
                        exprs = ()
                    end = ac + len(lst) + len(tws) + 1
                if len(head) == 1:
                    append(_MT(head, exprs, line, c))
                else:
                    append(("call_module", head + "(", line, c, exprs))
                    pure = False
                c = end
            elif psym:
                if brackets >= 0:
                    if psym == "[":
                        brackets += 1
                    elif psym == "]":
                        brackets -= 1
                append(_MT(psym, None, line, c))
                c += 1
            elif len(head) > 1:  # a run the builder splits by the declared names
                append(("run", head, line, c, None))
                pure = False
                c += len(head)
            else:
                append(_MT(head, None, line, c))
                c += 1
        return pure, brackets, depth

    @staticmethod
    def _head_tree(item: tuple) -> Tree:
        """A word item tuple as lark's module tree (a development function's head is read as a tree)."""
        kind, text, line, col, args = item
        tok = _new_str(Token, text)
        tok.type = {"run": "RUN", "sym": "TCOMMA" if text == "," else "SYMCHAR"}.get(kind, "CALL_OPEN")
        tok.value, tok.line, tok.column = text, line, col
        if kind != "call_module":
            return Tree(kind, [tok])
        return Tree("call_module", [tok, Tree("args", list(args)) if args else None, None])

    def _punct_word(self, pos: int) -> tuple[str | None, int, int]:
        """The token after a word: '<', '>', ':', '=', '->' or ';' (None for anything else)."""
        m = _WORD.match(self.text, pos)
        if m is None:
            return None, pos, pos
        k = m.lastindex
        if k == _W_ARROW or k == _W_PUNCT:
            s, e = m.span(k)
            return m.group(k), s, e
        return None, pos, pos


class Checked:
    """What the parser saw of a word's parameters or of an expression, so that the builder can leave out
    checks that would find nothing: ``names`` the names read, ``dirty`` whether anything else could fail
    a check or a fold; ``pure`` and ``balanced`` (words read as templates) as :attr:`_Parser.wpure` and
    :attr:`_Parser.wbalanced`."""

    __slots__ = ("names", "dirty", "pure", "balanced")

    def __init__(self, p: _Parser):
        self.names = p.xnames
        self.dirty = p.xdirty
        self.pure = p.wpure
        self.balanced = p.wbalanced

    def clean(self, known, constants=CONSTANTS) -> bool:
        """Every name read is in ``known`` or a constant and nothing else could fail."""
        if self.dirty:
            return False
        for n in self.names:
            if n not in known and n not in constants:
                return False
        return True


def fast_parse(text: str, trees: bool = False,
               reuse: dict[int, tuple[int, Tree, int]] | None = None) -> tuple[Tree, int]:
    """The lark tree of ``lsys.lark`` for ``text`` and its deepest expression (as ``check_expr_depth``
    counts); raises :class:`FastParseError` where the text is not a program.

    With ``trees`` the tree is lark's, node for node and position for position. Without, it is the same
    down to words and expressions, but an expression is the :class:`~lsys_studio.lang.expr.Expr` that
    ``expr.from_tree`` makes of lark's subtree, and a module without parameters is its bare token (what
    the model builder reads of them), so that no object is made only to be taken apart.

    ``reuse`` maps the offset of a top-level statement to (its end, its tree, its deepest expression) read
    before from the same text at the same line and column (lsys_parser finds them by comparing lines): a
    statement's tree depends on nothing else, so where the parser comes to one it takes it as it is.
    :func:`fast_parse_records` also gives the statements read, for the next parse to reuse."""
    return fast_parse_records(text, trees, reuse)[:2]


def fast_parse_records(text: str, trees: bool = False, reuse: dict[int, tuple[int, Tree, int]] | None = None
                       ) -> tuple[Tree, int, list[tuple[int, int, Tree, int]]]:
    """:func:`fast_parse`, and the top-level statements read: (start, end, tree, deepest expression)."""
    p = _Parser(text, trees)
    if reuse:
        p.reuse = reuse
    try:
        stmts, _ = p.statements(0, True)
    except (_Fail, RecursionError):
        keep = list(p.headers)
        starts = p.starts
        start = starts[-2] if len(starts) >= 2 else (p.headers[-1][1] if p.headers else 0)
        keep.append((start, len(text)))
        raise FastParseError(keep) from None
    return Tree("start", stmts), p.depth, p.records
