"""Separate JACK processes the real-port tests talk to: a MIDI receiver and a "DAW" that sends MTC.

Both use the JACK-Client package: events are placed and stamped by their frame offset inside a JACK
cycle (sub-millisecond), on this machine's monotonic clock in nanoseconds. The DAW's MTC is encoded here, independently of
``lsys_studio.midi`` (labels from PyPI ``timecode``, nibbles packed by hand), so the chaser is tested
against a second implementation, not against itself.

    python jack_peer.py receive NAME [--cycles] # prints "ready"; records until stdin closes; prints JSON
    python jack_peer.py daw NAME PLAN_JSON      # prints "ready"; on "go" plays the plan; prints JSON

The same file drives them (``peer``, ``finish``, ``chase_daw``) for the tests and the benchmark, which
load it by path (pytest's importlib mode lets test modules import no siblings).

A plan is a list of segments played back to back: ``{"tc": "01:00:00:00", "rate": "25", "seconds": 2}``
sends quarter-frames from that timecode (``"mangle": SEED`` adds garbage and drops, duplicates and swaps
some of them); ``{"full": "01:00:00:00", "rate": "25"}`` sends a full frame; ``{"clock": 180, "beats": 8}``
sends MIDI clock (Start, 24 pulses per beat at that tempo, Stop; ``"mangle"`` drops, repeats and swaps pulses and adds garbage, ``"flip": P`` flips one bit of a pulse with
probability P, as a noisy line does, ``"jitter": MS`` moves each pulse up to MS ms either way); ``{"silence": 1.5}`` sends nothing for a while;
``{"raw": ["f0 01 02", ...], "gap": 0.01}`` sends each hex string as one JACK event, ``gap`` seconds apart (a
broken device: a SysEx without its F7, random bytes). :class:`Timeline` gives the DAW's timecode at any moment from what it sent.
"""

from __future__ import annotations

import array
import bisect
import gc
import json
import random
import subprocess
import sys
import threading
import time
from collections import deque
from contextlib import contextmanager
from pathlib import Path

import jack
import timecode as pypi_timecode

RATE_CODES = {"24": 0, "25": 1, "29.97df": 2, "30": 3}
PYPI_RATES = {"24": "24", "25": "25", "29.97df": "29.97", "30": "30"}
FPS = {"24": 24.0, "25": 25.0, "29.97df": 30000 / 1001, "30": 30.0}


class Peer:
    """A JACK client whose process callback knows the monotonic time at which its cycle began."""

    def __init__(self, name: str) -> None:
        self.client = jack.Client(name, no_start_server=True)
        self.ns_per_frame = 1e9 / self.client.samplerate

    def cycle_start_ns(self) -> int:
        """Inside the process callback: monotonic ns of the start of this cycle (frame offset 0)."""
        return time.monotonic_ns() - round(self.client.frames_since_cycle_start * self.ns_per_frame)

    def start(self) -> None:
        self.client.activate()
        print("ready", flush=True)


def receive(name: str, cycles: bool = False) -> None:
    """Record what arrives on ``NAME:in`` until stdin closes; print it as JSON ``[[t_ns, hex], ...]``, or with
    ``cycles`` as ``{"events": ..., "cycles": [[frame_time, start_ns], ...], "rereads": n}`` (every cycle run).

    A cycle JACK runs this client for twice (after a missed cycle) whose input is unchanged is the same
    buffer read again: it is not recorded twice (``rereads`` counts them). The collector is off while
    recording, so a collection never makes this receiver miss a cycle (measured: it did, and lost messages).
    """
    peer = Peer(name)
    port = peer.client.midi_inports.register("in")
    events: list[tuple[int, bytes]] = []
    ran = array.array("q")  # frame time, start ns of every cycle run (twice for a cycle run twice)
    last: list = [None, None]  # the frame time of the last cycle read and what it held
    rereads = [0]

    @peer.client.set_process_callback
    def process(frames: int) -> None:
        start = peer.cycle_start_ns()
        lft = peer.client.last_frame_time
        if cycles:
            ran.extend((lft, start))
        got = [(offset, bytes(data)) for offset, data in port.incoming_midi_events()]
        if lft == last[0] and got == last[1]:
            rereads[0] += bool(got)
            return
        last[0], last[1] = lft, got
        for offset, data in got:
            events.append((start + round(offset * peer.ns_per_frame), data))

    gc.disable()
    peer.start()
    sys.stdin.read()  # until the test closes our stdin
    peer.client.deactivate()
    gc.enable()
    recorded = [[t, d.hex()] for t, d in events]
    if cycles:
        pairs = [[ran[i], ran[i + 1]] for i in range(0, len(ran), 2)]
        print(json.dumps({"events": recorded, "cycles": pairs, "rereads": rereads[0]}), flush=True)
    else:
        print(json.dumps(recorded), flush=True)
    peer.client.close()


