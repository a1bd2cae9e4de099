"""The studio follows an Ableton Link peer in another process (tests/support/link_peer.py): Sync "Ableton Link",
play, and the notes reach a JACK receiver on the peer's beats, at its tempo after it changes."""

from __future__ import annotations

import bisect
import json
import subprocess
import sys
from pathlib import Path

import pytest

PEER = Path(__file__).resolve().parents[1] / "support" / "link_peer.py"
PLAN = {"bpm": 100, "play_s": 2.5, "then_bpm": 140, "after_s": 2.5}


def link_beat(timeline, t_ns):
    times = [t for t, _b, _bpm in timeline]
    i = min(max(bisect.bisect(times, t_ns), 1), len(times) - 1)
    (t0, b0, _), (t1, b1, bpm1) = timeline[i - 1], timeline[i]
    return b0 + (b1 - b0) * (t_ns - t0) / (t1 - t0), bpm1


@pytest.mark.realtime
def test_the_studio_follows_a_link_peer(make_window, receiver, gui, qtbot, realtime):
    window = make_window(gui.grammars / "default.lsys", receiver)  # quarter notes (and longer) on the beats
    conductor = window.conductor
    index = conductor.sync_box.findData("link")
    assert conductor.sync_box.itemText(index) == "Ableton Link"

    def run():
        receiver.clear()
        conductor.sync_box.setCurrentIndex(index)
        qtbot.waitUntil(lambda: window.bridge.link is not None and window.bridge.link.enabled, timeout=10_000)
        window.bridge.locate(0.0)
        window.bridge.play()
        peer = subprocess.Popen([sys.executable, str(PEER), json.dumps(PLAN)], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, text=True)
        try:
            assert peer.stdout.readline().strip() == "ready"
            qtbot.waitUntil(lambda: window.bridge.link.numPeers() >= 1, timeout=15_000)
            assert window.bridge.state == "waiting"  # waits for the session to play (WAITING FOR LINK)
            peer.stdin.write("go\n")
            peer.stdin.flush()
            qtbot.waitUntil(lambda: window.bridge.state == "locked", timeout=10_000)
            report = None
            qtbot.waitUntil(lambda: peer.poll() is not None or bool(receiver.note_ons()), timeout=10_000)
            report = json.loads(peer.stdout.readline())
            qtbot.waitUntil(lambda: window.bridge.state == "stopped", timeout=10_000)  # the session stopped
            qtbot.wait(300)
        finally:
            peer.kill()
            peer.wait(5)
            window.bridge.stop()
        with receiver.lock:
            got = list(receiver.received)
        return report, got

    def content(result, missed):
        report, got = result
        ons = [m for _t, m in got if m.type == "note_on" and m.velocity]
        if len(ons) < 4:
            return f"only {len(ons)} notes while the Link session played"
        errors = phase(result)
        print(f"\nstudio on Link ({missed} JACK cycles missed): {len(errors)} notes, phase worst "
              f"{max(map(abs, errors), default=0):.3f} ms")
        return None

    def phase(result):
        report, got = result
        timeline = report["timeline"]
        change = next(t for t, _b, bpm in timeline if bpm != PLAN["bpm"])
        change_beat, _ = link_beat(timeline, change)
        errors = []
        for t, m in got:
            if m.type == "note_on" and m.velocity and t <= timeline[-1][0]:
                beat, bpm = link_beat(timeline, t)
                if not change_beat <= beat <= change_beat + 1:  # one beat allowed to follow the change
                    errors.append((beat - round(beat)) * 60_000 / bpm)
        return errors

    def timing(result):
        errors = phase(result)
        worst = max(map(abs, errors))
        print(f"\nstudio on Link: {len(errors)} notes, phase worst {worst:.3f} ms")
        return None if worst <= 2.0 else f"beat phase off by up to {worst:.2f} ms"

    realtime.judge(run, content, timing, tries=2)
    conductor.sync_box.setCurrentIndex(conductor.sync_box.findData("internal"))
    qtbot.waitUntil(lambda: not window.bridge.link.enabled, timeout=5_000)
