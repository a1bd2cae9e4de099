"""Screenshots of the main window with every panel showing something, written to artifacts/ (look at
them: nothing overlaps, nothing is empty that should show something). The tests check what they can of
that themselves: the panels' rectangles never intersect, and each panel holds content."""

from __future__ import annotations

import itertools

from PySide6.QtCore import QRect
from PySide6.QtWidgets import QDockWidget

from lsys_studio.music.events import Note


def panel_rects(window) -> dict[str, QRect]:
    rects = {name: QRect(dock.mapTo(window, dock.rect().topLeft()), dock.size())
             for name, dock in window.docks.items() if dock.isVisible()}
    central = window.centralWidget()
    rects["central"] = QRect(central.mapTo(window, central.rect().topLeft()), central.size())
    return rects


def assert_nothing_overlaps(window) -> None:
    rects = panel_rects(window)
    for (a, ra), (b, rb) in itertools.combinations(rects.items(), 2):
        assert not ra.intersects(rb), f"panels {a} {ra} and {b} {rb} overlap"
    for name, r in rects.items():
        assert r.width() >= 120 and r.height() >= 60, f"panel {name} is squeezed to {r}"
        assert window.rect().contains(r), f"panel {name} {r} leaves the window"


def varied(image, at_least: int = 200) -> bool:
    """More than a blank fill: at least ``at_least`` pixels (of every second row and column) differ from
    the corner colour."""
    corner = image.pixel(1, 1)
    return sum(image.pixel(x, y) != corner for x in range(0, image.width(), 2)
               for y in range(0, image.height(), 2)) >= at_least


def shoot(window, qtbot, artifacts_dir, name: str) -> None:
    qtbot.wait(200)
    assert window.grab().save(str(artifacts_dir / f"ui-{name}.png"))


def populated(window, gui, qtbot, at_beats: float) -> None:
    gui.wait_developed(window)
    qtbot.waitUntil(lambda: window.pianoroll is not None, timeout=5_000)
    window.docks["view3d"].show()
    window.bridge.locate(at_beats)
    qtbot.waitUntil(lambda: abs(window.pianoroll.position_beats - at_beats) < 1e-6, timeout=5_000)
    qtbot.waitUntil(lambda: window.library.tree.topLevelItemCount() > 0, timeout=10_000)
    notes = [n for n in window.bridge.performance.events if isinstance(n, Note)]
    window.pianoroll.select(notes[len(notes) // 2])
    window.tree.select_source(notes[len(notes) // 2].source)


def test_screenshot_of_the_sonata_with_every_panel_populated(make_window, receiver, gui, qtbot, artifacts_dir):
    window = make_window(gui.example_piece(), receiver)
    populated(window, gui, qtbot, 30.0)
    window.bridge.play()
    qtbot.waitUntil(lambda: window.bridge.state == "playing", timeout=5_000)
    qtbot.wait(1500)
    shoot(window, qtbot, artifacts_dir, "main-window-sonata")
    window.bridge.stop()
    assert_nothing_overlaps(window)
    assert len(window.tree.labels()) > 5
    assert window.players.rowCount() >= 1
    assert window.pianoroll.sections and window.conductor.time_bar.sections
    assert window.conductor.status_label.text() == "PLAYING"
    assert window.messages.rows()
    assert varied(window.pianoroll.grab().toImage())
    for name, dock in window.docks.items():
        assert isinstance(dock, QDockWidget)
        assert dock.widget().grab().save(str(artifacts_dir / f"ui-panel-{name}.png"))


def test_screenshot_of_two_players_with_curves_and_a_growing_plant(make_window, gui, qtbot, artifacts_dir):
    window = make_window(gui.data / "tour.lsys")
    populated(window, gui, qtbot, 40.0)
    qtbot.waitUntil(lambda: window.view3d.image is not None and window.view3d.segment_count() > 10, timeout=10_000)
    window.view3d.orbit(25, 5)
    qtbot.waitUntil(lambda: window.view3d.renders >= 2, timeout=5_000)
    shoot(window, qtbot, artifacts_dir, "main-window-tour")
    assert_nothing_overlaps(window)
    assert window.players.rowCount() == 2
    assert varied(window.view3d.image)
    assert window.view3d.grab_image().save(str(artifacts_dir / "ui-panel-view3d-tour.png"))
    lanes = {title: [i for i in window.pianoroll._items if i.getViewBox() is plot.getViewBox()]
             for title, plot in window.pianoroll.lanes.items()}
    assert all(lanes.values()), "a controller lane is empty"


def test_screenshot_of_an_error_in_the_editor_and_the_cell_editor(make_window, gui, qtbot, artifacts_dir, tmp_path):
    path = tmp_path / gui.example_piece().name
    path.write_text(gui.example_piece().read_text())
    window = make_window(path)
    text = window.document.text
    window.editor.setPlainText(text.replace("rules:", "rulez:", 1) if path.suffix == ".cell"
                               else text.replace("C -> E;", "C -> E(;"))
    qtbot.waitUntil(lambda: bool(window.editor.diagnostics), timeout=5_000)
    line = window.editor.diagnostics[0].line
    window.editor.go_to(line, 1, 0)
    shoot(window, qtbot, artifacts_dir, "editor-error")
    assert window.messages.rows()[0][0] == "error"
    window.editor.setPlainText(text)
    qtbot.waitUntil(lambda: not window.editor.diagnostics, timeout=5_000)
    node = next(n for n in window.tree.root_node.walk() if n.kind in ("module", "production"))
    window.tree.select_path(node.path)
    dialog = window.tree.open_fragment_editor("replace")
    dialog.resize(640, 360)
    qtbot.waitExposed(dialog)
    qtbot.wait(100)
    assert dialog.grab().save(str(artifacts_dir / "ui-cell-editor.png"))
    assert dialog.editor.toPlainText().strip()
    dialog.reject()
