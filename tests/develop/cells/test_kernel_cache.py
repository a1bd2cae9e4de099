"""A large grid's compiled kernels come from the per-user cache in a later process (issue 12: cells-rd paid
numba's compile, about 3.5 s, in every fresh process), give the same states as compiled afresh and as with
the cache off; and numba is imported only by a program that needs a compiled kernel."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]

CHILD = """
import json, sys
from pathlib import Path
from lsys_studio.develop.cells import CellWorld, fused
from lsys_studio.lang.cell_parser import parse_cell
rd = Path(sys.argv[1])
model = parse_cell(rd.read_text().replace("ReactionDiffusion(128, 128)", "ReactionDiffusion(64, 64)"), rd.name)
world = CellWorld(model)
world.develop(5.5)
kernel = world._vectors[0]._kernel
stage = fused.kernels()._stage1
v = world._vectors[0]
v.sync()
print(json.dumps({"compiled": kernel is not None,
                  "kernel_hits": sum(kernel.stats.cache_hits.values()) if kernel is not None else 0,
                  "stage_cached": fused.kernels().CACHE,
                  "stage_calls": sum(stage.stats.cache_hits.values()) + sum(stage.stats.cache_misses.values()),
                  "state": [list(c.s) for c in world.cells()][:: 97]}))
"""


def _run(cache_dir: str) -> dict:
    env = dict(os.environ, LSYS_STUDIO_CACHE=cache_dir, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", CHILD, str(ROOT / "grammars" / "cell_reaction_diffusion.cell")],
                         env=env, capture_output=True, text=True, timeout=300, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_second_process_loads_the_generated_kernel_and_gets_the_same_states(tmp_path):
    first = _run(str(tmp_path))
    modules = list((tmp_path / "cell-kernels").glob("k_*.py"))
    assert first["compiled"] and first["kernel_hits"] == 0 and len(modules) == 1
    assert list((tmp_path / "cell-kernels" / "__pycache__").glob(f"{modules[0].stem}.*.nbc"))
    second = _run(str(tmp_path))
    assert second["compiled"] and second["kernel_hits"] == 1  # machine code loaded, not compiled
    assert second["state"] == first["state"]
    assert list((tmp_path / "cell-kernels").glob("k_*.py")) == modules  # the same entry, not rewritten


def test_with_the_cache_off_the_kernel_is_compiled_in_the_process_with_the_same_states(tmp_path):
    cached = _run(str(tmp_path))
    off = _run("off")
    assert off["compiled"] and not off["stage_cached"] and off["state"] == cached["state"]


def test_loading_and_playing_a_program_does_not_import_numba():
    code = ("import sys\nfrom lsys_studio.interpret.select import development_for, perform\n"
            "from lsys_studio.lang.loader import load\n"
            "perform(development_for(load('axiom: A; A -> A B; B -> A;')))\n"
            "print('numba' in sys.modules, 'scipy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, PYTHONPATH=str(ROOT)),
                         capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.split() == ["False", "False"]
