"""docs/language.md stays true: its generated tables match the code and its examples parse."""

import re

from support.paths import REPO

from lsys_studio.develop.engines import derive
from lsys_studio.lang import parse_lsys
from lsys_studio.lang.reference import update_document

DOC = REPO / "docs" / "language.md"


def test_generated_tables_match_the_function_and_constant_tables():
    text = DOC.read_text()
    assert update_document(text) == text, "run: python -m lsys_studio.lang.reference docs/language.md"


def test_every_lsys_example_in_the_reference_parses_and_derives():
    examples = re.findall(r"```lsys\n(.*?)```", DOC.read_text(), re.S)
    assert len(examples) >= 6
    for code in examples:
        derive(parse_lsys(code, "language.md"), 2)
