"""Malformed .cell programs: each gets file:line:col, the exact message and a caret under the place."""

import pytest

from lsys_studio.errors import LSysError, SourceError
from lsys_studio.lang.cell_parser import parse_cell


def diagnose(text: str) -> str:
    with pytest.raises(SourceError) as info:
        parse_cell(text, "bad.cell")
    return info.value.diagnostics[0].format()


def caret(line: str, col: int, length: int = 1) -> str:
    return "    " + line + "\n    " + " " * (col - 1) + "^" + "~" * (length - 1)


# (name, program, line, column, caret length, message)
CASES = [
    ("missing semicolon after a rule", "system s { module A() { rules: : age > 1 : -> A } } A();", 1, 48, 1,
     "missing ';' at the end of the statement"),
    ("missing arrow before the successor", "system s { module A() { rules: : age > 1 : A; } } A();", 1, 44, 1,
     "missing '->' before the successor cells (a state calculation is 'x = value')"),
    ("missing colon before the predicate", "system s { module A() { rules: age > 1 -> ; } } A();", 1, 32, 3,
     "a rule is 'context : predicate : actions;': is the ':' before the predicate missing?"),
    ("empty predicate", "system s { module A() { rules: : : -> ; } } A();", 1, 33, 1,
     "a rule needs a predicate between its two ':' (write TRUE for always)"),
    ("unknown variable", "system s { module A() { rules: : agee > 1 : -> ; } } A();", 1, 34, 4,
     "unknown name 'agee' (did you mean 'age'?) (names available in this rule: FALSE, TRUE, age, time, "
     "timestep)"),
    ("unknown function", "system s { module A() { rules: : sine(age) > 1 : -> ; } } A();", 1, 34, 4,
     "unknown function 'sine' (did you mean 'sin'?)"),
    ("unknown cell", "system s { module A() { rules: : TRUE : -> Aa(); } } A();", 1, 44, 2,
     "unknown cell 'Aa' (did you mean 'A'?): define it with 'module Aa() { }' (or it is not a player or "
     "turtle command)"),
    ("unknown scoped cell", "system s { module A() { rules: : TRUE : -> s::nope(); } } A();", 1, 44, 7,
     "no cell 's::nope': scope names are resolved from here outwards"),
    ("too many arguments", "system s { module A(real x) { } } A(1, 2);", 1, 35, 1,
     "'A' takes 1 parameter (x), got 2 (fewer may be given: the missing ones start at 0)"),
    ("arguments to a cell without parameters", "system s { module A() { } } A(1);", 1, 29, 1,
     "'A' takes no parameters, got 1"),
    ("misspelt parameter type", "system s { module note(integr n) { } } note(1);", 1, 24, 6,
     "unknown type 'integr' (did you mean 'integer'?)"),
    ("misspelt declaration type", "system s { module A() { rael x = 1; } } A();", 1, 25, 4,
     "unknown type 'rael' (did you mean 'real'?)"),
    ("unknown parameter type", "system s(integer n, colour c) { } ;", 1, 21, 6,
     "unknown type 'colour' (types: integer, int, real, vector, string)"),
    ("missing ';' after a system's axiom (the next system reads as more of it)",
     "system scale(integer start, integer end) {\n  module note(integer n) { }\n} note(1)\n\n"
     "system piece() { } scale(60, 8);", 3, 10, 1, "expected ';' after the axiom of system 'scale'"),
    ("missing ';' after a system without an axiom", "system a { }\nsystem b { } ;", 1, 13, 1,
     "expected ';' after system 'a'"),
    ("missing ')' before a rule's ':'", "system s { module A() { rules: : (age > 1 : -> ; } } A();", 1, 43, 1,
     "missing ')'"),
    ("writing an enclosing system's state", "system s(real k) { module A() { rules: : TRUE : k = 2; } } A();",
     1, 49, 1, "'k' belongs to an enclosing system and is read-only here"),
    ("writing a neighbour's state", "system s { module A(real x) { rules: A(y) me : TRUE : y = 1; } } A();",
     1, 55, 1, "'y' belongs to a neighbouring cell and is read-only here"),
    ("writing age", "system s { module A() { rules: : TRUE : age = 2; } } A();", 1, 41, 3,
     "'age' is a built-in read-only variable"),
    ("rate of an integer", "system s { module A() { integer n = 0; rules: : TRUE : rate n = 1; } } A();", 1, 56, 6,
     "'rate' needs a real (or vector) variable; 'n' is integer"),
    ("rate y outside a rate equation", "system s { module A() { real x; rules: : TRUE : x = rate x; } } A();",
     1, 53, 4, "'rate y' (the rate of change of y) can only be used on the right of a rate equation"),
    ("context without me", "system s { module A() { rules: A : TRUE : -> ; } } A();", 1, 32, 1,
     "a context must say where the cell itself is: add 'me' (e.g. 'A(x) me')"),
    ("two-dimensional context in a list pool", "system s { module A() { rules: (A)(A me A)(A) : TRUE : -> ; } } A();",
     1, 33, 1, "a two-dimensional context needs a grid pool ('pool grid(w, h);' in system 's')"),
    ("context outside the neighbourhood",
     "system s { pool grid(4, 4) vonneumann; module A() { rules: (A)(A A me)(A) : TRUE : -> ; } } A();",
     1, 64, 1, "'A' at offset (-2, 0) is outside the vonneumann neighbourhood of this grid"),
    ("rules in a system", "system s { rules: : TRUE : -> ; } A();", 1, 12, 5,
     "rules belong to modules, not in system 's' (a system has no rules, thesis 9.2.1)"),
    ("unknown geom command", "system s { module A() { geom: volume(1); } } A();", 1, 31, 6,
     "unknown command 'volume' in a geom list (did you mean 'vol'?); geom lists hold player and turtle "
     "commands"),
    ("too many command arguments", "system s { module A() { geom: vol(1, 2); } } A();", 1, 31, 3,
     "'vol' takes at most 1 argument(s), got 2"),
    ("duplicate definition", "system s { module A() { } module A() { } } A();", 1, 34, 1,
     "a second definition of 'A' in system 's' (the first is on line 1)"),
    ("a system inside itself", "system s { module A() { rules: : TRUE : -> s; } } A();", 1, 44, 1,
     "system 's' cannot contain an instance of itself or of a system that contains it (the cell hierarchy "
     "is a tree, thesis 9.2.1)"),
    ("me in an axiom", "system s { } me;", 1, 14, 2, "'me' only makes sense in a rule's action"),
    ("unknown pool kind", "system s { pool grdi(4, 4); } ;", 1, 17, 4,
     "unknown pool option 'grdi' (did you mean 'grid'?); a pool is list, grid(w, h) or spatial(r), with "
     "vonneumann, moore, wrap or limit(N)"),
    ("no system to run", "module A() { }", 1, 15, 1,
     "the program has no system to run: define one with 'system name() { ... } axiom;'"),
    ("duplicate declaration", "system s { module A() { real x; real x; } } A();", 1, 38, 1, "'x' is declared twice"),
    ("vector used as a number", "system s { module A(vector p) { rules: : p > 1 : -> ; } } A();", 1, 42, 1,
     "'p' is a vector; use x(p), y(p) or z(p) for a number"),
    ("string in arithmetic", 'system s { module A() { string t = "x"; rules: : t + 1 > 0 : -> ; } } A();', 1, 50, 1,
     "'t' is a string; it can be passed on, or compared with == or !="),
    ("unbalanced branch", "system s { module A() { rules: : TRUE : -> [ A; } } A();", 1, 44, 1,
     "unbalanced '[': it is never closed"),
    ("unknown setting", "set tempo = 3; system s { } ;", 1, 5, 5,
     "unknown setting 'tempo' (did you mean 'bpm'?) (settings: timestep, seed, resolution, control, bpm, beats, pickup)"),
    ("forward declaration never defined", "system s { module B; } ;", 1, 19, 1,
     "module 'B' is declared here but never defined in system 's'"),
    ("calculation after the action", "system s { module A() { real x; rules: : TRUE : -> A, x = 1; } } A();", 1, 55, 1,
     "the action '->' ends the rule: put state calculations before it"),
    ("division by zero in a setting", "set timestep = 1/0; system s { } ;", 1, 16, 1, "division by zero in set timestep"),
    ("module inside a module", "system s { module A() { module B() { } } } A();", 1, 25, 6,
     "a module cannot contain definitions; put this module inside a system"),
    ("axioms holding each other", "system a { } b; system b { } a;", 1, 30, 1,
     "the axioms of these systems hold each other, so each birth would start another without end: a -> b -> a"),
    ("stray character", "system s { module A() { rules: : age > 1 $ 2 : -> ; } } A();", 1, 42, 1,
     "unexpected '$'; expected ':', ',', ')', ';', an operator"),
]


