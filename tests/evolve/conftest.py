"""Helpers for the evolution tests: small genotypes and ways of reading their productions."""

from __future__ import annotations

import math
import random
from pathlib import Path

import pytest
from support.paths import REPO

from lsys_studio.evolve import Probabilities, mutate_lsystem
from lsys_studio.lang.cell_parser import parse_cell
from lsys_studio.lang.lsys_parser import parse_lsys
from lsys_studio.lang.lsystem_model import word_text

PROGRAMS = Path(__file__).resolve().parent / "programs"
GRAMMARS = REPO / "grammars"


def lsys(text: str):
    return parse_lsys(text, "test.lsys")


def successors(model, name: str) -> list[str]:
    """The successors (as text) of every production whose predecessor is ``name``."""
    return [word_text(p.successor) for p in model.productions if p.strict.name == name]


def mutants(model, keys, n: int = 60, value: float = 0.5, seed: int = 1, psi=None):
    """``n`` mutants of ``model`` with only the operators ``keys`` switched on (at ``value``)."""
    rng = random.Random(seed)
    probs = Probabilities.only(*keys, value=value)
    return [mutate_lsystem(model, rng, probs, psi) for _ in range(n)]


def group_sums(model) -> list[float]:
    groups: dict[tuple, list[float]] = {}
    for p in model.productions:
        if p.weight is not None:
            groups.setdefault(p.group_key(), []).append(p.weight)
    return [math.fsum(ws) for ws in groups.values()]


@pytest.fixture
def chords_cell():
    path = PROGRAMS / "chords.cell"
    return parse_cell(path.read_text(), str(path), path.parent)


@pytest.fixture
def helpers():
    return type("H", (), {"lsys": staticmethod(lsys), "successors": staticmethod(successors),
                          "mutants": staticmethod(mutants), "group_sums": staticmethod(group_sums),
                          "grammars": GRAMMARS, "programs": PROGRAMS})
