"""Shared helpers for the cell-engine tests (test modules cannot import each other)."""


import pytest

import lsys_studio
from lsys_studio.develop.cells import CellWorld, Interpreter
from lsys_studio.interpret.cell_music import cell_development
from lsys_studio.interpret.select import perform
from lsys_studio.lang.cell_parser import parse_cell
from support.paths import REPO

GRAMMARS = REPO / "grammars"


class Recorder(Interpreter):
    """Remembers every birth and death: (name, time, uid, params)."""

    def start(self, world):
        self.births, self.deaths = [], []

    def born(self, cell, t):
        self.births.append((cell.name, t, cell.uid, cell.params()))

    def died(self, cell, t):
        self.deaths.append((cell.name, t, cell.uid))

    def named(self, suffix):
        return [b for b in self.births if b[0].split("::")[-1] == suffix]


class Helpers:
    grammars = GRAMMARS

    @staticmethod
    def example(name, **kw):
        return lsys_studio.load(GRAMMARS / name, **kw)

    @staticmethod
    def parse(text, **kw):
        return parse_cell(text, "test.cell", **kw)

    @staticmethod
    def world(model_or_text, record=False, **options):
        model = parse_cell(model_or_text, "test.cell") if isinstance(model_or_text, str) else model_or_text
        rec = Recorder()
        world = CellWorld(model, interpreters=[rec] if record else [], **options)
        return (world, rec) if record else world

    @staticmethod
    def music(model_or_text, beats=None, **options):
        """The Performance a program plays (through the Development protocol)."""
        model = parse_cell(model_or_text, "test.cell") if isinstance(model_or_text, str) else model_or_text
        return perform(cell_development(model, beats=beats, **options), beats=beats)

    @staticmethod
    def of_type(perf, name):
        return [e for e in perf.events if type(e).__name__ == name]


@pytest.fixture
def cells():
    return Helpers
