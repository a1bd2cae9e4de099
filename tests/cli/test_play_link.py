"""``lsys-studio play --sync link``: waits for the Ableton Link session, then plays on its beats into a JACK port;
``--link`` leads the session and refuses a sync source of another kind."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support.jack_fixtures import receiver_judged

PEER = Path(__file__).resolve().parents[1] / "support" / "link_peer.py"


def lsys_studio(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "lsys_studio.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ))


def test_link_leads_only_on_the_internal_clock(tmp_path):
    piece = tmp_path / "one.lsys"
    piece.write_text("axiom: C;\n")
    out, err = lsys_studio("play", str(piece), "--link", "--sync", "mtc").communicate(timeout=60)
    assert "--link leads the Link session on the internal clock: it cannot be used with --sync mtc" in err
    assert "Traceback" not in err


@pytest.mark.realtime
def test_play_follows_a_link_peer(live, jack_server, jack_peers, tmp_path, request):
    before = jack_server.xruns()
    piece = tmp_path / "walk.lsys"
    piece.write_text("set steps = 0;\naxiom: C D E F G A B C C D E F G A B C;\n")  # quarter notes at 120 bpm
    peer = subprocess.Popen([sys.executable, str(PEER), json.dumps({"bpm": 120, "play_s": 2.0, "then_bpm": 150,
                                                                    "after_s": 2.0})],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert peer.stdout.readline().strip() == "ready"
        with jack_peers.peer("receive", "cli-link") as rx:
            proc = lsys_studio("play", str(piece), "--port", "cli-link:in", "--sync", "link")
            waited = ""
            deadline = time.monotonic() + 30
            while "waiting for the Ableton Link session" not in waited and time.monotonic() < deadline:
                line = proc.stderr.readline()
                if not line:
                    break
                waited += line
            assert "waiting for the Ableton Link session" in waited, waited
            time.sleep(1.5)  # the two peers meet
            peer.stdin.write("go\n")
            peer.stdin.flush()
            report = json.loads(peer.stdout.readline())
            time.sleep(0.3)
            proc.send_signal(signal.SIGTERM)
            _out, err = proc.communicate(timeout=30)
            got = live.received(jack_peers.finish(rx))
    finally:
        peer.kill()
        peer.wait(5)
    assert report["peers"] >= 1, "the two Link peers never met"
    assert "Traceback" not in err
    ons = [m.note for _t, m in live.note_ons(got)]
    assert len(ons) >= 4
    if receiver_judged(request.node.nodeid, jack_server.xruns() - before, "the notes received in order"):
        assert ons == ([60, 62, 64, 65, 67, 69, 71, 60] * 2)[:len(ons)]  # every C of the axiom is C4
        assert live.sounding(m for _t, m in got) == 0  # stopped with the session: nothing left sounding
