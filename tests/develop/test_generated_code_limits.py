"""Issue 20 §4-5: long operator chains compile (flat generated code, not "too many nested parentheses"),
and stiff rate equations stop within a budget with a located error; each failed on main before the fix."""

from __future__ import annotations

import re
import time

import pytest
from support.paths import REPO

from lsys_studio.cli import main
from lsys_studio.develop.engines import derive
from lsys_studio.errors import SourceError
from lsys_studio.lang.lsys_parser import parse_lsys


def test_a_199_term_successor_argument_derives():
    model = parse_lsys("axiom: A(1);\nA(x) -> A(" + "+".join(["x"] * 199) + ");\n", "s.lsys")
    assert str(derive(model, 2)) == "A(39601)"


def test_a_100_term_condition_derives():
    model = parse_lsys("axiom: A(1);\nA(x) : " + " && ".join(["x > 0"] * 100) + " -> A(x + 1);\n", "c.lsys")
    assert str(derive(model, 3)) == "A(4)"


def test_mixed_long_chains_keep_their_meaning():
    terms = " - ".join(["x"] * 120) + " + " + " * ".join(["2"] * 60) + " / " + " / ".join(["2"] * 59)
    model = parse_lsys("axiom: A(3);\nA(x) : !!!!!!!!!!!!!!(x > 0) || " + " || ".join(["x < 0"] * 120)
                       + f" -> A({terms});\n", "m.lsys")
    assert str(derive(model, 1)) == f"A({3 - 119 * 3 + 2:g})"


def test_a_200_term_timed_successor_renders(tmp_path, capsys):
    f = tmp_path / "t.lsys"
    f.write_text("set beats = 8;\naxiom: (A(1), 0);\n(A(i), 1) -> (A(" + "+".join(["i"] * 200) + "), 0);\n")
    assert main(["render", str(f), "-o", str(tmp_path / "t.mid")]) == 0


def test_a_200_term_cell_successor_traces(tmp_path, capsys):
    f = tmp_path / "s.cell"
    f.write_text("system s { module a(real x) { rules: : TRUE : -> a(" + "+".join(["x"] * 200) + "); } } a(1);\n")
    assert main(["trace", str(f), "--steps", "2"]) == 0
    assert "s::a(200)" in capsys.readouterr().out


def test_a_too_deep_expression_is_refused_at_check_not_at_run():
    with pytest.raises(SourceError, match="expression nested too deeply"):
        parse_lsys("axiom: A(1);\nA(x) -> A(" + "+".join(["x"] * 300) + ");\n", "d.lsys")


def _reaction_diffusion(tmp_path, size: int | None = None):
    text = (REPO / "grammars" / "cell_reaction_diffusion.cell").read_text()
    text = text.replace("real Da = 0.125;", "real Da = 9007199254740993;")
    if size is not None:
        text = text.replace("ReactionDiffusion(128, 128)", f"ReactionDiffusion({size}, {size})")
    f = tmp_path / "stiff.cell"
    f.write_text(text)
    return f


def test_stiff_rates_fail_fast_with_a_located_message(tmp_path, capsys):
    import resource

    started = time.monotonic()
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    assert main(["trace", str(_reaction_diffusion(tmp_path)), "--steps", "3"]) == 1
    err = capsys.readouterr().err
    assert re.search(r"stiff\.cell:\d+:12: error: the rate equations are too stiff", err)
    assert "ReactionDiffusion::R" in err
    assert time.monotonic() - started < 30  # was 55 s and 4.1 GB before the error
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 600_000  # KB
