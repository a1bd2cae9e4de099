"""Issue 20 §4: the size limit bounds one word; a derivation has its own work budget, so ``derive -n 1000000000``
of a word that never grows stops with a located error saying which limit and how to raise it (main ran for ever
in flat memory), and so does ``derive --time`` of a timed system far in the future."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from lsys_studio.develop.budget import (
    CONTEXT_MODULE_COST,
    HIERARCHICAL_MODULE_COST,
    MAX_DERIVATION_WORK,
    STEP_COST,
    TIMED_REWRITE_COST,
)
from lsys_studio.develop.engines import compile_model, derive, timed_system
from lsys_studio.errors import GrowthLimitError
from lsys_studio.lang.lsys_parser import parse_lsys

FOREVER = "axiom: C;\nC -> C;\n"


def test_a_billion_steps_are_refused_before_any_work_at_the_axiom():
    model = parse_lsys(FOREVER, "forever.lsys")
    began = time.process_time()
    with pytest.raises(GrowthLimitError) as err:
        derive(model, 1_000_000_000)
    assert time.process_time() - began < 0.5  # refused, not counted down
    d = err.value.first
    assert (d.file, d.line, d.column, d.length) == ("forever.lsys", 1, 1, len("axiom: C;"))
    assert "1,000,000,000 derivation steps" in d.message and f"{MAX_DERIVATION_WORK:,}" in d.message
    assert "--max-work N" in d.message


def test_the_error_points_at_set_steps_when_the_program_has_one():
    model = parse_lsys("// a loop\nset steps = 200000;\n" + FOREVER, "loop.lsys")
    with pytest.raises(GrowthLimitError) as err:
        compile_model(model).derive(model.steps)
    d = err.value.first
    assert (d.line, d.column, d.length) == (2, 1, len("set steps = 200000;"))


def test_every_step_of_a_small_word_within_the_budget_is_derived():
    model = parse_lsys(FOREVER)
    steps = 5_000_000 // STEP_COST
    assert str(derive(model, steps, work_limit=5_000_000)) == "C"
    with pytest.raises(GrowthLimitError):
        derive(model, steps + 1, work_limit=5_000_000)


@pytest.mark.parametrize("engine, cost", [("discrete", 1), ("context", CONTEXT_MODULE_COST),
                                          ("hierarchical", HIERARCHICAL_MODULE_COST)])
def test_a_large_word_that_never_grows_overspends_at_a_known_step(engine, cost):
    """A step costs the modules of its word times the engine's cost (at least STEP_COST): 2 000 modules, a
    budget of 1 000 000, so the discrete engine's step 501 overspends; in every engine."""
    axiom = " ".join(["A"] * 2000)
    text = {"discrete": f"axiom: {axiom};\nA -> A;\n",
            "context": f"axiom: {axiom};\nA -> A;\nC E | G -> D;\n",
            "hierarchical": f"lsystem L {{ axiom: a; a -> a; }}\naxiom: L {axiom[2:]};\nA -> A;\n"}[engine]
    model = parse_lsys(text, "big.lsys")
    compiled = compile_model(model, work_limit=1_000_000)
    assert type(compiled).__name__ == {"discrete": "CompiledLSystem", "context": "ContextLSystem",
                                       "hierarchical": "HierarchicalLSystem"}[engine]
    last = 1_000_000 // (2000 * cost)
    assert len(compiled.derive(last)) == 2000
    with pytest.raises(GrowthLimitError) as err:
        list(compile_model(model, work_limit=1_000_000).derivation(600))
    assert f"derivation step {last + 1} of 600 spends {(last + 1) * 2000 * cost:,}" in err.value.first.message


def test_deriving_further_on_a_kept_engine_spends_the_budget_too():
    """derive(n) after derive(m < n) continues from mu_m (the engine keeps it): those steps are counted."""
    model = parse_lsys("axiom: " + " ".join(["F(1)"] * 2000) + ";\nF(x) -> F(x);\n", "kept.lsys")
    compiled = compile_model(model, work_limit=1_000_000)
    compiled.derive(10)
    with pytest.raises(GrowthLimitError) as err:
        compiled.derive(700)
    assert "derivation step 501 of 700" in err.value.first.message


def test_the_timed_word_far_in_the_future_is_bounded_at_the_axiom():
    model = parse_lsys("// a clock\naxiom: (T, 0);\n(T, 1) -> (T, 0);\n", "clock.lsys")
    system = timed_system(model, work_limit=4_000_000)
    assert len(system.word_at(1000.5)) == 1
    with pytest.raises(GrowthLimitError) as err:
        system.word_at(1e12)  # about 20 000 rewrites, not 10^12
    d = err.value.first
    assert (d.file, d.line, d.column) == ("clock.lsys", 2, 1) and "budget of 4,000,000" in d.message
    assert f"a timed module rewritten costs {TIMED_REWRITE_COST}" in d.message and "--max-work N" in d.message


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "lsys_studio.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def test_the_derive_command_stops_with_the_located_message_and_max_work_raises_it(tmp_path):
    (tmp_path / "c.lsys").write_text(FOREVER)
    out = _cli("derive", "-n", "1000000000", "c.lsys", cwd=tmp_path)
    assert out.returncode == 1 and out.stdout == ""
    assert out.stderr.startswith("c.lsys:1:1: error: 1,000,000,000 derivation steps") and "Traceback" not in out.stderr
    assert "--max-work N" in out.stderr
    out = _cli("derive", "-n", "3", "--max-work", "2000", "c.lsys", cwd=tmp_path)
    assert out.returncode == 1 and "budget of 2,000" in out.stderr
    out = _cli("derive", "-n", "2", "--max-work", "2000", "c.lsys", cwd=tmp_path)
    assert (out.returncode, out.stdout) == (0, "C\n")
    out = _cli("derive", "-n", "2", "--max-work", "10", "c.lsys", cwd=tmp_path)
    assert out.returncode == 2 and "--max-work must be at least 1,000" in out.stderr