def quarter_frame(piece: int, tc: pypi_timecode.Timecode, rate: str) -> bytes:
    h, m, s, f = tc.hrs, tc.mins, tc.secs, tc.frs
    value = [f & 15, f >> 4, s & 15, s >> 4, m & 15, m >> 4, h & 15, (h >> 4) | (RATE_CODES[rate] << 1)][piece]
    return bytes((0xF1, (piece << 4) | value))


def full_frame(tc: pypi_timecode.Timecode, rate: str) -> bytes:
    return bytes((0xF0, 0x7F, 0x7F, 1, 1, (RATE_CODES[rate] << 5) | tc.hrs, tc.mins, tc.secs, tc.frs, 0xF7))


def mangle(events: list[tuple[int, bytes]], seed: int) -> list[tuple[int, bytes]]:
    """A bad cable: about a third of the quarter-frames dropped, duplicated, swapped with the next, or
    replaced by garbage (random quarter-frame nibbles, impossible full frames, stray system messages)."""
    rng = random.Random(seed)
    garbage = [lambda: bytes((0xF1, rng.randrange(128))),
               lambda: bytes((0xF0, 0x7F, 0x7F, 1, 1, rng.randrange(128), rng.randrange(60, 128), 0x7F, 0x7F, 0xF7)),
               lambda: bytes((0xF2, rng.randrange(128), rng.randrange(128))),
               lambda: bytes((rng.choice((0xF6, 0xF8, 0xFA, 0xFB, 0xFC)),))]
    out: list[tuple[int, bytes]] = []
    i = 0
    while i < len(events):
        t, data = events[i]
        r = rng.random()
        if r < 0.08:  # dropped
            pass
        elif r < 0.16:
            out += [(t, data), (t, data)]
        elif r < 0.24 and i + 1 < len(events):
            out += [(t, events[i + 1][1]), (events[i + 1][0], data)]
            i += 1
        elif r < 0.34:
            out.append((t, rng.choice(garbage)()))
        else:
            out.append((t, data))
        i += 1
    return out


class Timeline:
    """The DAW's timecode (seconds since 00:00:00:00) at any monotonic ns, by interpolating the stamps of
    ``count`` clean quarter-frames ``sent[first:]`` that began at ``label`` (seconds via PyPI timecode)."""

    def __init__(self, sent: list, label: str, rate: str, first: int = 0, count: int | None = None) -> None:
        chunk = sent[first:] if count is None else sent[first:first + count]
        self.times = [t for t, _ in chunk]
        self.fps = FPS[rate]
        self.base = pypi_timecode.Timecode(PYPI_RATES[rate], label).frame_number / self.fps
        self.quarter = 1 / (4 * self.fps)

    def seconds(self, t_ns: int) -> float:
        times = self.times
        i = min(max(bisect.bisect_right(times, t_ns) - 1, 0), len(times) - 2)
        return self.base + (i + (t_ns - times[i]) / (times[i + 1] - times[i])) * self.quarter

    def covers(self, t_ns: int) -> bool:
        return self.times[0] <= t_ns <= self.times[-1]


