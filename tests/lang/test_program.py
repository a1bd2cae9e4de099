"""The ``Program`` protocol: both models answer the same questions (kind, name, folder, text, warnings,
settings, title, steps), parse by kind happens in one place, and the title and steps have one answer each."""

from __future__ import annotations

from pathlib import Path

import pytest

from lsys_studio import load
from lsys_studio.errors import UsageError
from lsys_studio.lang.cell_model import CellProgram
from lsys_studio.lang.loader import kind_of_file, parse_program
from lsys_studio.lang.lsystem_model import LSystem
from lsys_studio.lang.program import UNTITLED, Program, program_steps, program_title

GRAMMARS = Path(__file__).resolve().parents[2] / "grammars"


@pytest.mark.parametrize("name", ["eq_11_2_melody.lsys", "timed_8_3.lsys", "cell_triad.cell"])
def test_every_model_is_a_program(name):
    model = load(GRAMMARS / name)
    assert isinstance(model, Program)
    assert model.kind == kind_of_file(name) == ("cell" if name.endswith(".cell") else "lsys")
    assert isinstance(model, CellProgram if model.kind == "cell" else LSystem)
    assert model.name.endswith(name) and model.folder == GRAMMARS
    assert model.source_text == (GRAMMARS / name).read_text(encoding="utf-8")
    assert model.title == name.rsplit(".", 1)[0].replace("_", " ")
    assert model.settings_dict == dict(model.settings)
    assert parse_program(model.to_text(), model.kind, model.name, model.folder).to_text() == model.to_text()


def test_the_title_of_the_piece():
    assert program_title("grammars/eq_11_2_melody.lsys") == "eq 11 2 melody"
    assert program_title("<string>") == program_title("") == UNTITLED
    assert parse_program("axiom: C;", "lsys").title == UNTITLED


def test_the_steps_of_a_model():
    assert parse_program("axiom: C;", "lsys").steps == 1
    assert parse_program("set steps = 4;\naxiom: C;", "lsys").steps == 4
    blocks = "axiom: C;\nlsystem a {\n set steps = 2;\n axiom: C;\n}\nlsystem b {\n set steps = 5;\n axiom: E;\n}\n"
    assert parse_program(blocks, "lsys").steps == 5  # every system derives in step: the longest
    assert parse_program("set steps = 3;\n" + blocks, "lsys").steps == 3  # the file's own wins
    assert program_steps((), ((("steps", 2.0),), ())) == 2
    assert load(GRAMMARS / "cell_triad.cell").steps == 0  # a cell world grows in beats, not steps


def test_one_parse_by_kind():
    assert isinstance(parse_program("axiom: C;", "lsys"), LSystem)
    assert load("axiom: C;").kind == "lsys"
    with pytest.raises(UsageError, match="unknown program kind 'abc'"):
        parse_program("axiom: C;", "abc")
