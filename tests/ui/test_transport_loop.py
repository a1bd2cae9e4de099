"""The transport as a composer uses it, in the real window under Xvfb, into a real JACK receiver: a loop
dragged on the time bar (and typed) wraps with every note ended, the metronome and its count-in click on the
beats, "waiting for timecode" while chasing nothing, controller lanes folded by hand, and the 50 ms GUI-thread
watchdog while looping and while zooming the roll."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from PySide6.QtCore import QPoint, QPointF, Qt, QTimer
from support.jack_fixtures import gui_gaps_kept, receiver_judged

from lsys_studio.playback.metronome import ACCENT_PITCH, BEAT_PITCH, CLICK_CHANNEL

TRIO = "trio_players_11_6_2.lsys"


def balanced(receiver) -> bool:
    held: dict = {}
    for m in receiver.messages():
        key = (m.channel, getattr(m, "note", None))
        if m.type == "note_on" and m.velocity:
            held[key] = held.get(key, 0) + 1
        elif m.type in ("note_on", "note_off"):
            held[key] = held.get(key, 0) - 1
    return all(n <= 0 for n in held.values())


def drag(qtbot, widget, x0: float, x1: float) -> None:
    y = widget.height() // 2
    qtbot.mousePress(widget, Qt.MouseButton.LeftButton, pos=QPoint(round(x0), y))
    for k in range(1, 9):
        qtbot.mouseMove(widget, QPoint(round(x0 + (x1 - x0) * k / 8), y))
    qtbot.mouseRelease(widget, Qt.MouseButton.LeftButton, pos=QPoint(round(x1), y))


class Watchdog:
    """Beats of a 5 ms timer on the GUI thread: the gaps, with how much of each this process (and the X server)
    waited for a CPU (``machine_wait``)."""

    def __init__(self, machine_wait) -> None:
        self.wait, self.gaps, self.timer = machine_wait, [], QTimer()
        self.timer.setInterval(5)
        self.timer.timeout.connect(self._beat)

    def _beat(self) -> None:
        now, waited = time.monotonic(), self.wait()
        self.gaps.append((now - self.last[0], waited - self.last[1]))
        self.last = (now, waited)

    def __enter__(self):
        self.last = (time.monotonic(), self.wait())
        self.timer.start()
        return self

    def __exit__(self, *exc) -> None:
        self.timer.stop()

    def ours(self) -> list[float]:
        """Gaps of 50 ms or more not explained by the machine keeping this process off the CPU."""
        return [g for g, waited in self.gaps if g - waited >= 0.050]

    def longest(self) -> float:
        return max(g for g, _ in self.gaps)

    def report(self) -> None:
        print(f"\nwatchdog: {len(self.gaps)} beats, longest gap {1000 * self.longest():.1f} ms, "
              f"{sum(w for _, w in self.gaps):.3f} s waiting for a CPU, own gaps >= 50 ms: {len(self.ours())}")


def watchdog_holds(run, machine_wait, judge, tries: int = 3):
    """Run ``run()`` under the watchdog (``judge``: the ``realtime``/``wallclock`` fixture). Every run fails at
    once on a gap that was the window's own (50 ms beyond this process's measured CPU waits); on a run where
    the machine kept time no gap is 50 ms while this process was running (``gui_gaps_kept``; gaps it spent
    waiting for a CPU are reported as not judged). The last run's result."""

    def watched():
        with Watchdog(machine_wait) as dog:
            result = run()
        dog.report()
        return dog, result

    def own_gaps(watched_run, _lost) -> str | None:
        dog = watched_run[0]
        return f"the GUI thread was blocked for {1000 * max(dog.ours()):.1f} ms" if dog.ours() else None

    def kept_up(watched_run) -> str | None:
        return gui_gaps_kept(judge.nodeid, watched_run[0].gaps)

    return judge.judge(watched, own_gaps, kept_up, tries)[1]


