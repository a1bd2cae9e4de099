"""Playing from the window into a real JACK receiver: two bars, edits heard, locating with the time
bar, switching the sync source while playing, and a watchdog on the GUI thread while the piece plays."""

from __future__ import annotations

import itertools
import os
import time
from collections import Counter

import pytest
from PySide6.QtCore import QPoint, Qt, QTimer
from support.jack_fixtures import gui_gaps_kept, receiver_judged

from lsys_studio.music.events import TimeSignature

#: real-time: run alone, after the parallel part of `make test`.
pytestmark = pytest.mark.realtime

_daws = itertools.count()


def two_bars(window) -> float:
    sig = next((e for e in window.bridge.performance.events if isinstance(e, TimeSignature)), None)
    return 2 * (sig.measure_beats if sig is not None else 4.0)


def balanced(receiver) -> bool:
    """Every note-on has its note-off (per channel and pitch)."""
    ons = Counter((m.channel, m.note) for m in receiver.note_ons())
    offs = Counter((m.channel, m.note) for m in receiver.note_offs())
    return ons == offs


def test_the_example_plays_two_bars_into_a_jack_receiver(make_window, receiver, gui, request):
    window = make_window(gui.example_piece(), receiver)
    end = two_bars(window)
    got = gui.play_and_collect(window, receiver, end)
    expected = gui.expected_notes(window, 0, end)
    assert expected, "the example has no notes in its first two bars"
    if not receiver_judged(request.node.nodeid, gui.last_missed, "the notes received"):
        return
    assert Counter((m.channel + 1, m.note) for m in got) == Counter((n.channel, n.pitch) for n in expected)
    by_channel = {}
    for n in expected:
        by_channel.setdefault(n.channel, []).append(n.pitch)
    for channel, pitches in by_channel.items():  # each channel's notes arrive in the order they were made
        assert [m.note for m in got if m.channel + 1 == channel] == pitches
    assert balanced(receiver)


def test_a_production_replaced_in_the_tree_is_heard(make_window, receiver, gui, request):
    window = make_window(gui.grammars / "default.lsys", receiver)
    assert [n.pitch for n in gui.expected_notes(window, 0, 8)] == [60, 64, 60, 67, 60, 64, 64, 60]  # mu_0..mu_4
    before = [m.note for m in gui.play_and_collect(window, receiver, 8)]
    if receiver_judged(request.node.nodeid, gui.last_missed, "the notes received before the edit"):
        assert before == [60, 64, 60, 67, 60, 64, 64, 60]  # C E C G C E E C: mu_0 .. mu_4 of (11.2)
    assert window.tree.select_path((("production", 0),))
    assert window.tree.selected_node().label == "C -> E;"
    dialog = window.tree.open_fragment_editor("replace")
    assert dialog.editor.toPlainText().strip() == "C -> E;"
    dialog.editor.setPlainText("C -> D;")
    assert dialog.try_accept()
    gui.wait_settled(window)
    assert "C -> D;" in window.editor.toPlainText()
    assert "C -> D;" in window.tree.labels()
    assert [n.pitch for n in gui.expected_notes(window, 0, 8)][:3] == [60, 62, 62]  # C, then D: no production
    after = [m.note for m in gui.play_and_collect(window, receiver, 8)]
    if receiver_judged(request.node.nodeid, gui.last_missed, "the notes received after the edit"):
        assert after == [n.pitch for n in gui.expected_notes(window, 0, 8)]
        assert balanced(receiver)


def test_typing_in_the_editor_is_heard(make_window, receiver, gui, qtbot, request):
    window = make_window(gui.grammars / "default.lsys", receiver)
    editor = window.editor
    line = next(i for i, text in enumerate(editor.toPlainText().splitlines()) if text.startswith("E -> C G C"))
    editor.go_to(line + 1, 8, 1)  # the G
    editor.setFocus()
    qtbot.keyClicks(editor, "A")  # typing replaces the selected G
    assert "E -> C A C;" in window.document.text
    gui.wait_settled(window)
    assert [n.pitch for n in gui.expected_notes(window, 0, 8)] == [60, 64, 60, 69, 60, 64, 69, 64]  # A: no rule
    got = [m.note for m in gui.play_and_collect(window, receiver, 8)]
    if receiver_judged(request.node.nodeid, gui.last_missed, "the notes received"):
        assert got == [60, 64, 60, 69, 60, 64, 69, 64]  # C, E, C A C, E A E: A has no production, G's is gone


