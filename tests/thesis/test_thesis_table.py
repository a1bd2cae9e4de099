"""docs/thesis.md, the table of the thesis's worked results, stays true: every program and test it names
exists, every thesis program in grammars/ has a row, and every finding of issue 18 is in it."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PAGE = (ROOT / "docs" / "thesis.md").read_text()
NOT_THESIS_RESULTS = {"turtle_plant_3d.lsys",  # our own 3-D plant (sections 6.3-6.4 as a whole), no worked result
                      "expressive_phrase.lsys",  # issue 15's example of dynamics, articulation and a ramp
                      # issue 19's live inputs: 11.8 imagines the conductor's gestures, it works no example
                      "live_gesture.lsys", "live_call_response.lsys",
                      # issue 21's spatial pool (9.2.3.1, Figure 9-3): the thesis prints no such program
                      "cell_spatial_swarm.cell"}


def rows() -> list[list[str]]:
    table = PAGE.split("## Worked results", 1)[1].split("\n## ", 1)[0]
    return [[c.strip() for c in re.split(r"(?<!\\)\|", line.strip("|"))] for line in table.splitlines()
            if line.startswith("| ") and not line.startswith("| section")]


def test_every_program_named_exists_and_every_thesis_program_has_a_row():
    named = set()
    for row in rows():
        named.update(re.findall(r"`([\w.]+\.(?:lsys|cell))`", row[1]))
    assert named, "the table names programs"
    for name in named:
        assert (ROOT / "grammars" / name).is_file(), name
    programs = {p.name for p in (ROOT / "grammars").iterdir() if p.suffix in (".lsys", ".cell")}
    assert programs - named - NOT_THESIS_RESULTS == set()


def test_every_test_named_exists_with_the_functions_named():
    checked = 0
    for row in rows():
        for path, functions in re.findall(r"`([\w/]+\.py)`(?: \(([^)]*)\))?", row[2]):
            where = ROOT / ("benchmarks" if path.startswith("benchmarks/") else "tests") / \
                path.removeprefix("benchmarks/")
            assert where.is_file(), path
            text = where.read_text()
            for fn in re.findall(r"`(test_\w+)`", functions):
                assert f"def {fn}(" in text, (path, fn)
                checked += 1
    assert checked >= 10


def test_every_row_marks_its_departures():
    for row in rows():
        text = row[3]
        assert text.startswith("none") or "**misprint**" in text or "**interpretation**" in text \
            or text.startswith("our "), row[0]


def test_every_finding_of_issue_18_is_in_the_page():
    for finding in ("b is kept ≥ 0", "Turk", "sample run", "seeds 5088492", "`n > 0` / `n <= 0`",
                    "14-step", "Table 11-1", "row 3", "140 symbols", "14 `[` against 16 `]`", "hi-hat",
                    "listing's own (Da 0.125", "trace", "--digits 7", "`absN(x)`", "`key(n)`",
                    "`incN(3, -1)`", "**minor** third"):
        assert finding in PAGE, finding


def test_the_corrections_in_grammars_readme_point_here():
    readme = (ROOT / "grammars" / "README.md").read_text()
    corrections = readme.split("## Corrections", 1)[1]
    assert "docs/thesis.md" in corrections[:400]