@pytest.mark.realtime
def test_a_loop_dragged_on_the_time_bar_wraps_with_every_note_ended_and_the_gui_keeps_up(
        make_window, receiver, gui, qtbot, machine_wait, jack_server, request, realtime):
    window = make_window(gui.grammars / TRIO, receiver)
    panel, bar = window.conductor, window.conductor.time_bar
    window.bridge.set_tempo(240)  # a beat is 0.25 s
    drag(qtbot, bar, bar.x_at(4.3), bar.x_at(5.7))  # snapped to whole beats: 4 to 6
    assert bar.loop == (4.0, 6.0) and panel.loop_button.isChecked() and window.bridge.loop_beats == (4.0, 6.0)
    assert panel.loop_start_edit.text() == panel.fmt.format(4.0) and panel.loop_end_edit.text() == panel.fmt.format(6.0)
    wraps: list[float] = []
    window.bridge.looped.connect(wraps.append)
    one_pass = [(n.channel - 1, n.pitch) for n in gui.expected_notes(window, 4, 6)]
    positions: list[float] = []
    shown: list[float] = []  # the playhead positions shown between the first wrap and Stop
    window.bridge.positionChanged.connect(lambda beats, _s: positions.append(beats))

    def run() -> int:
        """Six wraps of the loop; the JACK cycles missed meanwhile (a missed cycle loses its MIDI)."""
        receiver.clear()
        wraps.clear()
        before = jack_server.xruns()
        window.bridge.locate(4.0)
        window.bridge.play()
        qtbot.waitUntil(lambda: len(wraps) >= 1, timeout=20_000)
        positions.clear()
        qtbot.waitUntil(lambda: len(wraps) >= 6, timeout=20_000)
        qtbot.wait(150)
        shown[:] = positions
        window.bridge.stop()
        qtbot.waitUntil(lambda: window.bridge.state == "stopped", timeout=5_000)
        qtbot.wait(300)
        return jack_server.xruns() - before

    judged: list[bool] = []  # whether a run's notes could be judged (JACK missed no cycle)

    def checked_run() -> int:
        missed = run()
        assert shown and all(4.0 <= b <= 6.0 for b in shown), [b for b in shown if not 4 <= b <= 6]
        if not missed:
            ons = [(m.channel, m.note) for m in receiver.note_ons() if m.channel != CLICK_CHANNEL - 1]
            assert ons[:6 * len(one_pass)] == one_pass * 6  # the same notes on every pass
            assert balanced(receiver)  # every note-on has its note-off
        judged.append(not missed)
        return missed

    settling = gui.wait_idle()  # the piece's layout and first paints are the load's, not the loop's
    print(f"\nthe window settled after loading in {1000 * settling:.0f} ms of GUI-thread CPU")
    watchdog_holds(checked_run, machine_wait, realtime)
    if not any(judged):
        receiver_judged(request.node.nodeid, 1, "the notes received on every pass and their note-offs")


def test_screenshots_of_the_transport_with_a_loop_set(make_window, gui, qtbot, tmp_path):
    window = make_window(gui.grammars / TRIO)
    window.resize(1500, 900)
    panel, bar = window.conductor, window.conductor.time_bar
    qtbot.wait(200)
    drag(qtbot, bar, bar.x_at(8.2), bar.x_at(15.6))
    assert bar.loop == (8.0, 16.0)
    panel.count_in_box.setValue(2)
    qtbot.mouseClick(panel.metronome_button, Qt.MouseButton.LeftButton)
    window.bridge.locate(10.0)
    qtbot.waitUntil(lambda: abs(bar.position_beats - 10.0) < 1e-6, timeout=3_000)
    shots = Path(os.environ.get("LSYS_SHOTS", tmp_path))
    panel.grab().save(str(shots / "transport-loop.png"))
    qtbot.mouseClick(panel.loop_button, Qt.MouseButton.LeftButton)  # looping off: the range stays, greyed
    qtbot.wait(50)
    panel.grab().save(str(shots / "transport-loop-off.png"))
    window.grab().save(str(shots / "window-loop.png"))
    qtbot.mouseClick(panel.loop_button, Qt.MouseButton.LeftButton)  # on again, and play: it wraps
    wraps: list[float] = []
    window.bridge.looped.connect(wraps.append)
    window.bridge.play()
    qtbot.waitUntil(lambda: len(wraps) >= 1, timeout=30_000)
    qtbot.wait(700)
    panel.grab().save(str(shots / "transport-looping.png"))
    window.bridge.stop()
    qtbot.waitUntil(lambda: window.bridge.state == "stopped", timeout=5_000)
    assert (shots / "transport-loop.png").stat().st_size > 0


