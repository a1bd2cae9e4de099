"""docs/cells.md stays true: every example in the .cell reference parses, prints back and runs."""

import re

from support.paths import REPO

from lsys_studio.interpret.cell_music import cell_development
from lsys_studio.lang.cell_parser import parse_cell

DOC = REPO / "docs" / "cells.md"


def test_every_cell_example_in_the_reference_parses_prints_back_and_runs():
    examples = re.findall(r"```cell\n(.*?)```", DOC.read_text(), re.S)
    assert len(examples) >= 14
    for code in examples:
        model = parse_cell(code, "cells.md")
        assert parse_cell(model.to_text()).same_as(model)
        world = cell_development(model, beats=8)
        world.advance(8)


def test_the_reference_names_every_setting():
    from lsys_studio.lang.cell_model import SETTINGS

    text = DOC.read_text()
    assert all(f"| `{name}` |" in text for name in SETTINGS)