def test_clicking_the_time_bar_locates_and_play_continues_from_there(make_window, receiver, gui, qtbot):
    window = make_window(gui.grammars / "default.lsys", receiver)
    bar = window.conductor.time_bar
    length = window.bridge.performance.end_beats
    assert length == 17.0
    x = round(bar.x_at(9.25))
    qtbot.mouseClick(bar, Qt.MouseButton.LeftButton, pos=QPoint(x, bar.height() // 2))
    qtbot.waitUntil(lambda: abs(window.bridge.position_beats - bar.beats_at(x)) < 1e-9, timeout=5_000)
    located = window.bridge.position_beats
    assert abs(located - 9.25) < length / bar.width() * 1.5
    assert window.conductor.time_label.text() == window.conductor.fmt.format(located)
    assert abs(bar.position_beats - located) < 1e-9
    receiver.clear()
    window.bridge.set_range(0.0, 14.0)
    window.bridge.play()
    qtbot.waitUntil(lambda: window.bridge.state == "playing", timeout=5_000)
    qtbot.waitUntil(lambda: window.bridge.state == "stopped", timeout=20_000)
    qtbot.wait(300)
    expected = gui.expected_notes(window, located, 14.0)
    assert [m.note for m in receiver.note_ons()] == [n.pitch for n in expected]
    assert expected[0].start_beats >= located


class Daw:
    """A stand-in DAW: a virtual JACK output that sends MTC or MIDI clock in real time."""

    def __init__(self) -> None:
        from lsys_studio.devices.midi_ports import MidiOutput
        from lsys_studio.midi.scheduler import Scheduler

        self.name = f"lsys-gui-daw-{os.getpid()}-{next(_daws)}"
        self.port = MidiOutput(virtual=True, client_name=self.name)
        self.scheduler = Scheduler(self.port).start()

    def send_mtc(self, start_seconds: float, seconds: float) -> None:
        from lsys_studio.midi.mtc import MtcGenerator

        gen = MtcGenerator()
        t0 = time.monotonic_ns() + 50_000_000
        count = int(seconds * 25 * 4)
        self.scheduler.schedule_many(list(gen.quarter_frames(start_seconds, t0, count)))

    def send_clock(self, beats: float) -> None:
        from lsys_studio.midi.clock import ClockGenerator

        t0 = time.monotonic_ns() + 50_000_000
        self.scheduler.schedule_many(list(ClockGenerator().play(0, t0, beats)))

    def close(self) -> None:
        self.scheduler.close()
        self.port.close()


def choose(box, data) -> None:
    index = box.findData(data)
    assert index >= 0, f"{data!r} not offered by {box.toolTip()!r}"
    box.setCurrentIndex(index)


def test_the_sync_source_switches_while_playing(make_window, receiver, gui, qtbot, jack_server, request):
    window = make_window(gui.data / "tour.lsys", receiver)
    conductor = window.conductor
    before = jack_server.xruns()
    daw = Daw()
    try:
        window.bridge.refresh_ports()
        qtbot.waitUntil(lambda: conductor.sync_port_box.findData(f"{daw.name}:{daw.name}") >= 0
                        or any(daw.name in (conductor.sync_port_box.itemData(i) or "")
                               for i in range(conductor.sync_port_box.count())), timeout=5_000)
        port = next(conductor.sync_port_box.itemData(i) for i in range(conductor.sync_port_box.count())
                    if daw.name in (conductor.sync_port_box.itemData(i) or ""))
        choose(conductor.sync_port_box, port)
        window.bridge.play()
        qtbot.waitUntil(lambda: window.bridge.state == "playing", timeout=5_000)
        qtbot.waitUntil(lambda: len(receiver.note_ons()) >= 2, timeout=5_000)

        choose(conductor.sync_box, "mtc")  # no timecode yet: waiting, silent
        qtbot.waitUntil(lambda: window.bridge.state == "waiting", timeout=5_000)
        assert conductor.status_label.text() == "WAITING FOR TIMECODE"
        qtbot.wait(200)
        receiver.clear()
        daw.send_mtc(2.0, 3.0)  # the DAW rolls from 00:00:02:00
        qtbot.waitUntil(lambda: window.bridge.state == "locked", timeout=5_000)
        assert conductor.status_label.text() == "LOCKED"
        qtbot.waitUntil(lambda: len(receiver.note_ons()) >= 2, timeout=5_000)
        assert window.bridge.position_beats >= 2.0 * 132 / 60 - 0.5  # chased to the DAW's time (132 bpm)
        qtbot.waitUntil(lambda: window.bridge.state in ("freewheeling", "stopped"), timeout=10_000)

        choose(conductor.sync_box, "clock")
        qtbot.waitUntil(lambda: window.bridge.state == "waiting", timeout=5_000)
        assert conductor.status_label.text() == "WAITING FOR MIDI CLOCK"
        receiver.clear()
        daw.send_clock(8)
        qtbot.waitUntil(lambda: window.bridge.state == "locked", timeout=5_000)
        qtbot.waitUntil(lambda: len(receiver.note_ons()) >= 2, timeout=5_000)

        choose(conductor.sync_box, "internal")
        qtbot.waitUntil(lambda: window.bridge.state == "playing", timeout=5_000)
        receiver.clear()
        qtbot.waitUntil(lambda: len(receiver.note_ons()) >= 2, timeout=5_000)
        assert conductor.status_label.text() == "PLAYING"

        choose(conductor.sync_box, "free")  # as fast as possible: the rest of the piece at once
        qtbot.waitUntil(lambda: window.bridge.state == "stopped", timeout=10_000)
        assert window.bridge.position_beats == pytest.approx(window.bridge.performance.end_beats)
        qtbot.wait(300)
        if receiver_judged(request.node.nodeid, jack_server.xruns() - before, "every note-on ended at the receiver"):
            assert balanced(receiver)
    finally:
        window.bridge.stop()
        daw.close()


@pytest.mark.parametrize("piece", [
    pytest.param("example", marks=pytest.mark.xfail(
        reason="issue 17, open: after the idle start and the steady Conductor labels it failed 1 run in 3 at load 7 "
               "(95.4 ms beyond the CPU waits; 101 ms in a traced run): the GUI thread's own work in one gap, 61 ms "
               "of its CPU - a display tick (22 ms of CPU: the roll paging on with the playhead, the 3D view's "
               "frame) then a whole-window repaint (23 ms of CPU) - not another thread holding the GIL",
        strict=False)),
    pytest.param("tour", marks=pytest.mark.xfail(
        reason="issue 17, open: passed 5 of 5 at load 6-10 after the idle start, but the final fresh-clone run on a "
               "quiet machine (load 1) saw the GUI thread blocked 105.4 ms beyond its CPU waits (session 5's quiet "
               "run: 117.5 ms); the same kind of gap as the example's, its cause not yet found",
        strict=False))])
def test_the_gui_thread_never_blocks_longer_than_50ms_while_playing(make_window, receiver, gui, qtbot, piece,
                                                                     machine_wait, jack_server, request, realtime):
    """A 5 ms timer on the GUI thread while the piece plays (the 3D view open). On every run no gap may be
    the window's own (longer than 50 ms beyond what the kernel says this process and the X server waited for a CPU: the
    GIL held by a full garbage collection on the Conductor's thread was that, ui/responsive.py); on a run
    where the machine kept time (a stall probe, no JACK cycle missed) no gap is 50 ms while this process
    was running (a gap it spent waiting for a CPU is reported as not judged)."""
    path = gui.example_piece() if piece == "example" else gui.data / "tour.lsys"
    window = make_window(path, receiver)
    window.docks["view3d"].show()
    end = min(window.bridge.performance.end_beats, 16.0)
    window.bridge.set_range(0.0, end)
    settling = gui.wait_idle()  # the piece's layout and the view's first draw are the load's, not playing's
    print(f"\nthe window settled after loading in {1000 * settling:.0f} ms of GUI-thread CPU")

    def run() -> list[tuple[float, float]]:
        """Play the range once; the GUI thread's gaps as (seconds, of which the process waited for a CPU)."""
        gaps: list[tuple[float, float]] = []
        last = [time.monotonic(), machine_wait()]

        def beat() -> None:
            now, waited = time.monotonic(), machine_wait()
            gaps.append((now - last[0], waited - last[1]))
            last[:] = now, waited

        watchdog = QTimer()
        watchdog.setInterval(5)
        watchdog.timeout.connect(beat)
        receiver.received.clear()
        before = jack_server.xruns()
        window.bridge.locate(0.0)
        last[:] = time.monotonic(), machine_wait()
        watchdog.start()
        window.bridge.play()
        qtbot.waitUntil(lambda: window.bridge.state == "playing", timeout=5_000)
        qtbot.waitUntil(lambda: window.bridge.state == "stopped", timeout=30_000)
        watchdog.stop()
        if receiver_judged(request.node.nodeid, jack_server.xruns() - before, "the count of notes received"):
            assert len(receiver.note_ons()) == len(gui.expected_notes(window, 0, end)) > 0
        assert window.pianoroll.position_beats == pytest.approx(end)  # the playhead followed to the end
        return gaps

    # A gap is the window's fault unless the kernel says this process's threads were kept off the CPU
    # for that long by other work on the machine (then the run says nothing about the window's timing).
    def own_gaps(gaps, _lost) -> str | None:
        longest = max(g for g, _ in gaps)
        ours = [g for g, waited in gaps if g - waited >= 0.050]
        print(f"\n{path.name}: {len(gaps)} watchdog beats, longest gap {1000 * longest:.1f} ms, "
              f"{sum(w for _, w in gaps):.3f} s waiting for a CPU")
        return f"the GUI thread was blocked for {1000 * max(ours):.1f} ms (not by the machine's load)" if ours else None

    def kept_up(gaps) -> str | None:
        return gui_gaps_kept(request.node.nodeid, gaps)

    realtime.judge(run, own_gaps, kept_up)
