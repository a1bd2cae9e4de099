"""Issue 13 target 3 (the studio's re-check): a parse of a file reuses the top-level statements and productions
of its last parse that lie on unchanged lines, and gives exactly what a fresh parse gives: models field for
field (spans, warnings included) or the same error at the same place."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lsys_studio.errors import SourceError
from lsys_studio.lang import lsys_parser
from lsys_studio.lang.lsys_parser import parse_lsys, parse_lsys_lark
from tests.lang.test_fast_parser import _productions, model_difference, programs


def _fresh(text: str, name: str):
    """``parse_lsys`` with nothing to reuse (the file's last parse forgotten first)."""
    lsys_parser._LAST.clear()
    return _outcome(parse_lsys, text, name)


def _outcome(parse, text: str, name: str):
    try:
        return parse(text, name)
    except SourceError as err:
        return ("error", str(err), [(d.line, d.column, d.length) for d in err.diagnostics])


def _edit(text: str, edits) -> str:
    for pos, kind, piece in edits:
        pos %= len(text) + 1
        if kind == 0:
            text = text[:pos] + piece + text[pos:]
        elif kind == 1:
            text = text[:pos] + text[pos + 1:]
        else:
            text = text[:pos] + piece + text[pos + 1:]
    return text


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(programs(), st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 2),
                                      st.sampled_from(list(";:()[]<>-,=.{}\n ") + ["->", "x", "F", "1", "7"])),
                            min_size=1, max_size=3))
def test_a_program_parsed_after_an_edit_equals_a_fresh_parse(text, edits):
    edited = _edit(text, edits)
    expected = _fresh(edited, "r.lsys")
    lsys_parser._LAST.clear()
    _outcome(parse_lsys, text, "r.lsys")  # the version before the edit: its statements are kept
    again = _outcome(parse_lsys, edited, "r.lsys")
    found = model_difference(expected, again)
    assert found is None, f"{found}\n--- before:\n{text}\n--- after:\n{edited}"
    assert model_difference(_outcome(parse_lsys_lark, edited, "r.lsys"), again) is None


def test_a_keystroke_reuses_every_other_production_and_changes_only_its_own():
    text = _productions(2000)
    lsys_parser._LAST.clear()
    before = parse_lsys(text, "big.lsys")
    edited = text.replace("P17(x) : x < 17", "P17(x) : x < 18", 1)
    after = parse_lsys(edited, "big.lsys")
    assert after.productions[17].condition.right.value == 18
    assert after.productions[16] is before.productions[16] and after.productions[18] is before.productions[18]
    assert after.productions[17] is not before.productions[17]
    assert model_difference(_fresh(edited, "big.lsys"), after) is None  # (its speed: benchmarks/parse.py)


def test_a_line_added_above_reuses_nothing_below_and_stays_exact():
    text = _productions(50) + "F -> G;\n"
    lsys_parser._LAST.clear()
    parse_lsys(text, "lines.lsys")
    edited = "// a new first line\n" + text.replace("F -> G;", "F -> G H;")
    got = parse_lsys(edited, "lines.lsys")
    assert got.productions[0].line == 4
    assert model_difference(_fresh(edited, "lines.lsys"), got) is None


def test_a_reused_statement_keeps_its_warnings_and_a_changed_declaration_rebuilds():
    text = "module Ab;\naxiom: Ab;\nAb -> xyz Ab;\nF -> G;\n"  # 'xyz' warns (three modules)
    lsys_parser._LAST.clear()
    first = parse_lsys(text, "w.lsys")
    assert first.warnings
    same_warnings = parse_lsys(text.replace("F -> G;", "F -> G G;"), "w.lsys")
    assert [str(w) for w in same_warnings.warnings] == [str(w) for w in first.warnings]
    declared = text.replace("module Ab;", "module Ab, xyz;")  # now one module: no warning, on a line unchanged
    got = parse_lsys(declared, "w.lsys")
    assert model_difference(_fresh(declared, "w.lsys"), got) is None
    assert got.productions[0].successor[0].name == "xyz"


def test_a_call_module_keeps_its_place_when_its_arguments_run_onto_the_next_line():
    text = "axiom: A( +\n0);"  # found by the mutation test: the module was put on line 2, column -4
    model = parse_lsys(text, "c.lsys")
    assert (model.axiom[0].line, model.axiom[0].column) == (1, 8)
    assert model_difference(_outcome(parse_lsys_lark, text, "c.lsys"), _fresh(text, "c.lsys")) is None


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="([{)]}\nx", max_size=60), st.integers(1, 6))
def test_the_line_by_line_nesting_check_never_passes_what_the_bracket_scan_refuses(text, limit):
    """``_nesting_within_limit`` lets the exact scan off only where no point nests deeper than the limit."""
    from lsys_studio.lang import source

    depth = deepest = 0
    for c in text:
        if c in "([{":
            depth += 1
            deepest = max(deepest, depth)
        elif c in ")]}" and depth:
            depth -= 1
    old = source.MAX_NESTING
    source.MAX_NESTING = limit
    try:
        if source._nesting_within_limit(text):
            assert deepest <= limit
        elif text.count("\n") == 0 and text.count("(") + text.count("[") + text.count("{") <= limit:
            raise AssertionError("a line opening no more than the limit was refused")
    finally:
        source.MAX_NESTING = old


def test_the_fast_parser_fills_every_field_of_a_module_template():
    """The parser fills a ModuleTemplate's slots itself (lsys_fast_parser._MT): a field added to the class
    must be added there too."""
    import dataclasses

    from lsys_studio.lang.expr import Num
    from lsys_studio.lang.lsys_fast_parser import _MT
    from lsys_studio.lang.lsystem_model import ModuleTemplate

    assert [f.name for f in dataclasses.fields(ModuleTemplate)] == ["name", "args", "line", "column", "age"]
    made = _MT("F", (Num(1, 3, 2.0),), 1, 1)
    assert made == ModuleTemplate("F", (Num(1, 3, 2.0),), 1, 1) and made.age is None
    assert hash(made) == hash(ModuleTemplate("F", (Num(1, 3, 2.0),), 1, 1))
