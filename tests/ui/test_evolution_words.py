"""Issue 17 e under Xvfb: the evolution window speaks of each child in musical words (no operator codes),
reports what a cell child truly grew into (notes, beats, cells; never "0 modules"), drops silent children,
and saves to the user's documents by default (never into the installation or grammars/)."""

from __future__ import annotations

import re

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QToolBar
from support.paths import REPO

from lsys_studio.evolve.offspring import Phenotype
from lsys_studio.evolve.population import Child, Genotype, _silenced

_CODE = re.compile(r"\b[A-DKTX]\.\d\b")


def _breed(qtbot, window) -> None:
    bar = window.findChild(QToolBar, "evolution")
    window.show()
    qtbot.waitExposed(window)
    with qtbot.waitSignal(window.generationShown, timeout=120_000):
        qtbot.mouseClick(bar.widgetForAction(window.actions_["breed"]), Qt.MouseButton.LeftButton)


def test_cell_children_are_described_in_musical_words_with_true_counts(qtbot, gui, tmp_path):
    from ui.evolution import EvolutionWindow

    window = EvolutionWindow(gui.grammars / "cell_scale.cell", output_port=None, seed=3, children=6, workers=2,
                             save_folder=tmp_path / "saved")
    qtbot.addWidget(window)
    _breed(qtbot, window)
    children = window.tiles[1:]
    assert children, window.listing.toPlainText()
    for tile in children:
        title, change, tip = tile.title.text(), tile.change.text(), tile.toolTip()
        assert "modules" not in title and re.search(r"\d+ notes?, [\d.]+ beats, \d+ cells? at the end", title), title
        assert change and not _CODE.search(change) and not _CODE.search(tip), (change, tip)
        assert tile.child.phenotype.notes > 0  # a silent child is not offered
    listing = window.listing.toPlainText()
    assert "0 modules" not in listing and not _CODE.search(listing), listing
    assert re.search(r"ok +\d+ notes?, [\d.]+ beats, \d+ cells? at the end", listing), listing
    qtbot.wait(500)
    window.grab().save(str(tmp_path / "evolution_cells.png"))
    window.close()


def test_lsys_children_name_their_voices_and_changes(qtbot, gui, tmp_path):
    from ui.evolution import EvolutionWindow

    window = EvolutionWindow(gui.grammars / "trio_players_11_6_2.lsys", output_port=None, seed=1, children=6,
                             workers=2, save_folder=tmp_path / "saved")
    qtbot.addWidget(window)
    _breed(qtbot, window)
    lines = [line for t in window.tiles[1:] for line in t.child.genotype.changes]
    assert lines and not any(_CODE.search(line) for line in lines), lines
    assert any(line.startswith(("lead", "bass", "pad", "a new rule for")) for line in lines), lines
    assert all(t.child.summary().endswith("modules") for t in window.tiles[1:])
    qtbot.wait(500)
    window.grab().save(str(tmp_path / "evolution_trio.png"))
    window.close()


def test_a_child_grown_silent_is_dropped_with_the_reason():
    parent = Child(Genotype("g000", "axiom: C;"), Phenotype(True, notes=4))
    silent = Child(Genotype("g001-c01", "axiom: ;"), Phenotype(True, notes=0, beats=0.0))
    kept = _silenced(silent, parent)
    assert not kept.ok and kept.reason == "silent: no notes (its parent plays 4)"
    turtle = Child(Genotype("g000", "axiom: F;"), Phenotype(True, notes=0))
    assert _silenced(silent, turtle).ok  # a drawing's children draw: silence is what it is


def test_the_default_save_folder_is_in_the_users_documents(qtbot, gui, make_window, tmp_path):
    from ui.settings import documents_folder, evolved_folder

    program = tmp_path / "tune.lsys"  # a copy, as a composer's own file would be
    program.write_text((gui.grammars / "eq_11_2_melody.lsys").read_text())
    window = make_window(program)
    evolution = window.open_evolution()
    qtbot.addWidget(evolution)
    folder = evolution.save_folder.text()
    assert folder == str(evolved_folder(program)) == str(documents_folder() / "LSys Studio" / "evolved" / "tune")
    assert not folder.startswith((str(REPO), str(tmp_path))) and "grammars" not in folder
    evolution.close()
