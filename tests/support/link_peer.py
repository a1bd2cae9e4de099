"""A second Ableton Link peer in a process of its own (the same binding as LSys Studio's, LinkPython-extern).

    python link_peer.py PLAN_JSON   # joins the session, prints "ready" once it sees a peer; on "go" (stdin)
                                    # plays the plan; prints JSON: its timeline as [[monotonic ns, beat], ...]

PLAN: {"bpm": 120, "play_s": 2.0, "then_bpm": 150, "after_s": 3.0}: start playing at ``bpm`` (quantum 4), after
``play_s`` change the tempo to ``then_bpm``, keep it ``after_s`` more, stop. The timeline is sampled every 5 ms
from the peer's own session state (beat at each moment, on this machine's monotonic clock): the reference the
test judges LSys Studio's notes against.

PLAN {"listen_s": 4.0}: only listen (LSys Studio leads): on "go", sample the session's tempo and start/stop every
5 ms for at most that long (until it has played and stopped); prints JSON {"peers": N, "listen": [[monotonic ns, bpm, playing], ...]}.
"""

from __future__ import annotations

import json
import sys
import time

from link import Link

QUANTUM = 4.0


def offset_ns(link) -> int:
    before = time.monotonic_ns()
    micros = link.clock().micros()
    return (before + time.monotonic_ns()) // 2 - micros * 1000


def main(plan: dict) -> None:
    link = Link(float(plan.get("bpm", 120)))
    link.startStopSyncEnabled = True
    link.enabled = True
    print("ready", flush=True)
    deadline = time.monotonic() + 20
    while link.numPeers() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    if sys.stdin.readline().strip() != "go":
        return
    if "listen_s" in plan:
        heard = []
        t0 = time.monotonic()
        while time.monotonic() - t0 < plan["listen_s"]:
            state = link.captureAppSessionState()
            heard.append([time.monotonic_ns(), state.tempo(), state.isPlaying()])
            if len(heard) > 20 and not heard[-1][2] and any(on for _t, _b, on in heard):
                break  # it played and stopped
            time.sleep(0.005)
        print(json.dumps({"peers": link.numPeers(), "listen": heard}), flush=True)
        link.enabled = False
        return
    state = link.captureAppSessionState()
    now_us = link.clock().micros()
    state.setTempo(float(plan["bpm"]), now_us)
    state.setIsPlayingAndRequestBeatAtTime(True, now_us, 0.0, QUANTUM)
    link.commitAppSessionState(state)
    samples, changed = [], False
    t0 = time.monotonic()
    while time.monotonic() - t0 < plan["play_s"] + plan["after_s"]:
        if not changed and time.monotonic() - t0 >= plan["play_s"]:
            state = link.captureAppSessionState()
            state.setTempo(float(plan["then_bpm"]), link.clock().micros())
            link.commitAppSessionState(state)
            changed = True
        state = link.captureAppSessionState()
        t_ns = time.monotonic_ns()
        micros = (t_ns - offset_ns(link)) / 1000
        samples.append([t_ns, state.beatAtTime(int(micros), QUANTUM), state.tempo()])
        time.sleep(0.005)
    state = link.captureAppSessionState()
    state.setIsPlaying(False, link.clock().micros())
    link.commitAppSessionState(state)
    time.sleep(0.2)
    print(json.dumps({"peers": link.numPeers(), "timeline": samples}), flush=True)
    link.enabled = False


if __name__ == "__main__":
    main(json.loads(sys.argv[1]))
