"""Every kind of mistake gets an exact message at the right line and column, with a caret."""

import pytest

from lsys_studio.errors import SourceError
from lsys_studio.lang import parse_lsys

# (program, line, column, message, caret line as printed under the source line)
CASES = {
    "missing semicolon": ("axiom: F\nF -> F F;\n", 1, 9, "expected ';' after the axiom", "            ^"),
    "missing semicolon after an axiom, a comment and a blank line": (
        "axiom: F F\n// grows\n\n+ F -> G;\n", 1, 11, "expected ';' after the axiom", "              ^"),
    "missing semicolon after a block's axiom": (
        "lsystem B(x) {\n  axiom: C(x)\n  C(y) -> D;\n}\naxiom: B(1);\n", 2, 14,
        "expected ';' after the axiom of lsystem 'B'", "                 ^"),
    "missing semicolon before next production": (
        "axiom: F;\nF -> F F\nG -> F;\n", 2, 9, "missing ';' at the end of the statement", "            ^"),
    "missing arrow": ("axiom: F;\nF F F;\n", 2, 6, "missing '->' between predecessor and successor",
                      "         ^"),
    "unbalanced [": ("axiom: F;\nF -> F [ + F;\n", 2, 8,
                     "unbalanced '[': this branch is never closed with ']'", "           ^"),
    "unbalanced ]": ("axiom: F;\nF -> F ] F;\n", 2, 8, "unbalanced ']': no '[' opens this branch",
                     "           ^"),
    "unknown function": ("axiom: A(1);\nA(x) -> A(sine(x));\n", 2, 11,
                         "unknown function 'sine' (did you mean 'sin'?)", "              ^~~~"),
    "wrong arity": ("axiom: A(1);\nA(x) -> A(sin(x, 2));\n", 2, 11,
                    "function 'sin' takes 1 argument(s), got 2", "              ^~~"),
    "weights not summing to 1": ("axiom: C;\nC -> D : 0.5;\nC -> E : 0.4;\n", 2, 1,
                                 "the weights of the 2 productions for 'C' sum to 0.9; they must sum to 1",
                                 "    ^"),
    "undeclared multi-letter name with parameters": (
        "axiom: bar(1);\n", 1, 8,
        "'bar' is not a declared module name, so 'bar(' would read as b a r(...); declare it with "
        "'module bar;' or put spaces between the modules", "           ^~~"),
    "unknown parameter name": ("axiom: A(1);\nA(x) -> A(y + 1);\n", 2, 11,
                               "unknown name 'y' (names available in this production: x)", "              ^"),
    "formal parameter twice": ("axiom: A(1,2);\nA(x, x) -> B;\n", 2, 1,
                               "formal parameter 'x' appears twice in this predecessor", "    ^"),
    "formal parameter not a name": ("axiom: A(1);\nA(1) -> B;\n", 2, 3,
                                    "formal parameters in a predecessor must be names, like A(x, y)",
                                    "      ^"),
    "two-module predecessor": ("axiom: A;\nA B -> C;\n", 2, 3,
                               "the predecessor must be one module; write context with '<' (left) and '>' "
                               "(right), e.g. 'A > B -> C'", "      ^"),
    "no axiom": ("A -> B;\n", 1, 8, "the program has no axiom: add a line like 'axiom: F;'", "           ^"),
    "second axiom": ("axiom: A;\naxiom: B;\n", 2, 1, "a second axiom (the first is on line 1)", "    ^~~~~"),
    "unknown strategy": ("resolve best;\naxiom: A;\n", 1, 9,
                         "unexpected 'best'; expected a strategy (first, random, specific or specific-random)",
                         "            ^~~~"),
    "unterminated comment": ("axiom: A; /* never\nclosed\n", 1, 11,
                             "unterminated block comment: '/*' has no closing '*/'", "              ^~"),
    "unexpected character": ("axiom: A;\nA -> B { C;\n", 2, 8, "unexpected character '{'", "           ^"),
    "overflowing power": ("axiom: A(9^9^9);\n", 1, 10, "9 ^ 3.8742e+08 is too large in expression",
                          "             ^"),
    "constant division by zero": ("axiom: A(1/0);\n", 1, 10, "division by zero in expression", "             ^"),
    "missing )": ("axiom: A(1;\n", 1, 11, "missing ')'", "              ^"),
    "unmatched )": ("axiom: A);\n", 1, 9, "unmatched ')'", "            ^"),
    "weight missing among weighted": (
        "axiom: C;\nC -> D : 0.5;\nC -> E;\n", 3, 1,
        "this production for 'C' has no weight, but other productions with the same predecessor and context "
        "have weights; give it one (after the successor: ': 1/2')", "    ^"),
    "weight out of range": ("axiom: C;\nC -> D : 1.5;\n", 2, 10, "a production weight must be in (0, 1], not 1.5",
                            "             ^"),
    "weight not constant": ("axiom: C(1);\nC(x) -> D : x;\n", 2, 13, "a production weight must be a constant number",
                            "                ^"),
    "macro arity": ("#define sq(x) ((x)*(x))\naxiom: A(sq(1,2));\n", 2, 10, "macro 'sq' takes 1 argument(s), got 2",
                    "             ^~"),
    "unsupported directive": ("#include <x>\naxiom: A;\n", 1, 1,
                              "unsupported directive '#include' (only #define is supported)", "    ^~~~~~~~"),
    "__import__ is just an unknown function": ("axiom: A(__import__(1));\n", 1, 10,
                                               "unknown function '__import__'", "             ^~~~~~~~~~"),
    "digit standing alone": ("axiom: X1;\n", 1, 9,
                             "'X1' is not a declared module, and '1' cannot stand alone as a module; declare it "
                             "with 'module X1;'", "            ^~"),
    "fractional seed": ("seed 1.5;\naxiom: A;\n", 1, 6, "seed must be a whole number", "         ^"),
    "string outside data()": ('axiom: A("x");\n', 1, 10, "a string is only allowed as the file name of data()",
                              "             ^"),
    "end of file inside a production": ("axiom: A;\nA ->", 2, 5, "missing ';' at the end of the statement",
                                        "        ^"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_error_message_and_caret(name):
    text, line, column, message, caret = CASES[name]
    with pytest.raises(SourceError) as err:
        parse_lsys(text, "song.lsys")
    d = err.value.first
    assert (d.line, d.column, d.message) == (line, column, message)
    formatted = d.format().splitlines()
    assert formatted[0] == f"song.lsys:{line}:{column}: error: {message}"
    assert formatted[1] == "    " + text.splitlines()[line - 1]
    assert formatted[2] == caret


def test_ten_thousand_nested_parentheses_are_refused_quickly():
    text = "axiom: A(" + "(" * 10000 + "1" + ")" * 10000 + ");"
    with pytest.raises(SourceError) as err:
        parse_lsys(text)
    assert err.value.message == "nesting deeper than 128 levels of '(', '[' or '{'"
    assert err.value.column == 9 + 128


def test_error_inside_a_macro_points_at_the_macro_use():
    text = "#define BAD sine(1)\naxiom: A(2 + BAD);\n"
    with pytest.raises(SourceError) as err:
        parse_lsys(text)
    assert (err.value.line, err.value.column) == (2, 14)
    assert err.value.message == "unknown function 'sine' (did you mean 'sin'?)"


def test_turtle_reading_of_F_flat_is_warned():
    model = parse_lsys("axiom: F&F;")
    assert [m.name for m in model.axiom] == ["F&", "F"]
    (w,) = flats(model)
    assert w.severity == "warning" and (w.line, w.column) == (1, 8)
    assert w.message == ("'F&F' reads as F& F ('F&' is a flat note); for the turtle's pitch-down write spaces: "
                         "'F & F'")
    assert w.format().endswith("    axiom: F&F;\n           ^~~")
    (w2,) = flats(parse_lsys("axiom: Fe&G;"))
    assert w2.message.endswith("write spaces: 'F e & G'")
    spaced = parse_lsys("axiom: F & F;")
    assert [m.name for m in spaced.axiom] == ["F", "&", "F"] and not flats(spaced)


def flats(model):
    """The warnings other than 'the axiom will be played twice' (these axioms have no productions)."""
    return [w for w in model.warnings if "played twice" not in w.message]


def warnings_of(text: str) -> list[str]:
    return [w.format() for w in parse_lsys(text, "song.lsys").warnings]


def test_a_production_whose_parameter_count_never_occurs_is_warned_at_its_predecessor():
    assert warnings_of("axiom: A(1);\nA(x, y) -> A(x, y);\n") == [
        "song.lsys:2:1: warning: never applies: A always has 1 parameter here\n    A(x, y) -> A(x, y);\n    ^"]
    assert warnings_of("axiom: A(1) B A(1, 2, 3);\nB < A(x, y) -> A(x);\nA(x) < B(z) -> C;\n") == [
        "song.lsys:2:5: warning: never applies: A has 1 or 3 parameters here\n    B < A(x, y) -> A(x);\n        ^",
        "song.lsys:3:8: warning: never applies: B always has no parameters here\n"
        "    A(x) < B(z) -> C;\n           ^"]


def test_never_applies_is_said_only_when_certain():
    # a successor of a production that can apply makes A with 2 parameters; a music-context production
    # (matched by sound) may make G(1); a symbol that never occurs at all is not judged
    for text in ("axiom: A(1);\nA(x) -> A(x, 1);\nA(x, y) -> B;\n", "axiom: C;\n(C E) -> G(1);\nG(x) -> C;\n",
                 "axiom: C;\nequiv C D;\nD(x, y) -> D(1);\n", "axiom: A(1);\nA(x) : x > 9 -> B(1, 2);\nB(x, y) -> C;\n"):
        assert warnings_of(text) == [], text


def test_never_applies_is_judged_in_each_lsystem_block_on_its_own():
    text = "lsystem B(x) {\n  axiom: C(x);\n  C(a, b) -> C(a);\n}\naxiom: B(1) C(1, 2);\nC(a, b) -> C(a, b);\n"
    assert warnings_of(text) == [
        "song.lsys:3:3: warning: never applies: C always has 1 parameter here\n      C(a, b) -> C(a);\n      ^"]


def test_blocks_whose_axioms_hold_each_other_are_refused_when_the_file_is_checked():
    text = "lsystem B { axiom: C; }\nlsystem C { axiom: y B; }\naxiom: B;\n"
    with pytest.raises(SourceError) as err:
        parse_lsys(text, "song.lsys")
    assert err.value.first.format() == (
        "song.lsys:2:22: error: lsystem 'C' holds 'B' in its axiom, which leads back to itself (B -> C -> B): its "
        "instances could never finish starting\n    lsystem C { axiom: y B; }\n                         ^")
