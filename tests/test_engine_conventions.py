"""Repository-wide conventions of the engine (issue 12): one definition per shared constant and class, and
imports at the top of modules except for the heavy optional externals."""

from __future__ import annotations

import ast
from collections import Counter
from pathlib import Path

import pytest

from lsys_studio.lang import functions
from lsys_studio.music import events
from lsys_studio.timing import tempo

ENGINE = Path(__file__).resolve().parents[1] / "lsys_studio"
# a function-level import is allowed only for these (each says why in a comment at the import)
LAZY_ALLOWED = ("music21", "ui")
LAZY_SITES = {
    ("evolve/worker.py", "lsys_studio.evolve.offspring"),  # after the parent-death signal is set
    ("cli/play.py", "lsys_studio.devices.synth"),  # loads libfluidsynth, needed only without --port
    ("develop/cells/fused.py", "lsys_studio.develop.cells"),  # kernels: numba (0.4 s), only for large grids
}


def _modules() -> list[tuple[str, ast.Module]]:
    return [(str(p.relative_to(ENGINE)), ast.parse(p.read_text(encoding="utf-8")))
            for p in sorted(ENGINE.rglob("*.py"))]


def test_function_level_imports_only_for_heavy_optional_externals():
    modules = _modules()
    assert len(modules) > 50  # the scan sees the engine
    found = []
    for rel, tree in modules:
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom):
                    name = "." * node.level + (node.module or "")
                elif isinstance(node, ast.Import):
                    name = node.names[0].name
                else:
                    continue
                if name.split(".")[0] in LAZY_ALLOWED or (rel, name) in LAZY_SITES:
                    continue
                found.append(f"{rel}:{node.lineno} imports {name} inside {fn.name}()")
    assert not found, "move these imports to the top of their modules:\n" + "\n".join(found)


def _definitions() -> Counter[str]:
    seen: Counter[str] = Counter()
    for _rel, tree in _modules():
        for node in tree.body:
            if isinstance(node, ast.ClassDef):
                seen[f"class {node.name}"] += 1
            targets = node.targets if isinstance(node, ast.Assign) else \
                [node.target] if isinstance(node, ast.AnnAssign) else []
            for t in targets:
                if isinstance(t, ast.Name):
                    seen[t.id.lstrip("_")] += 1
    return seen


@pytest.mark.parametrize("name", ["DEFAULT_SEED", "DEFAULT_BPM", "RUNTIME_ERRORS", "class TimeSignature"])
def test_one_definition(name):
    assert _definitions()[name] == 1, f"{name} is defined {_definitions()[name]} times in the engine"


def test_the_shared_definitions_live_in_the_lowest_layer_that_needs_them():
    assert functions.DEFAULT_SEED == 1 and functions.Env().seed == functions.DEFAULT_SEED
    for exc in (ZeroDivisionError, OverflowError, ValueError, TypeError, functions.FunctionError):
        assert issubclass(exc, functions.RUNTIME_ERRORS)
    assert tempo.DEFAULT_BPM == 120 and tempo.TempoMap().bpm_at(0) == tempo.DEFAULT_BPM
    assert events.TimeSignature(0).bar_length == 4
