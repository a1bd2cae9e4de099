"""The evolution window under Xvfb: breed three generations by clicking, hear one child by pointing at it
(the MIDI a real JACK receiver gets comes from that child only), and save it with its lineage."""

from __future__ import annotations

import json

from PySide6.QtCore import QPoint, Qt
from PySide6.QtWidgets import QToolBar

from lsys_studio.lang.loader import load


def _click(qtbot, window, key: str) -> None:
    bar = window.findChild(QToolBar, "evolution")
    button = bar.widgetForAction(window.actions_[key])
    assert button.isEnabled(), f"'{key}' is disabled"
    qtbot.mouseClick(button, Qt.MouseButton.LeftButton)


def _cyclic_run(got: list, cycle: list) -> bool:
    """``got`` is a contiguous run of ``cycle`` repeated."""
    if not cycle:
        return not got
    doubled = cycle * (len(got) // len(cycle) + 2)
    return any(doubled[i:i + len(got)] == got for i in range(len(cycle)))


def test_breed_three_generations_audition_a_child_by_pointing_and_save_it(qtbot, receiver, gui, tmp_path):
    from ui.evolution import EvolutionWindow

    window = EvolutionWindow(gui.grammars / "eq_11_2_melody.lsys", output_port=receiver.client, seed=5,
                             children=8, workers=2, save_folder=tmp_path / "saved")
    qtbot.addWidget(window)
    window.show()
    qtbot.waitExposed(window)
    with qtbot.waitSignal(window.generationShown, timeout=60_000):
        _click(qtbot, window, "breed")
    assert window.generation.number == 1 and len(window.tiles) == 1 + len(window.generation.children)

    for number in (2, 3):
        chosen = window.tiles[1].child
        qtbot.mouseClick(window.tiles[1], Qt.MouseButton.LeftButton)
        assert window.selected == [1] and window.tiles[1].selected
        with qtbot.waitSignal(window.generationShown, timeout=60_000):
            _click(qtbot, window, "next")
        gen = window.generation
        assert gen.number == number and gen.parent.id == chosen.id
        assert window.tiles[0].child.id == chosen.id  # the parent is shown first
        assert all(c.genotype.parents == (chosen.id,) for c in gen.children)
    assert f"generation 3: parent {window.generation.parent.id}" in window.listing.toPlainText()

    def notes(tile):
        return [(n.pitch, n.velocity) for n in tile.child.phenotype.performance.notes()]

    candidates = [t for t in window.tiles[1:] if len(notes(t)) >= 3
                  and all(notes(o) != notes(t) for o in window.tiles if o is not t)]
    assert candidates, "no child with a melody of its own to listen for"
    tile = candidates[0]
    _click(qtbot, window, "audition")
    qtbot.waitUntil(lambda: window.conductor is not None, timeout=20_000)
    centre = QPoint(tile.width() // 2, tile.height() // 3)
    qtbot.mouseMove(tile.roll, QPoint(tile.roll.width() // 2, tile.roll.height() // 2))
    qtbot.mouseMove(tile, centre)
    qtbot.waitUntil(lambda: window.mix.weights[tile.index] == 1.0, timeout=10_000)
    qtbot.wait(400)
    receiver.clear()
    qtbot.wait(3000)
    got = [(m.note, m.velocity) for m in receiver.note_ons()]
    assert len(got) >= 3
    assert _cyclic_run(got, notes(tile)), f"heard {got}, the child plays {notes(tile)}"
    _click(qtbot, window, "stop")
    qtbot.mouseClick(tile.play, Qt.MouseButton.LeftButton)  # each child is playable on its own too
    qtbot.waitUntil(lambda: window.mix is not None and window.mix.weights[tile.index] == 1.0, timeout=20_000)
    assert sum(window.mix.weights) == 1.0 and not window.following
    _click(qtbot, window, "stop")

    qtbot.mouseClick(tile, Qt.MouseButton.LeftButton)
    assert window.selected == [tile.index]
    _click(qtbot, window, "save")
    saved = tmp_path / "saved" / f"{tile.child.id}.lsys"
    assert saved.is_file()
    assert load(saved).to_text() == load(tile.child.genotype.text).to_text()
    lineage = json.loads((tmp_path / "saved" / "lineage.json").read_text())
    ancestry = lineage["individuals"]
    assert ancestry[tile.child.id]["parents"] == [window.generation.parent.id]
    assert len(ancestry) == 4  # g000 and one individual from each of the three generations
    window.close()


def test_mate_two_children_then_undo_the_generation(qtbot, gui, tmp_path):
    from ui.evolution import EvolutionWindow

    window = EvolutionWindow(gui.grammars / "markov_11_5_3.lsys", output_port=None, seed=2, children=6,
                             workers=2, save_folder=tmp_path)
    qtbot.addWidget(window)
    window.show()
    qtbot.waitExposed(window)
    with qtbot.waitSignal(window.generationShown, timeout=60_000):
        _click(qtbot, window, "breed")
    first = window.generation
    a, b = window.tiles[1].child, window.tiles[2].child
    qtbot.mouseClick(window.tiles[1], Qt.MouseButton.LeftButton)
    qtbot.mouseClick(window.tiles[2], Qt.MouseButton.LeftButton)
    assert window.selected == [1, 2]
    with qtbot.waitSignal(window.generationShown, timeout=60_000):
        _click(qtbot, window, "mate")
    assert window.generation.number == 2 and window.generation.mate.id == b.id
    assert all(c.genotype.parents == (a.id, b.id) for c in window.generation.children)
    with qtbot.waitSignal(window.generationShown, timeout=60_000):
        _click(qtbot, window, "undo")
    assert window.generation is first and [t.child.id for t in window.tiles][1:] == [c.id for c in first.children]
    window.close()


def test_the_child_grid_reflows_to_the_window_and_the_rates_stay_readable(qtbot, gui, tmp_path):
    from ui.evolution import COLUMNS, EvolutionWindow, RatesPanel

    window = EvolutionWindow(gui.grammars / "eq_11_2_melody.lsys", seed=5, children=8, workers=1,
                             save_folder=tmp_path / "saved")
    qtbot.addWidget(window)
    window.show()
    qtbot.waitExposed(window)
    with qtbot.waitSignal(window.generationShown, timeout=60_000):
        _click(qtbot, window, "breed")
    assert window.frameGeometry().width() <= window.screen().availableGeometry().width()
    for width in (900, 1300):
        window.resize(width, 800)
        qtbot.waitUntil(lambda: window.grid.columns < COLUMNS, timeout=2_000)
        qtbot.wait(50)
        scroll = window.centralWidget()
        assert not scroll.horizontalScrollBar().isVisible(), f"tiles hidden behind a scrollbar at {width} px"
        rightmost = max(x + w for x, _y, w, _h in window.grid.tile_rects())
        assert rightmost <= scroll.viewport().width()
    panel = window.findChildren(RatesPanel)[0]
    spin = next(iter(panel.rates.values()))
    assert panel.tree.columnWidth(1) >= spin.sizeHint().width() - 4  # the rate's box is not clipped