def test_the_loop_typed_in_the_fields_and_the_loop_button(make_window, gui, qtbot):
    window = make_window(gui.grammars / TRIO)
    panel = window.conductor
    panel.loop_start_edit.setText(panel.fmt.format(8.0))
    panel.loop_end_edit.setText(panel.fmt.format(16.0))
    panel.loop_end_edit.editingFinished.emit()
    assert panel.time_bar.loop == (8.0, 16.0) and window.bridge.looping
    bar = panel.time_bar
    drag(qtbot, bar, bar.x_at(16.0), bar.x_at(19.8))  # from the end's bracket: the end moves, snapped
    assert bar.loop == (8.0, 20.0) and window.bridge.loop_beats == (8.0, 20.0)
    drag(qtbot, bar, bar.x_at(8.0), bar.x_at(25.0))  # the start cannot pass the end
    assert bar.loop == (19.0, 20.0)
    drag(qtbot, bar, bar.x_at(19.0), bar.x_at(8.0))
    assert bar.loop == (8.0, 20.0)
    panel.loop_end_edit.setText(panel.fmt.format(16.0))
    panel.loop_end_edit.editingFinished.emit()
    assert bar.loop == (8.0, 16.0)
    qtbot.mouseClick(panel.loop_button, Qt.MouseButton.LeftButton)  # off: the range stays, greyed
    assert not window.bridge.looping and panel.time_bar.loop == (8.0, 16.0) and not panel.time_bar.loop_on
    window.bridge.conductor.sync()
    assert window.bridge.conductor._loop is None
    window.actions_["loop"].trigger()  # Transport > Loop (Ctrl+L) is the same button
    window.bridge.conductor.sync()
    assert window.bridge.conductor._loop == (8, 16) and panel.loop_button.isChecked()
    panel.loop_end_edit.setText(panel.fmt.format(6.0))  # before its start: refused, said
    panel.loop_end_edit.editingFinished.emit()
    assert panel.time_bar.loop == (8.0, 16.0)
    assert any("loop must end after it starts" in text for _s, _t, text in window.messages.rows())


@pytest.mark.realtime
def test_the_metronome_counts_in_a_bar_and_clicks_every_beat_into_the_receiver(make_window, receiver, gui, qtbot,
                                                                                jack_server, request):
    window = make_window(gui.grammars / TRIO, receiver)
    panel = window.conductor
    window.bridge.set_tempo(240)
    panel.count_in_box.setValue(1)
    qtbot.mouseClick(panel.metronome_button, Qt.MouseButton.LeftButton)
    assert window.bridge.metronome[:2] == (True, 1)
    stamps = []
    receiver.clear()
    before = jack_server.xruns()
    window.bridge.set_range(0.0, 4.0)
    window.bridge.locate(0.0)
    window.bridge.play()
    qtbot.waitUntil(lambda: window.bridge.state == "playing", timeout=5_000)
    qtbot.waitUntil(lambda: panel.status_label.text() == "COUNT-IN", timeout=1_000)
    qtbot.waitUntil(lambda: panel.status_label.text() == "PLAYING", timeout=3_000)  # a bar (1 s), then the music
    qtbot.waitUntil(lambda: window.bridge.state == "stopped", timeout=20_000)
    qtbot.wait(300)
    with receiver.lock:
        stamps = [(t, m) for t, m in receiver.received]
    clicks = [(t, m.note) for t, m in stamps if m.type == "note_on" and m.velocity and m.channel == CLICK_CHANNEL - 1]
    if not receiver_judged(request.node.nodeid, jack_server.xruns() - before, "the clicks and notes received"):
        return
    assert [p for _, p in clicks] == [ACCENT_PITCH, BEAT_PITCH, BEAT_PITCH, BEAT_PITCH] * 2  # count-in, one bar
    first_note = next(t for t, m in stamps if m.type == "note_on" and m.velocity and m.channel != CLICK_CHANNEL - 1)
    beat_ns = 0.25e9
    # on the beats: within 15 ms (a GUI test on a shared machine; tests/playback judges it to a JACK period)
    assert max(abs(t - clicks[0][0] - k * beat_ns) for k, (t, _) in enumerate(clicks)) < 15e6
    assert abs(first_note - clicks[0][0] - 4 * beat_ns) < 15e6  # the music after one bar of count-in
    assert balanced(receiver)