def daw(name: str, plan: list[dict]) -> None:
    peer = Peer(name)
    port = peer.client.midi_outports.register("mtc")
    queue: deque[tuple[int, bytes]] = deque()  # (monotonic ns, message)
    lock = threading.Lock()
    done = threading.Event()

    @peer.client.set_process_callback
    def process(frames: int) -> None:
        port.clear_buffer()
        with lock:
            if not queue:
                return
            start = peer.cycle_start_ns()
            end = start + frames * peer.ns_per_frame
            last = 0  # JACK wants a cycle's events in time order
            while queue and queue[0][0] < end:
                t, data = queue.popleft()
                last = max(last, min(frames - 1, round((t - start) / peer.ns_per_frame)))
                port.write_midi_event(last, data)
            if not queue:
                done.set()

    peer.start()
    sys.stdin.readline()  # "go"
    t = time.monotonic_ns() + 200_000_000
    starts: list[int | None] = []
    events: list[tuple[int, bytes]] = []
    for segment in plan:
        if "silence" in segment:
            t += round(segment["silence"] * 1e9)
            starts.append(None)
            continue
        if "raw" in segment:
            starts.append(t)
            for k, text in enumerate(segment["raw"]):
                events.append((t + round(k * segment.get("gap", 0.01) * 1e9), bytes.fromhex(text)))
            t += round(len(segment["raw"]) * segment.get("gap", 0.01) * 1e9)
            continue
        if "clock" in segment:
            step = 60e9 / (segment["clock"] * 24)
            pulses = round(segment["beats"] * 24)
            starts.append(t)
            events.append((t - round(max(1e6, 2 * segment.get("jitter", 0) * 1e6)), bytes((0xFA,))))
            jitter = random.Random(segment.get("seed", 1))
            spread = segment.get("jitter", 0) * 1e6  # ms either side: a noisy clock
            clock = [(t + round(k * step + jitter.uniform(-spread, spread)), bytes((0xF8,))) for k in range(pulses)]
            if "flip" in segment:  # a noisy line: each pulse has one bit flipped with this probability
                rng = random.Random(segment.get("seed", 1))
                clock = [(ct, bytes((d[0] ^ (1 << rng.randrange(8)),)) if rng.random() < segment["flip"] else d)
                         for ct, d in clock]
            events += mangle(clock, segment["mangle"]) if "mangle" in segment else clock
            t += round(pulses * step)
            events.append((t, bytes((0xFC,))))
            continue
        rate = segment["rate"]
        key = "full" if "full" in segment else "tc"
        tc = pypi_timecode.Timecode(PYPI_RATES[rate], segment[key])
        starts.append(t)
        if key == "full":
            events.append((t, full_frame(tc, rate)))
            continue
        count = round(segment["seconds"] * FPS[rate] * 4)
        step = 1e9 / (4 * FPS[rate])
        frames = [(t + round(k * step), quarter_frame(k % 8, tc + 2 * (k // 8), rate)) for k in range(count)]
        events += mangle(frames, segment["mangle"]) if "mangle" in segment else frames
        t += round(count * step)
    with lock:
        queue.extend(events)
    done.wait(600)
    print(json.dumps({"starts_ns": starts, "sent": [[t, d.hex()] for t, d in events]}), flush=True)
    sys.stdin.read()
    peer.client.deactivate()
    peer.client.close()


# --- driving the peers from the tests (fixture ``jack_peers``) and from benchmarks/timing.py -----------


def delivery(plan: list, received: dict, writer: dict, period_ns: float) -> dict:
    """What became of each message of ``plan`` ((deadline ns, bytes-like), unique messages) sent through the
    frame-accurate output with ``log_cycles`` (``writer``: its cycle_report) into ``receive --cycles``.

    ``lost``: sent, never received (exact: messages are unique); of them ``by_writer`` the writer never wrote
    and ``in_jack`` it wrote in a cycle the receiver did not read. ``duplicates``: extra arrivals;
    ``in_order``: first arrivals in the order sent. ``kept``/``missed``: |arrival - deadline| in ns of the
    messages whose deadline falls in a cycle JACK kept (the receiver's cycle holding the deadline and the one
    before it were each run once, by the writer and the receiver, and it began a period after the one before
    and a period before the one after, within half a period) / in one it missed (run twice, skipped by either,
    started late, or a gap between the receiver's cycles, where the driver woke late). ``lost_in_unread_cycles``:
    lost messages the writer wrote in a cycle the receiver never ran (JACK's, by construction).
    ``kept_worst_written_late``: the worst of ``kept`` was written this many cycles after its own (0: in it).
    """
    sent = [bytes(m.bytes() if hasattr(m, "bytes") else m).hex() for _, m in plan]
    first: dict[str, int] = {}
    order: list[str] = []
    for t, h in received["events"]:
        if h not in first:
            first[h] = t
            order.append(h)
    wanted = set(sent)
    arrived = [h for h in order if h in wanted]
    lost = [h for h in sent if h not in first]
    written = writer.get("written", 0)
    cycles = sorted(received["cycles"], key=lambda c: c[1])  # by start (a re-run may stamp a hair earlier)
    starts = [start for _, start in cycles]
    r_runs: dict[int, int] = {}
    for lft, _ in cycles:
        r_runs[lft] = r_runs.get(lft, 0) + 1
    w_runs: dict[int, int] = {}
    for lft in writer.get("ran", []):
        w_runs[lft] = w_runs.get(lft, 0) + 1
    period_frames = writer.get("period")
    kept, missed = [], []
    index = {h: k for k, h in enumerate(sent)}
    written_in = writer.get("written_in", [])
    worst = (-1, None)  # the worst error in a kept cycle, and how many cycles after its own it was written
    for (deadline, _), h in zip(plan, sent, strict=True):
        if h not in first:
            continue
        error = abs(first[h] - deadline)
        i = bisect.bisect_right(starts, deadline) - 1
        ok = 0 < i < len(starts) - 1 and deadline < starts[i] + period_ns
        ok = ok and all(abs(b - a - period_ns) < period_ns / 2  # the cycles around it a period apart
                        for a, b in ((starts[i - 1], starts[i]), (starts[i], starts[i + 1])))
        if ok:
            lft, before = cycles[i][0], cycles[i - 1][0]
            step = (lft - before) & 0xFFFFFFFF
            ok = (r_runs.get(lft) == 1 and r_runs.get(before) == 1 and w_runs.get(lft) == 1
                  and w_runs.get(before) == 1 and (period_frames is None or step == period_frames))
            if ok and error > worst[0] and index[h] < len(written_in) and period_frames:
                late = ((written_in[index[h]] - lft + (1 << 31)) & 0xFFFFFFFF) - (1 << 31)
                worst = (error, late / period_frames)
        (kept if ok else missed).append(error)
    by_writer = max(0, len(sent) - written)
    return {"sent": len(sent), "lost": len(lost), "by_writer": by_writer, "in_jack": len(lost) - by_writer,
            "lost_in_unread_cycles": sum(index[h] < len(written_in) and written_in[index[h]] not in r_runs
                                         for h in lost),
            "duplicates": sum(h in wanted for _, h in received["events"]) - len(arrived),
            "in_order": arrived == [h for h in sent if h in first], "kept": kept, "missed": missed,
            "rereads": received.get("rereads", 0), "kept_worst_written_late": worst[1]}


PEER = Path(__file__)


@contextmanager
def peer(*args: str):
    """A running peer (``receive NAME`` or ``daw NAME PLAN``), once it has said "ready"."""
    proc = subprocess.Popen([sys.executable, str(PEER), *args], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True)
    try:
        if proc.stdout.readline().strip() != "ready":
            raise RuntimeError(f"peer {args[:2]} did not start")
        yield proc
    finally:
        if proc.poll() is None:
            if not proc.stdin.closed:
                proc.stdin.close()  # the peer leaves JACK cleanly when its stdin closes
            if not proc.stdout.closed:
                proc.stdout.read()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)


def finish(proc) -> object:
    """Close the peer's stdin and read the JSON it prints."""
    out, _ = proc.communicate(timeout=30)
    return json.loads(out)


def chase_daw(name: str, plan: list[dict], sample_s: float | None = 0.005, linger_s: float = 0.6):
    """Chase a DAW peer playing ``plan`` with an :class:`MtcChaser` on a real JACK input.

    Returns (times of each lock/relocation, ``(t, state, seconds)`` samples, the DAW's report).
    """
    from lsys_studio.devices.midi_ports import MidiInput
    from lsys_studio.midi.mtc import MtcChaser  # the side under test; the peers themselves never import it

    chaser = MtcChaser()
    relocations: list[int] = []
    samples: list[tuple[int, object, float]] = []

    def on_midi(data: bytes, t: int) -> None:
        epoch = chaser.epoch
        chaser.feed(data, t)
        if chaser.epoch != epoch:
            relocations.append(t)

    def sample(stop: threading.Event) -> None:
        while sample_s and not stop.wait(sample_s):
            t = time.monotonic_ns()
            state, seconds, _ = chaser.position(t)
            samples.append((t, state, seconds))

    with peer("daw", name, json.dumps(plan)) as daw:
        port = MidiInput(f"{name}:mtc", callback=on_midi)
        stop = threading.Event()
        sampler = threading.Thread(target=sample, args=(stop,))
        sampler.start()
        daw.stdin.write("go\n")
        daw.stdin.flush()
        report = json.loads(daw.stdout.readline())
        time.sleep(linger_s)
        stop.set()
        sampler.join()
        port.close()
    return relocations, samples, report


if __name__ == "__main__":
    if sys.argv[1] == "receive":
        receive(sys.argv[2], cycles="--cycles" in sys.argv[3:])
    else:
        daw(sys.argv[2], json.loads(sys.argv[3]))
