"""The strip of live controls: one slider per bound name, moved by the mouse when no controller is connected,
following a controller when one moves; in the window, a slider moved while playing changes the notes heard."""

from __future__ import annotations

from collections import Counter

import pytest
from PySide6.QtCore import Qt

from lsys_studio.lang.loader import parse_program
from ui.live_strip import STEPS, LiveStrip

PROGRAM = """live high = cc(1, default 0, min 0, max 1);
live loud = cc(11, default 0.5, min 0.25, max 1);
live call = notes();
set bpm = 120; set steps = 400; set step_beats = 0.5;
axiom: x;
x : high > 0.5 -> x velN(loud) EN G5;
x -> x velN(loud) EN C4;
G5 -> ; C4 -> ;
"""


def test_the_strip_has_a_slider_per_value_and_follows_controllers(qtbot):
    strip = LiveStrip()
    qtbot.addWidget(strip)
    strip.set_bindings(list(parse_program(PROGRAM, "lsys").live), {"loud": 1.0})
    assert strip.isVisibleTo(None) or not strip.isHidden()
    assert set(strip.sliders) == {"high", "loud"} and "call" in strip.labels  # notes(): a label, no slider
    assert strip.value("loud") == 1.0 and strip.value("high") == 0.0  # kept value, default
    with qtbot.waitSignal(strip.moved, timeout=1000) as moved:
        strip.sliders["high"].setFocus()
        qtbot.keyClick(strip.sliders["high"], Qt.Key.Key_End)  # the hand moves it all the way
    assert moved.args == ["high", 1.0]
    seen = []
    strip.moved.connect(lambda name, value: seen.append(name))
    strip.show_values({"loud": 0.25})  # a controller moved: the slider follows, nothing is echoed back
    assert strip.sliders["loud"].value() == 0 and seen == []
    strip.set_bindings([])
    assert strip.isHidden() and not strip.sliders


@pytest.mark.realtime
def test_a_slider_moved_while_playing_changes_what_is_heard(make_window, receiver, gui, tmp_path, qtbot):
    path = tmp_path / "live.lsys"
    path.write_text(PROGRAM)
    window = make_window(path, receiver)
    qtbot.waitUntil(lambda: set(window.live_strip.sliders) == {"high", "loud"}, timeout=5000)
    assert not window.docks["live"].isHidden()
    receiver.clear()
    before = gui.jack_server.xruns()
    window.bridge.play()
    qtbot.waitUntil(lambda: window.bridge.state == "playing", timeout=5000)
    qtbot.wait(1200)
    window.live_strip.sliders["high"].setValue(STEPS)  # as the mouse would: the bridge gets 'moved'
    qtbot.wait(1500)
    window.bridge.stop()
    qtbot.waitUntil(lambda: window.bridge.state == "stopped", timeout=5000)
    qtbot.wait(300)
    missed = gui.jack_server.xruns() - before
    # the export is what was heard: the take renders C4 until the move, G5 from the next step on
    heard = [n.pitch for n in window.bridge._heard_performance().notes()]
    switch = heard.index(79)
    assert switch > 0 and set(heard[:switch]) == {60} and set(heard[switch:]) == {79}, heard
    got = [m.note for m in receiver.note_ons()]
    if missed:  # JACK lost cycles: the receiver may have lost notes, never got others
        assert not Counter(got) - Counter(heard), (got, heard)
    else:
        assert got[:len(heard)] == heard, (got, heard)
