"""docs/evolution.md lists every mutation operator as the probability table defines it."""

from __future__ import annotations

from support.paths import REPO

from lsys_studio.evolve import OPERATORS

DOC = REPO / "docs" / "evolution.md"


def test_the_operator_table_matches_the_probability_table():
    text = DOC.read_text()
    rows = [line for line in text.splitlines() if line.startswith("| ") and line[2:3].isalpha()
            and line[3:4] == "."]
    assert [r.split(" | ")[0][2:] for r in rows] == [op.key for op in OPERATORS]
    for op, row in zip(OPERATORS, rows, strict=True):
        assert row.startswith(f"| {op.key} | {op.group} | {op.per} | ")
