"""Issue 17 f under Xvfb: toggling Mute (or Solo) in the Players panel splices only that option into the
player's statement; saved and reopened, the program comes back muted as it was left, in the panel and in
what the engine's mixer lets through."""

from __future__ import annotations

import difflib

import pytest

LSYS = """// a tune and a bass, with comments
#define LOW C2 G1
set steps = 1;
axiom: C4 E4 G4;   // the tune
lsystem low { axiom: LOW; }
player tune, program "Flute";   // keep the flute
player bass: low, channel 2, program 33;
"""

CELL = """// a scale and a drone
set beats = 4;
system scale() {
    module note(integer n) {
      rules:
        : age > QN && n < 4 : -> note(n + 1);
        : age > QN : -> ;
      geom:
        absN(60) incN(n, 0) N;
    }
} note(1);
system drone() {
    module hold() { rules: : age > WN : -> ; geom: absN(36) N; }
} hold();
system piece() { } scale() drone();
player melody: scale, program "Oboe";   // the tune
player low: drone, channel 2;
"""


def _changed(old: str, new: str) -> list[str]:
    return [ln for ln in difflib.ndiff(old.splitlines(), new.splitlines()) if ln[:1] in "+-"]


@pytest.mark.parametrize("name, text", [("duo.lsys", LSYS), ("duo.cell", CELL)])
def test_mute_toggled_in_the_panel_is_saved_and_reopens_as_left(make_window, gui, tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    window = make_window(path)
    panel = window.players
    second = panel.players[1].name
    assert not panel.cellWidget(1, 3).isChecked()
    panel.cellWidget(1, 3).setChecked(True)  # the composer mutes the second player
    gui.wait_developed(window)
    last = text.splitlines()[-1]
    assert _changed(text, window.document.text) == [f"- {last}", f"+ {last[:-1]}, mute 1;"]
    assert window.bridge.mixer.mix[second].mute  # heard muted at once
    window.document.save()
    assert path.read_text() == window.document.text

    again = make_window(path)  # reopened: muted as it was left
    row = again.players.row_of(second)
    assert again.players.cellWidget(row, 3).isChecked() and not again.players.cellWidget(1 - row, 3).isChecked()
    assert again.bridge.mixer.mix[second].mute
    again.players.cellWidget(row, 4).setChecked(True)  # solo it too: one more option, nothing else moves
    gui.wait_developed(again)
    assert _changed(path.read_text(), again.document.text) == [f"- {last[:-1]}, mute 1;",
                                                               f"+ {last[:-1]}, mute 1, solo 1;"]
    again.document.undo_stack.undo()
    gui.wait_settled(again)
    assert again.document.text == path.read_text()
