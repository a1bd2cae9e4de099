"""``lsys-studio evolve``: generations written as programs with listings and lineage, repeatable by seed."""

from __future__ import annotations

import json

from lsys_studio.cli import main
from lsys_studio.lang.loader import load


def _run(helpers, out, *extra):
    return main(["evolve", str(helpers.grammars / "eq_11_2_melody.lsys"), "--children", "5", "--generations", "3",
                 "--seed", "4", "--workers", "2", "-o", str(out), *extra])


def test_evolve_writes_each_generation_and_a_listing(helpers, tmp_path, capsys):
    assert _run(helpers, tmp_path) == 0
    printed = capsys.readouterr().out
    assert (tmp_path / "g000.lsys").exists()
    for g in (1, 2, 3):
        folder = tmp_path / f"gen-{g:03d}"
        listing = (folder / "listing.txt").read_text()
        assert listing.startswith(f"generation {g}: parent ") and listing in printed
        kids = sorted(folder.glob("*.lsys")) + sorted((folder / "dropped").glob("*.lsys"))
        assert len(kids) == 5
        for path in kids:
            load(path)  # every written child is a program that parses
    assert "next parent: g002-c" in (tmp_path / "gen-002" / "listing.txt").read_text()
    lineage = json.loads((tmp_path / "lineage.json").read_text())
    assert len(lineage["selected"]) == 3 and lineage["selected"][0] == "g000"
    assert all(e["file"].startswith("gen-") for k, e in lineage["individuals"].items() if k != "g000")


def test_the_same_seed_writes_the_same_children(helpers, tmp_path):
    assert _run(helpers, tmp_path / "a") == 0 and _run(helpers, tmp_path / "b") == 0
    a = {p.relative_to(tmp_path / "a"): p.read_text() for p in (tmp_path / "a").rglob("*.lsys")}
    b = {p.relative_to(tmp_path / "b"): p.read_text() for p in (tmp_path / "b").rglob("*.lsys")}
    assert a == b and len(a) == 16


def test_rates_and_groups_from_the_command_line(helpers, tmp_path):
    assert _run(helpers, tmp_path, "--rate", "A.1=0", "--rate", "A.3=0", "--group", "production set=0") == 0
    ops = json.loads((tmp_path / "lineage.json").read_text())["probabilities"]
    assert ops["rates"] == {"A.1": 0.0, "A.3": 0.0} and ops["groups"] == {"production set": 0.0}


def test_bad_options_are_usage_errors(helpers, tmp_path, capsys):
    assert _run(helpers, tmp_path, "--rate", "A.1") == 2
    assert "--rate wants NAME=NUMBER, not 'A.1'" in capsys.readouterr().err
    assert _run(helpers, tmp_path, "--rate", "Q.1=0.2") == 2
    assert "unknown mutation operator 'Q.1'" in capsys.readouterr().err
    assert main(["evolve", str(tmp_path / "missing.lsys"), "-o", str(tmp_path)]) == 2
