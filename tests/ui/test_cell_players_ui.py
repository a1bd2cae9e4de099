"""A .cell piece with players in the studio (issue 14): a players-panel row per player, and the Conductor's
section list jumps to a named section; muting a player in the mixer silences its channel only."""

from __future__ import annotations

from pathlib import Path

import mido

SONATA = Path(__file__).resolve().parents[2] / "grammars" / "tutorial" / "sonata_3_form.cell"


def test_cell_players_are_rows_and_sections_can_be_chosen(make_window, qtbot):
    window = make_window(SONATA)
    qtbot.waitUntil(lambda: window.bridge.performance is not None, timeout=60_000)
    qtbot.waitUntil(lambda: window.players.rowCount() == 3, timeout=10_000)
    assert [window.players.item(r, 0).text() for r in range(3)] == ["violin", "piano", "cello"]
    assert [window.players.cellWidget(r, 1).value() for r in range(3)] == [1, 2, 3]
    box = window.conductor.section_box
    qtbot.waitUntil(lambda: box.count() == 4, timeout=10_000)
    names = [box.itemText(i).split(" (")[0] for i in range(box.count())]
    assert names == ["exposition", "development", "recapitulation", "coda"]
    # the box shows its longest entry whole (it once cut "exposition (1:1:000)" to "expositic")
    longest = max(box.fontMetrics().horizontalAdvance(box.itemText(i)) for i in range(box.count()))
    assert box.sizeHint().width() > longest
    box.activated.emit(names.index("development"))
    qtbot.waitUntil(lambda: abs(window.bridge.position_beats - 48.0) < 1e-9, timeout=5_000)


def test_muting_a_cell_player_drops_only_its_notes():
    from ui.engine_bridge import ChannelMix, Mixer

    class Sink:
        def __init__(self):
            self.got = []

        def send(self, m):
            self.got.append(m)
            return True

    sink = Sink()
    mixer = Mixer(sink)
    mixer.set_players({"violin": 1, "piano": 2, "cello": 3})
    mixer.set_mix("cello", ChannelMix(mute=True))
    for ch in (0, 1, 2):
        mixer.send(mido.Message("note_on", channel=ch, note=60, velocity=90))
    assert [m.channel for m in sink.got if m.type == "note_on"] == [0, 1]


def test_the_status_bar_says_while_the_program_develops(make_window, qtbot):
    from ui.main_window import DEVELOPING

    window = make_window(SONATA)
    bar = window.statusBar()
    seen = []
    bar.messageChanged.connect(seen.append)
    old = window.bridge.performance
    window.editor.setPlainText(window.document.text.replace("set bpm = 100;", "set bpm = 101;"))  # develops anew
    qtbot.waitUntil(lambda: window.bridge.performance is not old, timeout=60_000)
    qtbot.waitUntil(lambda: not window.bridge.busy(), timeout=30_000)
    assert DEVELOPING in seen  # said while the engine worked
    assert bar.currentMessage() != DEVELOPING  # and no longer once it is done