@pytest.mark.parametrize("name, text, line, col, length, message", CASES, ids=[c[0] for c in CASES])
def test_malformed_program_gets_its_message_and_caret(name, text, line, col, length, message):
    got = diagnose(text)
    src = text.splitlines()[line - 1]
    assert got == f"bad.cell:{line}:{col}: error: {message}\n" + caret(src, col, length)


def test_more_than_fifteen_kinds_of_mistake_are_covered():
    assert len({c[5].split("'")[0] for c in CASES}) >= 15


def test_unclosed_brace_points_at_the_brace_it_leaves_open():
    text = "system s {\n  module A() { rules: : age > 1 : -> ; }\n} A();\nsystem t {\n"
    got = diagnose(text)
    assert got == "bad.cell:4:10: error: this '{' is never closed with '}'\n" + caret("system t {", 10)


def test_extra_closing_brace_is_reported_where_it_is():
    got = diagnose("system s { } A(); }")
    assert got == "bad.cell:1:19: error: unmatched '}': no '{' opens this block\n" + caret("system s { } A(); }", 19)


def test_error_inside_a_macro_points_at_the_macro_use():
    text = "#define BAD(x) (x + nowhere)\nsystem s { module A() { rules: : BAD(age) > 1 : -> ; } } A();"
    got = diagnose(text)
    assert got.splitlines()[0].startswith("bad.cell:2:34: error: unknown name 'nowhere'")


