"""Helpers for the turtle tests, as fixtures (pytest's importlib mode: test modules cannot import each other).

* ``make_word(*modules)``: a word from module names or (name, params) pairs over every turtle command.
* ``same_geometry(a, b)``: assert two geometries hold the same rows (lines, cylinders, primitives, path).
* ``grammars``: the folder of example programs.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from lsys_studio.develop.word import Alphabet, Word
from lsys_studio.geometry.turtle_commands import COMMANDS
from support.paths import REPO

ALL_NAMES = (*COMMANDS, "X")  # X: a module the turtle ignores


def _make_word(*modules, names=ALL_NAMES) -> Word:
    return Word.from_modules(Alphabet(names), modules)


def _same_geometry(a, b, atol: float = 1e-9) -> None:
    for part in ("lines", "cylinders", "primitives", "path"):
        x, y = getattr(a, part), getattr(b, part)
        assert len(x) == len(y), f"{part}: {len(x)} rows against {len(y)}"
        for f in fields(x):
            u, v = getattr(x, f.name), getattr(y, f.name)
            if u is None or v is None:
                assert u is None and v is None, f"{part}.{f.name}: only one side has values"
                continue
            assert u.shape == v.shape, f"{part}.{f.name}: shape {u.shape} against {v.shape}"
            np.testing.assert_allclose(u.astype(float), v.astype(float), atol=atol, err_msg=f"{part}.{f.name}")


@pytest.fixture
def make_word():
    return _make_word


@pytest.fixture
def same_geometry():
    return _same_geometry


@pytest.fixture
def grammars() -> Path:
    return REPO / "grammars"
