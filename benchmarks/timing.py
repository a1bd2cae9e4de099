"""Timing benchmark on a real JACK server: note arrival error and drift, MTC lock latency, relocation.

Starts its own ``jackd -d dummy`` (private name), plays notes through LSys Studio's scheduler into a
separate receiver process (JACK-Client, stamps from frame offsets) and chases a separate "DAW" process
sending MTC. Prints a table beside the reference measured in the same run: the JACK period. Relocation
(the Conductor's seek: restore the nearest snapshot, develop the rest) is timed on ten-minute pieces,
beside the reference of rendering the whole piece offline in the same run.

    python benchmarks/timing.py [--duration 60] [--rate 48000] [--period 64] [--relocations 6] [--sync]
    python benchmarks/timing.py --relocation-only [--seeks 50]

Targets (issue 6): p99 arrival error <= one period + 1 ms; drift < 1 ms per minute; relocation to any
point of a ten-minute piece < 250 ms. The frame-accurate JACK output (issue 19), measured in the same run
beside rtmidi's path: |arrival error| p99 <= 0.1 ms and max <= 0.2 ms (judged over the cycles JACK kept; the
cycles it missed are reported apart), drift < 0.1 ms/min, none lost (counted exactly from the writer's and the
receiver's logs of every JACK cycle, each loss put down to the writer or to JACK). ``--sync`` measures it once
more on a synchronous server (``jackd -S``).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import mido

from lsys_studio.devices.jack_output import JackMidiOutput
from lsys_studio.devices.midi_ports import MidiOutput
from lsys_studio.midi.scheduler import Scheduler

ROOT = Path(__file__).resolve().parent.parent


def _load_peers():
    """tests/support/jack_peer.py: the receiver and "DAW" processes, and the helpers that drive them."""
    spec = importlib.util.spec_from_file_location("jack_peer", ROOT / "tests" / "support" / "jack_peer.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


peers = _load_peers()


@contextmanager
def jack_server(rate: int, period: int):
    name = f"lsys-bench-{os.getpid()}"
    jackd = shutil.which("jackd")
    if jackd is None:
        sys.exit("jackd not found: run scripts/install-system-deps.sh (Debian package jackd2)")
    os.environ.update(JACK_DEFAULT_SERVER=name, JACK_NO_AUDIO_RESERVATION="1", JACK_NO_START_SERVER="1")
    log = tempfile.NamedTemporaryFile(prefix="jackd-", suffix=".log", delete=False)
    proc = subprocess.Popen([jackd, "-n", name, "-d", "dummy", "-r", str(rate), "-p", str(period)],
                            stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 15
        while subprocess.run(["jack_lsp", "-s", name], capture_output=True).returncode != 0:
            if proc.poll() is not None or time.monotonic() > deadline:
                sys.exit("jackd did not start")
            time.sleep(0.1)
        yield Path(log.name)
    finally:
        proc.terminate()
        proc.wait(10)
        log.close()


def measure_notes(duration_s: float, interval_s: float = 0.05, output=MidiOutput,
                  name: str = "bench-recv") -> tuple[list[float], list[float], bool, int]:
    """Arrival error (ms, arrival - deadline) and scheduled time (s from the start) of each note-on/off that
    arrived through ``output`` (rtmidi's MidiOutput, or the frame-accurate JackMidiOutput), whether the
    scheduler thread ran real-time, and how many messages never arrived (lost in missed JACK cycles).
    """
    with peers.peer("receive", name) as proc:
        out = output(f"{name}:in")
        sched = Scheduler(out).start()
        t0 = time.monotonic_ns() + 500_000_000
        count = int(duration_s / interval_s)
        plan = []
        for k in range(count):  # (type, note, velocity) is unique for 7620 notes, so arrivals pair exactly
            t = t0 + round(k * interval_s * 1e9)
            plan.append((t, mido.Message("note_on", note=k % 60, velocity=1 + k % 127)))
            plan.append((t + round(interval_s * 0.5e9), mido.Message("note_off", note=k % 60, velocity=k % 127)))
        for i in range(0, len(plan), 200):  # buffer by buffer, as the Conductor will
            while plan[i][0] - time.monotonic_ns() > 1_000_000_000:
                time.sleep(0.1)
            sched.schedule_many(plan[i:i + 200])
        time.sleep(max(0.0, (plan[-1][0] - time.monotonic_ns()) / 1e9) + 0.3)
        realtime = sched.realtime
        sched.close()
        out.close()
        received = peers.finish(proc)
    deadline = {bytes(m.bytes()).hex(): d for d, m in plan}
    first: dict[str, int] = {}  # each message's first arrival: a JACK cycle missed can deliver one twice
    for t, h in received:
        if h in deadline:
            first.setdefault(h, t)
    pairs = sorted((deadline[h], t) for h, t in first.items())
    errors = [(t - d) / 1e6 for d, t in pairs]
    times = [(d - t0) / 1e9 for d, _ in pairs]
    MEASURE_DUPLICATES[name] = sum(h in deadline for _t, h in received) - len(first)
    return errors, times, realtime, len(plan) - len(pairs)


MEASURE_DUPLICATES: dict[str, int] = {}  # receiver name -> messages that arrived more than once


def measure_frames(duration_s: float, period_ns: float, interval_s: float = 0.05,
                   name: str = "bench-frames") -> tuple[dict, list[float], list[float], dict, dict]:
    """The frame-accurate JackMidiOutput, with every JACK cycle logged by the writer and the receiver:
    (jack_peer.delivery's report, signed errors ms and times s of the messages that arrived, the writer's
    cycle report, its threads' scheduling)."""
    with peers.peer("receive", name, "--cycles") as proc:
        out = JackMidiOutput(f"{name}:in", log_cycles=True)
        sched = Scheduler(out).start()
        t0 = time.monotonic_ns() + 500_000_000
        plan = []
        for k in range(int(duration_s / interval_s)):  # unique (type, note, velocity), as measure_notes
            t = t0 + round(k * interval_s * 1e9)
            plan.append((t, mido.Message("note_on", note=k % 60, velocity=1 + k % 127)))
            plan.append((t + round(interval_s * 0.5e9), mido.Message("note_off", note=k % 60, velocity=k % 127)))
        for i in range(0, len(plan), 200):
            while plan[i][0] - time.monotonic_ns() > 1_000_000_000:
                time.sleep(0.1)
            sched.schedule_many(plan[i:i + 200])
        time.sleep(max(0.0, (plan[-1][0] - time.monotonic_ns()) / 1e9) + 0.3)
        sched.close()
        out.close()
        received = peers.finish(proc)
    report = peers.delivery(plan, received, out.cycles or {}, period_ns)
    first: dict[str, int] = {}
    for t, h in received["events"]:
        first.setdefault(h, t)
    pairs = sorted((d, first[bytes(m.bytes()).hex()]) for d, m in plan if bytes(m.bytes()).hex() in first)
    return (report, [(t - d) / 1e6 for d, t in pairs], [(d - t0) / 1e9 for d, _ in pairs], out.cycles or {},
            out.scheduling)


@contextmanager
def sync_server(rate: int, period: int):
    """A second dummy server in synchronous mode (``jackd -S``), the default one while in use."""
    name = f"lsys-bench-sync-{os.getpid()}"
    before = os.environ["JACK_DEFAULT_SERVER"]
    log = tempfile.NamedTemporaryFile(prefix="jackd-sync-", suffix=".log", delete=False)
    proc = subprocess.Popen([shutil.which("jackd"), "-n", name, "-S", "-d", "dummy", "-r", str(rate), "-p",
                             str(period)], stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 15
        while subprocess.run(["jack_lsp", "-s", name], capture_output=True).returncode != 0:
            if proc.poll() is not None or time.monotonic() > deadline:
                sys.exit("jackd -S did not start")
            time.sleep(0.1)
        os.environ["JACK_DEFAULT_SERVER"] = name
        yield Path(log.name)
    finally:
        os.environ["JACK_DEFAULT_SERVER"] = before
        proc.terminate()
        proc.wait(10)
        log.close()


def drift_ms_per_minute(errors: list[float], times: list[float]) -> float:
    """Median error of the last tenth of the run minus that of the first tenth, per minute of run.

    Medians, so a few late outliers (a busy machine) do not pass for drift.
    """
    tenth = max(len(errors) // 10, 1)
    span = times[-1] - times[0]
    change = statistics.median(errors[-tenth:]) - statistics.median(errors[:tenth])
    return 60 * change / span if span else 0.0


def measure_lock(rate: str, start: str, jumps: list[str]) -> list[float]:
    """Lock latency in frames: from the first quarter-frame of a set to the chaser's (re)lock."""
    fps = {"25": 25.0, "29.97df": 30000 / 1001}[rate]
    plan = [{"tc": tc, "rate": rate, "seconds": 1.0} for tc in [start, *jumps]]
    locks, _, report = peers.chase_daw(f"bench-daw-{rate}", plan, sample_s=None, linger_s=0.1)
    return [(lock - s) * fps / 1e9 for lock, s in zip(locks, report["starts_ns"], strict=False)]


#: Ten-minute pieces of each kind of development: the Markov walk of 11.5.3 (1201 quarter notes at 120 bpm)
#: and the three players of 11.6.2 for 250 bars at 100 bpm (L-system compositions), the timed drum rhythm
#: of (11.3) for 1200 beats (a timed L-system), the cell chord progressions of Figures 11-11..11-13 for
#: 1200 beats (a cell world: its snapshots are deep copies of the world).
TEN_MINUTES = [("Markov walk 11.5.3", "markov_11_5_3.lsys", {"steps": 1200}),
               ("trio 11.6.2", "trio_players_11_6_2.lsys", {"steps": 249}),
               ("timed rhythm (11.3)", "rhythm_11_3.lsys", {"beats": 1200}),
               ("cell chords 11-11", "cell_chord_progression.cell", {"beats": 1200})]


def measure_relocation(seeks: int) -> list[tuple[str, str, str, str]]:
    """Rows: for each ten-minute piece, the render (reference), indexing, and seeks to random points."""
    import random

    from lsys_studio import load
    from lsys_studio.interpret.select import development_for
    from lsys_studio.playback.conductor import Conductor
    from lsys_studio.playback.tevents import TDevelopment

    rows = []
    for label, name, options in TEN_MINUTES:
        model = load(str(ROOT / "grammars" / name))
        began = time.perf_counter()
        performance = Conductor(development_for(model, **options), snapshots=False).render()
        render_s = time.perf_counter() - began
        leaf = TDevelopment(development_for(model, **options))
        cold = time.perf_counter()
        leaf.locate(leaf.duration_s() * 9 / 10)  # a first seek, before any index: develops the way there
        cold_s = time.perf_counter() - cold
        began = time.perf_counter()
        leaf.prepare()
        index_s = time.perf_counter() - began
        length = float(leaf.duration_s())
        rng = random.Random(6)
        times = []
        for _ in range(seeks):
            t = rng.uniform(0, length)
            began = time.perf_counter()
            leaf.locate(t)
            times.append(time.perf_counter() - began)
        worst, median = max(times), statistics.median(times)
        rows += [
            (f"render {label} (reference)", f"{1000 * render_s:.0f} ms",
             f"{length / 60:.1f} min, {len(performance.notes())} notes", ""),
            ("index it (snapshots)", f"{1000 * index_s:.0f} ms", f"{index_s / render_s:.2f} x render; "
             f"{len(leaf.seeker.marks)} snapshots every {leaf.seeker.every} beats", ""),
            ("first seek, no index", f"{1000 * cold_s:.0f} ms", f"{cold_s / render_s:.2f} x render (to 9/10)", ""),
            ("relocate in a 10-minute piece", f"{1000 * worst:.1f} ms", f"max of {seeks}; median "
             f"{1000 * median:.1f} ms = {median / render_s:.4f} x render",
             "ok" if worst < 0.25 else "MISSED (< 250 ms)"),
        ]
    return rows


def frame_rows(report, errors, times, cycles, scheduling, duration, p50, p99, worst, title):
    """The frame-accurate path's rows, beside rtmidi's figures of the same run (p50, p99, worst)."""
    def q(values, k):
        return statistics.quantiles(values, n=100)[k] if len(values) > 1 else (values[0] if values else 0.0)

    every = [abs(e) for e in errors]
    kept = [e / 1e6 for e in report["kept"]]
    missed = [e / 1e6 for e in report["missed"]]
    f_p50, f_p99 = q(every, 49), q(every, 98)
    drift = drift_ms_per_minute(errors, times)
    return [
        (title, f"{report['sent']}", f"messages over {duration:g} s; {report['lost']} lost: "
         f"{report['by_writer']} never written by the writer, {report['in_jack']} written in a cycle JACK did "
         f"not deliver ({report['lost_in_unread_cycles']} in cycles the receiver never ran); "
         f"{report['duplicates']} arrived twice, {report['rereads']} cycles re-read; in order: "
         f"{report['in_order']}", "ok" if report["lost"] == 0 else "MISSED (none lost)"),
        ("  |arrival error| p50", f"{f_p50:.3f} ms", f"{f_p50 / p50:.3f} x rtmidi's p50" if p50 else "", ""),
        ("  |arrival error| p99", f"{f_p99:.3f} ms", f"{f_p99 / p99:.3f} x rtmidi's p99" if p99 else "",
         "ok" if f_p99 <= 0.1 else "MISSED (<= 0.1 ms)"),
        ("  |arrival error| max, cycles JACK kept", f"{max(kept, default=0):.3f} ms",
         f"{len(kept)} messages; {max(kept, default=0) / worst:.3f} x rtmidi's max (all cycles); the worst "
         f"written {report['kept_worst_written_late']} cycles after its own",
         "ok" if max(kept, default=0) <= 0.2 else "MISSED (<= 0.2 ms)"),
        ("  |arrival error| max, cycles JACK missed", f"{max(missed, default=0):.3f} ms",
         f"{len(missed)} messages whose cycle JACK ran twice, skipped, or started late", ""),
        ("  arrival error min", f"{min(errors, default=0):.3f} ms",
         "signed: the two clients' estimates of a cycle's start differ by some µs", ""),
        ("  drift", f"{drift:+.4f} ms/min", "median of last tenth - first tenth",
         "ok" if abs(drift) < 0.1 else "MISSED (< 0.1 ms/min)"),
        ("  writer's cycles", f"{cycles.get('retriggered', 0)} re-run", f"{cycles.get('skipped', 0)} skipped; "
         f"threads: JACK {scheduling.get('jack', '?')}, pipe {scheduling.get('pipe', '?')}", ""),
    ]


def print_rows(rows) -> None:
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    for r in rows:
        print("  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)).rstrip())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of notes (default 60)")
    parser.add_argument("--rate", type=int, default=48000, help="JACK sample rate")
    parser.add_argument("--period", type=int, default=64, help="JACK frames per period")
    parser.add_argument("--relocations", type=int, default=6, help="MTC jumps per frame rate")
    parser.add_argument("--seeks", type=int, default=50, help="random relocations per ten-minute piece")
    parser.add_argument("--relocation-only", action="store_true", help="only the relocation rows (no JACK)")
    parser.add_argument("--notes-only", action="store_true", help="only the note rows (no MTC, no relocation)")
    parser.add_argument("--sync", action="store_true", help="the frame-accurate path once more on a jackd -S")
    args = parser.parse_args()
    if args.relocation_only:
        print_rows(measure_relocation(args.seeks))
        return
    period_ms = args.period / args.rate * 1000
    with jack_server(args.rate, args.period) as log:
        def missed_so_far() -> int:  # clients that did not finish, the driver a period or more late
            text = log.read_text(errors="replace")
            return text.count("was not finished") + sum(
                int(us) >= period_ms * 1000 for us in re.findall(r"Process XRun = (\d+) usec", text))

        before = missed_so_far()
        errors, times, realtime, lost = measure_notes(args.duration)
        r_missed, before = missed_so_far() - before, missed_so_far()
        frames, f_errors, f_times, f_cycles, f_sched = measure_frames(args.duration, period_ms * 1e6)
        f_missed = missed_so_far() - before
        jumps = [f"01:{2 * k + 2:02d}:00" for k in range(0 if args.notes_only else args.relocations)]
        lock25 = [] if args.notes_only else measure_lock("25", "01:00:00:00", [j + ":00" for j in jumps])
        lock2997 = [] if args.notes_only else measure_lock("29.97df", "01:00:00;00", [j + ";02" for j in jumps])
        text = log.read_text(errors="replace")  # clients that did not finish, the driver a period or more late
        missed = text.count("was not finished") + sum(
            int(us) >= period_ms * 1000 for us in re.findall(r"Process XRun = (\d+) usec", text))
        if args.sync:
            with sync_server(args.rate, args.period) as sync_log:
                sync = measure_frames(args.duration, period_ms * 1e6, name="bench-frames-sync")
                text = sync_log.read_text(errors="replace")
                sync_missed = text.count("was not finished") + sum(
                    int(us) >= period_ms * 1000 for us in re.findall(r"Process XRun = (\d+) usec", text))
    p50, p99 = statistics.quantiles(errors, n=100)[49], statistics.quantiles(errors, n=100)[98]
    drift = drift_ms_per_minute(errors, times)
    rows = [
        ("JACK period (reference)", f"{period_ms:.3f} ms", f"{args.period} frames @ {args.rate} Hz", ""),
        ("notes measured", f"{len(errors)}", f"over {args.duration:g} s; {lost} lost in missed JACK cycles", ""),
        ("arrival error p50", f"{p50:.3f} ms", f"{p50 / period_ms:.2f} periods", ""),
        ("arrival error p99", f"{p99:.3f} ms", f"{p99 / period_ms:.2f} periods",
         "ok" if p99 <= period_ms + 1 else "MISSED (<= period + 1 ms)"),
        ("arrival error max", f"{max(errors):.3f} ms", f"{max(errors) / period_ms:.2f} periods", ""),
        ("arrival error min", f"{min(errors):.3f} ms", "", ""),
        ("late by more than period + 1 ms", f"{sum(e > period_ms + 1 for e in errors)}", "notes", ""),
        ("drift", f"{drift:+.4f} ms/min", "median of last tenth - first tenth",
         "ok" if abs(drift) < 1 else "MISSED (< 1 ms/min)"),
    ]
    rows += frame_rows(frames, f_errors, f_times, f_cycles, f_sched, args.duration, p50, p99, max(errors),
                       "frame-accurate JACK output")
    if args.sync:
        rows += frame_rows(*sync, args.duration, p50, p99, max(errors), "frame-accurate, jackd -S server")
        rows.append(("  JACK cycles missed (-S server)", f"{sync_missed}", "the driver a period or more late", ""))
    rows += [
        ("scheduler thread", "SCHED_FIFO" if realtime else "normal", "real-time scheduling", ""),
        ("JACK cycles missed by clients", f"{missed}", f"xruns in the whole run: {r_missed} while rtmidi's path "
         f"was measured, {f_missed} while the frame-accurate one was; a run with any is too loaded to judge", ""),
    ]
    for label, locks in (("25", lock25), ("29.97df", lock2997)):
        if locks:
            rows.append((f"MTC lock latency {label}", f"{statistics.median(locks):.2f} frames",
                         f"min {min(locks):.2f}, max {max(locks):.2f} over {len(locks)} locks",
                         "ok" if max(locks) <= 2.25 else "MISSED (<= 2.25 frames)"))
    if not args.notes_only:
        rows += measure_relocation(args.seeks)
    print_rows(rows)


if __name__ == "__main__":
    main()