def test_play_chasing_timecode_with_nothing_arriving_says_waiting_for_timecode(make_window, gui, qtbot, tmp_path):
    window = make_window(gui.grammars / TRIO)
    panel = window.conductor
    panel.sync_box.setCurrentIndex(panel.sync_box.findData("mtc"))
    window.bridge.play()
    qtbot.waitUntil(lambda: window.bridge.state == "waiting", timeout=5_000)
    assert panel.status_label.text() == "WAITING FOR TIMECODE"
    qtbot.wait(300)
    assert window.bridge.state == "waiting" and panel.status_label.text() == "WAITING FOR TIMECODE"  # it stays
    panel.grab().save(str(Path(os.environ.get("LSYS_SHOTS", tmp_path)) / "transport-waiting.png"))
    assert not panel.buttons["play"].isEnabled()  # the transport is on: it waits
    window.bridge.stop()
    qtbot.waitUntil(lambda: window.bridge.state == "stopped", timeout=5_000)
    assert panel.status_label.text() == "STOPPED"
    panel.sync_box.setCurrentIndex(panel.sync_box.findData("internal"))


def test_controller_lanes_fold_by_hand_and_empty_ones_stay_hidden(make_window, gui, qtbot):
    window = make_window(gui.grammars / TRIO)
    roll = window.pianoroll
    filled = list(roll.shown_lanes)
    assert filled, "the trio has controller changes"
    empty = [t for t in roll.lanes if t not in filled]
    assert all(not roll.lane_buttons[t].isVisible() for t in empty)  # nothing to show: no room, no button
    title = filled[0]
    before = roll.notes_plot.getViewBox().height()
    qtbot.mouseClick(roll.lane_buttons[title], Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: title not in roll.shown_lanes and not roll.lanes[title].isVisible(), timeout=2_000)
    assert roll.lane_buttons[title].isVisible() and roll.lane_buttons[title].text().startswith("▸")
    qtbot.waitUntil(lambda: roll.notes_plot.getViewBox().height() > before, timeout=2_000)  # the notes get the room
    qtbot.mouseClick(roll.lane_buttons[title], Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: title in roll.shown_lanes and roll.lanes[title].isVisible(), timeout=2_000)


@pytest.mark.realtime
def test_the_gui_thread_keeps_up_while_zooming_the_roll(make_window, gui, qtbot, machine_wait, wallclock):
    window = make_window(gui.example_piece())
    roll = window.pianoroll
    vb = roll.notes_plot.getViewBox()
    centre = roll.view.mapFromScene(vb.mapViewToScene(vb.viewRect().center()))

    spans: list[tuple[float, float]] = []

    def span() -> tuple[float, float]:
        (x0, x1), (y0, y1) = roll.visible_beats(), roll.visible_pitches()
        return x1 - x0, y1 - y0

    def run() -> None:
        roll.zoom_to_fit()
        qtbot.wait(50)
        spans.append(span())
        for k in range(24):  # in, then out: time only, pitch only (Shift), both (Ctrl)
            modifier = (Qt.KeyboardModifier.NoModifier, Qt.KeyboardModifier.ShiftModifier,
                        Qt.KeyboardModifier.ControlModifier)[k % 3]
            wheel(roll.view.viewport(), centre, 120 if k < 12 else -120, modifier)
            qtbot.wait(15)
            if k == 11:
                spans.append(span())

    # the window's first paints after opening (the whole roll at a new scale once) are not zooming: let them
    # happen first (measured on a loaded machine: the first fit after opening 110-360 ms, later ones 10-45 ms)
    qtbot.wait(300)
    roll.zoom_to_fit()
    qtbot.wait(300)
    watchdog_holds(run, machine_wait, wallclock)
    (beats0, pitches0), (beats1, pitches1) = spans[0], spans[1]
    assert beats1 < 0.8 * beats0 and pitches1 < 0.8 * pitches0  # the wheel zoomed in time and in pitch


def wheel(widget, pos, delta: int, modifier) -> None:
    from PySide6.QtGui import QWheelEvent
    from PySide6.QtWidgets import QApplication

    point = QPointF(pos)
    event = QWheelEvent(point, QPointF(widget.mapToGlobal(pos)), QPoint(0, 0), QPoint(0, delta),
                        Qt.MouseButton.NoButton, modifier, Qt.ScrollPhase.NoScrollPhase, False)
    QApplication.sendEvent(widget, event)
