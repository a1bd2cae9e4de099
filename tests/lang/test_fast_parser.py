"""Issue 13 target 3: the hand-written ``.lsys`` parser gives what lark's path gives, exactly.

For every file in grammars/ and for random and mutated programs: the fast parser's tree (``trees=True``)
equals lark's node for node, token for token, position for position; and ``parse_lsys`` (fast parser,
lark on a window at a syntax error) equals ``parse_lsys_lark`` (lark on the whole text, the path before
the fast parser) field for field, spans, warnings and source text included, or both raise the same
message at the same place with the same caret.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lark import Token, Tree
from lark.exceptions import LarkError

from lsys_studio.errors import SourceError
from lsys_studio.lang.lsys_fast_parser import FastParseError, fast_parse, window_text
from lsys_studio.lang.lsys_parser import _parser, parse_lsys, parse_lsys_lark
from lsys_studio.lang.source import preprocess

GRAMMARS = sorted((Path(__file__).resolve().parents[2] / "grammars").rglob("*.lsys"))
_POSITIONS = ("line", "column", "end_line", "end_column", "start_pos", "end_pos")


def tree_difference(ref, got, path: str = "start") -> str | None:
    """Where two lark trees differ (data, children, token types, texts and positions, node positions)."""
    if isinstance(ref, Tree) != isinstance(got, Tree) or (ref is None) != (got is None):
        return f"{path}: {ref!r} vs {got!r}"
    if ref is None:
        return None
    if isinstance(ref, Tree):
        if str(ref.data) != str(got.data) or len(ref.children) != len(got.children):
            return f"{path}: {ref!r} vs {got!r}"
        if got._meta is not None and not got._meta.empty:  # statements and expressions carry positions
            for f in _POSITIONS:
                if getattr(ref.meta, f) != getattr(got.meta, f):
                    return f"{path}: meta.{f} {getattr(ref.meta, f)} vs {getattr(got.meta, f)}"
        for i, (a, b) in enumerate(zip(ref.children, got.children, strict=True)):
            found = tree_difference(a, b, f"{path}/{ref.data}[{i}]")
            if found:
                return found
        return None
    assert isinstance(ref, Token) and isinstance(got, Token)
    for f in ("type", "value", *_POSITIONS):
        if getattr(ref, f) != getattr(got, f):
            return f"{path}: token {ref!r} {f} {getattr(ref, f)!r} vs {getattr(got, f)!r}"
    return None


def model_difference(a, b, path: str = "model") -> str | None:
    """Where two models differ, every dataclass field compared (also those left out of ``==``: spans,
    warnings, source text)."""
    if type(a) is not type(b):
        return f"{path}: {type(a).__name__} vs {type(b).__name__}"
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            found = model_difference(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
            if found:
                return found
        return None
    if isinstance(a, (tuple, list)):
        if len(a) != len(b):
            return f"{path}: {len(a)} items vs {len(b)}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            found = model_difference(x, y, f"{path}[{i}]")
            if found:
                return found
        return None
    if isinstance(a, dict):
        return model_difference(list(a.items()), list(b.items()), path)
    if a != b and not (a != a and b != b):  # NaN equals NaN here
        return f"{path}: {a!r} vs {b!r}"
    return None


def _outcome(parse, text: str):
    try:
        return parse(text, "t.lsys")
    except SourceError as err:
        return ("error", str(err), [(d.line, d.column, d.length) for d in err.diagnostics])


def assert_same(text: str) -> None:
    """Both paths agree on ``text``: trees (when lark parses it) and models or errors."""
    expanded = None
    try:
        expanded = preprocess(text, "t.lsys").expanded
    except SourceError:
        pass
    if expanded is not None:
        try:
            ref = _parser().parse(expanded)
        except (LarkError, RecursionError):
            ref = None
        try:
            got = fast_parse(expanded, trees=True)[0]
        except FastParseError:
            got = None
        assert (ref is None) == (got is None), f"lark {'refuses' if ref is None else 'accepts'} {text!r}"
        if ref is not None:
            assert tree_difference(ref, got) is None, tree_difference(ref, got)
    found = model_difference(_outcome(parse_lsys_lark, text), _outcome(parse_lsys, text))
    assert found is None, f"{found}\n--- program:\n{text}"


@pytest.mark.parametrize("path", GRAMMARS, ids=lambda p: p.name)
def test_every_grammar_parses_to_the_same_tree_and_model(path):
    assert_same(path.read_text())


@pytest.mark.parametrize("path", GRAMMARS[::3], ids=lambda p: p.name)
def test_every_grammar_with_a_token_left_out_gives_the_same_error(path):
    """Each ';', ')', '->' or ':' left out in turn (at most 6 places a file): the same message and caret."""
    text = path.read_text()
    places = [i for i, c in enumerate(text) if c in ";):" or text.startswith("->", i)][:6]
    for i in places:
        width = 2 if text.startswith("->", i) else 1
        assert_same(text[:i] + text[i + width:])


NAMES = ["A", "B", "C", "F", "G", "X", "Ab", "P1", "x", "y", "k", "C#4", "e&", "Bb", "absN", "g_A", "sq",
         "axiom", "set", "seed", "lsystem", "all", "first", "F&", "incN", "m", "T", "age"]
SYMBOLS = list("+-[]&^\\/|!%.,~$*@?'")
NUMBERS = ["0", "1", "2.5", ".5", "1e3", "3.", "10", "0.25"]
OPS = ["+", "-", "*", "/", "%", "^", "<", ">", "<=", ">=", "==", "!=", "&&", "||", "&", "|"]
SPACE = st.sampled_from([" ", "", "  ", "\n", "\t", " \n "])


@st.composite
def expressions(draw, depth: int = 0) -> str:
    kind = draw(st.integers(0, 6 if depth < 3 else 1))
    if kind == 0:
        return draw(st.sampled_from(NUMBERS))
    if kind == 1:
        return draw(st.sampled_from(["x", "y", "k", "pi", "age", "T", "q"]))
    if kind == 2:
        return f"{draw(expressions(depth + 1))}{draw(SPACE)}{draw(st.sampled_from(OPS))}{draw(SPACE)}" \
               f"{draw(expressions(depth + 1))}"
    if kind == 3:
        return f"{draw(st.sampled_from(['-', '+', '!', '- -']))}{draw(expressions(depth + 1))}"
    if kind == 4:
        return f"({draw(expressions(depth + 1))})"
    if kind == 5:
        fn = draw(st.sampled_from(["sin", "max", "random", "floor", "min"]))
        args = draw(st.lists(expressions(depth + 1), max_size=3))
        return f"{fn}({', '.join(args)})"
    return draw(st.sampled_from(['"f.txt"', "x^2^y", "-x^2"]))


@st.composite
def modules(draw, depth: int = 0) -> str:
    kind = draw(st.integers(0, 5 if depth < 2 else 2))
    if kind == 0:
        return draw(st.sampled_from(NAMES))
    if kind == 1:
        return draw(st.sampled_from(SYMBOLS))
    if kind == 2:
        args = draw(st.lists(expressions(1), max_size=3))
        return f"{draw(st.sampled_from(NAMES + ['+', '-', '!']))}({', '.join(args)})"
    if kind == 3:
        return f"({draw(modules(depth + 1))}, {draw(expressions(1))})"
    return f"({draw(words(depth + 1, allow_empty=True))})"


@st.composite
def words(draw, depth: int = 0, allow_empty: bool = False) -> str:
    items = draw(st.lists(modules(depth), min_size=0 if allow_empty else 1, max_size=5))
    return draw(SPACE).join(items) if draw(st.booleans()) else " ".join(items)


@st.composite
def statements(draw, depth: int = 0) -> str:
    kind = draw(st.integers(0, 15 if depth == 0 else 9))
    sp = draw(SPACE)
    if kind <= 2:
        pred = draw(words())
        if draw(st.booleans()):
            pred = f"{draw(words())} < {pred}"
        if draw(st.booleans()):
            pred = f"{pred} > {draw(words())}"
        cond = f" : {draw(expressions())}" if draw(st.booleans()) else ""
        succ = draw(words(allow_empty=True))
        weight = f" : {draw(expressions())}" if draw(st.integers(0, 3)) == 0 else ""
        return f"{pred}{cond}{sp}->{sp}{succ}{weight};"
    if kind == 3:
        return f"axiom:{sp}{draw(words())};"
    if kind == 4:
        return f"set {draw(st.sampled_from(['k', 'steps', 'x', 'angle']))} ={sp}{draw(expressions())};"
    if kind == 5:
        return f"module {', '.join(draw(st.lists(st.sampled_from(['Ab', 'P1', 'incN', 'sq', 'q_r']), min_size=1, max_size=3)))};"
    if kind == 6:
        return draw(st.sampled_from(["equiv C D E;", "ignore + -;", "equiv , .;", "resolve specific-random;",
                                     "resolve first;", "seed 3;", "seed 1+1;", "sections: a b c;"]))
    if kind == 7:
        return f"g_A(x, age, T) ={sp}{draw(expressions())};"
    if kind == 8:
        return f"#define K {draw(expressions())}\nK -> K;" if depth == 0 else "axiom: C;"
    if kind == 9:
        return f"// a comment\n{draw(words())} -> /* gone */ F;"
    if kind == 10:
        body = " ".join(draw(st.lists(statements(1), max_size=3)))
        head = draw(st.sampled_from(["m", "B(x)", "B(x, y)", "m2"]))
        return f"lsystem {head} {{{sp}{body}{sp}}}"
    if kind == 11:
        opts = draw(st.lists(st.sampled_from([", channel 2", ", program \"Flute\"", ", velocity 0.5",
                                              ", transpose -12"]), max_size=2))
        return f"player p{draw(st.sampled_from(['', ': m']))}{''.join(opts)};"
    if kind == 12:
        return draw(st.sampled_from(["interpret all;", "interpret final;", "meter 3/4;", "meter 6 / 8;"]))
    if kind == 14:
        return draw(live_statements())
    return "axiom: (C E G) D;"


@st.composite
def live_statements(draw) -> str:
    """``live NAME = SOURCE(...)``: positional and named arguments (keys also as names: 'min(1, 2)')."""
    source = draw(st.sampled_from(["cc", "bend", "pressure", "velocity", "notes", "knob", "live"]))
    args = draw(st.lists(st.one_of(expressions(1), st.builds(
        lambda key, sp, e: f"{key}{sp}{e}", st.sampled_from(["default", "min", "max", "channel"]), SPACE,
        expressions(1)), st.sampled_from(["min(1, 2)", "max", "default -1", "channel 2", "1 + min"])),
        max_size=3))
    name = draw(st.sampled_from(["t", "live", "tension", "x", "k"]))
    return f"live {name}{draw(SPACE)}={draw(SPACE)}{source}({', '.join(args)});"


@st.composite
def programs(draw) -> str:
    stmts = draw(st.lists(statements(), min_size=1, max_size=7))
    if draw(st.booleans()):
        stmts.insert(0, "axiom: F;")
    return draw(st.sampled_from(["\n", " ", "\n\n"])).join(stmts) + draw(st.sampled_from(["", "\n"]))


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(programs())
def test_random_programs_give_equal_models_or_the_same_error(text):
    assert_same(text)


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(programs(), st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 2),
                                      st.sampled_from(list(";:()[]<>-,=.{}\n ") + ["->", "x", "F", "1"])),
                            min_size=1, max_size=3))
def test_mutated_programs_give_the_same_error_or_model(text, edits):
    for pos, kind, piece in edits:
        pos %= len(text) + 1
        if kind == 0:
            text = text[:pos] + piece + text[pos:]
        elif kind == 1:
            text = text[:pos] + text[pos + 1:]
        else:
            text = text[:pos] + piece + text[pos + 1:]
    assert_same(text)


def test_the_window_keeps_lines_and_columns():
    text = "axiom: F;\nF -> G;\nG -> (H\n"
    window = window_text(text, [(10, len(text))])
    assert len(window) == len(text) and window.count("\n") == text.count("\n")
    assert window.startswith(" " * 9 + "\n") and window.endswith("G -> (H\n")


def _productions(n: int, missing_semicolon_at: int | None = None) -> str:
    lines = ["module " + ", ".join(f"P{k}" for k in range(n)) + ";", "axiom: P0(0);"]
    lines += [f"P{k}(x) : x < {k} -> P{k}(x+1) [ + F(x) ] Q(x*2){'' if k == missing_semicolon_at else ';'}"
              for k in range(n)]
    return "\n".join(lines) + "\n"


def test_a_missing_semicolon_is_worded_as_lark_words_it_with_lark_run_on_a_window():
    text = _productions(300, missing_semicolon_at=150)
    assert_same(text)
    with pytest.raises(SourceError) as err:
        parse_lsys(text, "p.lsys")
    d = err.value.first
    assert (d.line, d.message) == (153, "missing ';' at the end of the statement")
    assert d.column == len(text.splitlines()[152]) + 1


def test_errors_inside_lsystem_blocks_are_found_on_a_window_that_keeps_the_block_header():
    body = "\n".join(f"  A{k} -> B;" for k in range(40))
    for broken in ("  C -> (D;", "  C -> D E", "  C : -> D;", "  axiom: ;"):
        assert_same(f"axiom: F;\nF -> G;\nlsystem m {{\n  axiom: C;\n{body}\n{broken}\n  D -> E;\n}}\nG -> F;\n")


@pytest.mark.realtime
def test_a_megabyte_program_missing_one_semicolon_is_located_within_seconds():
    text = _productions(20_000, missing_semicolon_at=10_000)
    assert len(text) > 1_000_000
    _parser()  # lark's parser is built once a process (about a second), before the first error it words
    started, cpu = time.monotonic(), time.process_time()
    with pytest.raises(SourceError) as err:
        parse_lsys(text, "big.lsys")
    took, cpu = time.monotonic() - started, time.process_time() - cpu
    d = err.value.first
    assert (d.line, d.column) == (10_003, len(text.splitlines()[10_002]) + 1)
    assert d.message == "missing ';' at the end of the statement"
    assert cpu < 10, f"{cpu:.1f} CPU s to the error (lark's path on the whole text took about 50 s)"
    if took > 1.5 * cpu:  # the machine did not give this process its CPU: the wall time is not judged
        print(f"\nwall time NOT judged: {took:.1f} s for {cpu:.1f} CPU s (the machine is too busy)")
        return
    assert took < 10, f"{took:.1f} s to the error (lark's path on the whole text took about 50 s)"


@pytest.mark.parametrize("text", [
    "live t = cc(1, default 0.5, min 0, max 1);\naxiom: A;", "live t = pressure();", "live(x) = 1;",
    "live# -> F;", "lively -> F;", "live -> F;", "live_a -> B;", "live@x t = cc(1);", "live\u00e9 -> F;",
    "axiom: A live;\nA live -> B;", "live live = cc(1);", "live t = ,(1);", "live t = cc(min(1, 2), max -1);",
    "live t = cc(min);", "live t = cc(1,);", "live t = cc(min 1 max 2);", "live t = cc(default default);",
    "live t=cc(channel\n(1));", "live\tt\n=\ncc(\n1\n, default\n 0.5\n)\n;", "live t = cc (1);",
    "live t = 3;", "live t = cc(max", "lsystem m { live t = cc(1); axiom: C; }\nplayer p: m;",
    "A -> B\nlive t = cc(1);", "live t = cc(\"s\");", "set top = 2;\nlive t = cc(1, max top * 2);\naxiom: A;",
])
def test_live_statements_parse_as_lark_parses_them(text):
    """``live_stmt`` (lsys.lark, from the gesture branch): LIVE outranks RUN where a statement starts and
    CALL_OPEN outranks LIVE; LIVE_KEY outranks NAME where an argument starts, unless '(' follows."""
    assert_same(text)


@pytest.mark.parametrize("text", ["->e->quiv C D E;", "axiom: F;\nA <-> B -> C;", "->A -> B;", "A -> ->;",
                                  "axiom: ->;", "A > -> B;", "(A, ->);", "axiom: (->);"])
def test_where_a_word_starts_an_arrow_is_read_as_lark_reads_it(text):
    """Found by the mutation test: lark's contextual lexer does not try '->' where a word starts, so there
    '->' is the symbol '-' and then '>' (a right context at a statement's start)."""
    assert_same(text)


# The one-line productions the fast parser reads in one match (lsys_fast_parser._PRODUCTION), and near misses
OPERANDS = ["x", "y", "k", "pi", "q", "_a", "x1", "0", "1", "2.5", ".5", "1e3", "3.", "1e999", "7E-2", "1e"]
SIMPLE_OPS = ["+", "-", "*", "/", "%", "<", ">", "<=", ">=", "==", "!=", "&&", "||", "&", "|"] * 3 + ["^", "->"]
TIGHT = st.sampled_from(["", " ", "\t", "  "])


@st.composite
def simple_expressions(draw) -> str:
    parts = [draw(st.sampled_from(OPERANDS))]
    for _ in range(draw(st.integers(0, 3))):
        parts += [draw(TIGHT), draw(st.sampled_from(SIMPLE_OPS)), draw(TIGHT), draw(st.sampled_from(OPERANDS))]
    if draw(st.integers(0, 30)) == 0:  # something the simple form does not cover
        parts.insert(draw(st.integers(0, len(parts))), draw(st.sampled_from(["-", "(", ")", "sin(", "!", "\n"])))
    return "".join(parts)


@st.composite
def one_line_productions(draw) -> str:
    head = draw(st.sampled_from(["A", "F", "P17", "Ab", "C#4", "e&", "absN", "ab", "g_A"] * 3 + ["+", "[", "("]))
    if draw(st.booleans()):
        params = draw(st.lists(st.sampled_from(["x", "y", "k", "pi", "x1"] * 4 + ["1", "x+1"]), max_size=3))
        head += "(" + draw(st.sampled_from([",", ", ", " , "])).join(params) + draw(TIGHT) + ")"
    cond = f"{draw(TIGHT)}:{draw(TIGHT)}{draw(simple_expressions())}" if draw(st.booleans()) else ""
    items = []
    for _ in range(draw(st.integers(0, 6))):
        kind = draw(st.integers(0, 3))
        if kind == 0:
            items.append(draw(st.sampled_from(NAMES)))
        elif kind == 1:
            items.append(draw(st.sampled_from(SYMBOLS + ["'"])))
        else:
            args = draw(st.lists(simple_expressions(), max_size=3 if kind == 2 else 1))
            name = draw(st.sampled_from(["F", "A", "P17", "Q", "+", "-", ",", "[", "'", "absN", "B"]))
            items.append(f"{name}({draw(TIGHT)}{(draw(TIGHT) + ',' + draw(TIGHT)).join(args)}{draw(TIGHT)})")
    succ = "".join(draw(TIGHT) + (" " if i else "") + it for i, it in enumerate(items))
    weight = f"{draw(TIGHT)}:{draw(TIGHT)}{draw(simple_expressions())}" if draw(st.integers(0, 3)) == 0 else ""
    return f"{head}{cond}{draw(TIGHT)}->{succ}{weight}{draw(TIGHT)};"


@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(one_line_productions(), min_size=1, max_size=4), st.booleans())
def test_one_line_productions_read_in_one_match_equal_lark(lines, declared):
    """The fast parser's one-match production (and the builder's one-module predecessor) against lark's path:
    models, warnings and errors equal, with and without the multi-letter names declared."""
    head = "module P17, Ab, absN, ab, g_A;\n" if declared else ""
    assert_same(head + "set k = 2;\naxiom: F(1) A(2, 3);\n" + "\n".join(lines) + "\n")
