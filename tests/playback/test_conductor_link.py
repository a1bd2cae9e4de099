"""Ableton Link: a second Link peer in another process (tests/support/link_peer.py, the same binding) plays, then
changes tempo; LSys Studio (a Conductor with --sync link, through the frame-accurate JACK output) follows within
one beat and keeps beat phase within 2 ms, measured at a JACK receiver process against the peer's own timeline.

Link discovers peers by UDP multicast (group 224.76.78.75, port 20808) on every IPv4 interface it finds; two
processes on one machine meet over loopback alone (checked in a network namespace with only ``lo`` up).
"""

from __future__ import annotations

import bisect
import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lsys_studio.devices.jack_output import JackMidiOutput
from lsys_studio.devices.link_session import open_link
from lsys_studio.playback.conductor import Conductor

PEER = Path(__file__).resolve().parents[1] / "support" / "link_peer.py"
PLAN = {"bpm": 120, "play_s": 3.0, "then_bpm": 150, "after_s": 3.0}
PIECE = "set bpm = 120; set steps = 60;\naxiom: C D E;\nC -> D; D -> E; E -> C;\n"  # 180 quarter notes


def link_beat(timeline, t_ns):
    """The peer's Link beat at monotonic ``t_ns``, interpolated between its 5 ms samples (linear at one tempo)."""
    times = [t for t, _b, _bpm in timeline]
    i = min(max(bisect.bisect(times, t_ns), 1), len(times) - 1)
    (t0, b0, _), (t1, b1, bpm1) = timeline[i - 1], timeline[i]
    return b0 + (b1 - b0) * (t_ns - t0) / (t1 - t0), bpm1


@pytest.mark.realtime
def test_follows_a_link_peer_tempo_change_in_phase(live, jack_peers, realtime):
    def run():
        session = open_link(120)
        peer = subprocess.Popen([sys.executable, str(PEER), json.dumps(PLAN)], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, text=True)
        try:
            assert peer.stdout.readline().strip() == "ready"
            with jack_peers.peer("receive", "link-rx") as rx:
                out = JackMidiOutput("link-rx:in")
                c = Conductor(live.development(PIECE), output=out, link=session)
                c.set_sync("link")
                c.play()
                deadline = time.monotonic() + 15
                while session.numPeers() < 1 and time.monotonic() < deadline:
                    time.sleep(0.01)
                peers = session.numPeers()
                peer.stdin.write("go\n")
                peer.stdin.flush()
                report = json.loads(peer.stdout.readline())
                c.close()
                out.close()
                got = live.received(jack_peers.finish(rx))
        finally:
            peer.kill()
            peer.wait(5)
            session.enabled = False
        return peers, report, got

    def content(result, missed):
        peers, report, got = result
        if peers < 1 or report["peers"] < 1:
            return f"the two Link peers never met (LSys Studio saw {peers}, the peer {report['peers']})"
        ons = [m.note for _t, m in live.note_ons(got)]
        if len(ons) < 10:
            return f"only {len(ons)} notes arrived while the session played"
        errors, followed = phase(result)
        print(f"\nLink phase at the receiver ({missed} JACK cycles missed): {len(errors)} notes, worst "
              f"{max(map(abs, errors), default=0):.3f} ms, {len(followed)} after the tempo change "
              f"(worst {max(map(abs, followed), default=0):.3f} ms)")
        return None

    def phase(result):
        """Phase errors (ms) of the notes outside the beat after the change, and of those after it."""
        _peers, report, got = result
        timeline = report["timeline"]
        change = next(t for t, _b, bpm in timeline if bpm != PLAN["bpm"])
        change_beat, _ = link_beat(timeline, change)
        errors, followed = [], []
        for t, _m in live.note_ons(got):
            if t > timeline[-1][0]:
                break
            beat, bpm = link_beat(timeline, t)
            error_ms = (beat - round(beat)) * 60_000 / bpm
            if beat > change_beat + 1 or beat < change_beat:  # one beat allowed to follow the change
                errors.append(error_ms)
            if beat > change_beat + 1:
                followed.append(error_ms)
        return errors, followed

    def timing(result):
        errors, followed = phase(result)
        if not followed:
            return "no note more than a beat after the tempo change"
        worst = max(abs(e) for e in errors)
        print(f"\nLink phase at the receiver: {len(errors)} notes, worst {worst:.3f} ms "
              f"({len(followed)} after the tempo change)")
        if worst > 2.0:
            return f"beat phase off by up to {worst:.2f} ms (> 2 ms)"
        return None

    realtime.judge(run, content, timing)


@pytest.mark.realtime
def test_leads_a_link_peer_tempo_start_and_stop(live):
    """On the internal clock with a Link session, the Conductor leads: a peer in another process hears the piece's
    tempo, its tempo change (bpm(...) in the piece) and its start and stop."""
    piece = "set steps = 1;\naxiom: C D E F bpm(150) G A B C;\n"  # four beats at 120, four at 150
    session = open_link(100)
    peer = subprocess.Popen([sys.executable, str(PEER), json.dumps({"listen_s": 15.0})], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    try:
        assert peer.stdout.readline().strip() == "ready"
        deadline = time.monotonic() + 15
        while session.numPeers() < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert session.numPeers() >= 1, "the two Link peers never met"
        peer.stdin.write("go\n")
        peer.stdin.flush()
        time.sleep(0.5)
        c = Conductor(live.development(piece), link=session)
        c.play()
        assert c.wait(20)
        report = json.loads(peer.stdout.readline())
        c.close()
    finally:
        peer.kill()
        peer.wait(5)
        session.enabled = False
    heard = report["listen"]
    playing = [bpm for _t, bpm, on in heard if on]
    assert playing, "the peer never heard the session play"
    assert abs(playing[0] - 120) < 0.01 and abs(playing[-1] - 150) < 0.01  # the piece's tempo, then its change
    assert heard[0][2] is False and heard[-1][2] is False  # started by LSys Studio, and stopped at its end