def test_runtime_failures_are_located_too():
    from lsys_studio.develop.cells import CellWorld
    from lsys_studio.errors import EvaluationError

    model = parse_cell("system s { module A(real x) { rules: : age > 1 : -> A(1 / x); } } A(0);", "run.cell")
    world = CellWorld(model)
    with pytest.raises(EvaluationError) as info:
        world.develop(3)
    d = info.value.diagnostics[0]
    assert (d.line, d.column) == (1, 53)
    assert d.message == "division by zero in an action of 's::A' (at 1 beats)"


def test_choosing_a_system_that_does_not_exist_is_a_usage_error():
    from lsys_studio.errors import UsageError

    with pytest.raises(UsageError, match="no top-level system 'nope' .systems: s."):
        parse_cell("system s { } ;", "x.cell", system="nope")
    assert issubclass(UsageError, LSysError)


def test_a_call_leaving_out_parameters_is_warned_at_the_call_with_what_they_start_at():
    text = ("system scale(integer start, integer end) { module note(integer n) { } } note(1);\n"
            "system piece() { } scale(60);")
    (w,) = parse_cell(text, "c.cell").warnings
    assert w.format() == ("c.cell:2:20: warning: 'scale' is given 1 of its 2 parameters (start, end): 'end' starts "
                          "at 0\n" + caret("system piece() { } scale(60);", 20, 5))
    both = parse_cell('system s { module A(vector p, string t) { } } A;', "c.cell").warnings
    assert [x.message for x in both] == ["'A' is given 0 of its 2 parameters (p, t): 'p' starts at vec(0, 0, 0), "
                                         "'t' starts at \"\""]


def test_no_warning_when_the_missing_parameters_are_set_at_birth():
    # the thesis's reaction-diffusion cell is written R() and sets a and b itself (a = b = 4.0)
    text = "system s { module R(real a, real b) { a = b = 4.0; } module Q(real x) { } } R() Q(1);"
    assert parse_cell(text, "c.cell").warnings == ()
    partly = parse_cell("system s { module R(real a, real b) { a = 1; } } R();", "c.cell").warnings
    assert [x.message for x in partly] == ["'R' is given 0 of its 2 parameters (a, b): 'b' starts at 0"]
