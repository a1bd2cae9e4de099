"""docs/music.md stays true: its command table is generated from the player's table, its examples play."""

import re

from support.paths import REPO

from lsys_studio.interpret import development_for, perform
from lsys_studio.lang import parse_lsys
from lsys_studio.lang.reference import update_document

DOC = REPO / "docs" / "music.md"


def test_command_table_matches_the_players_table():
    text = DOC.read_text()
    assert "<!-- generated:music-commands -->\n| module |" in text
    assert update_document(text) == text, "run: python -m lsys_studio.lang.reference docs/music.md"


def test_every_lsys_example_in_the_document_plays():
    examples = re.findall(r"```lsys\n(.*?)```", DOC.read_text(), re.S)
    assert examples
    for code in examples:
        perf = perform(development_for(parse_lsys(code, "music.md")))
        assert perf.notes()
