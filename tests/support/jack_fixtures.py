"""Fixtures for the real-JACK MIDI tests: the peer processes and a way to discount CPU-starved runs.

``realtime.judge(run, content, timing)`` is the rule for a real-time test on a busy machine: what LSys Studio
sent (``sent_log`` keeps it) is checked exactly on every run; timing only on a run where JACK kept time.

``jack_peer.py`` (the peers, their encoder and the helpers that drive them) is also a script the peers run
as, so it is loaded by path and handed out as the ``jack_peers`` fixture.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def jack_peers():
    """The ``jack_peer`` module: ``peer(...)``, ``finish(proc)``, ``chase_daw(...)``, and the DAW's encoder."""
    spec = importlib.util.spec_from_file_location("jack_peer", Path(__file__).with_name("jack_peer.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def tries_allowed(tries: int) -> int:
    """At most ``LSYS_REALTIME_TRIES`` (default 2) runs of a real-time test: on a machine where JACK misses
    cycles in every run (a loaded laptop, a VM) more runs only make the suite longer."""
    return max(1, min(tries, int(os.environ.get("LSYS_REALTIME_TRIES", "2"))))


@pytest.fixture
def attempt_cleanly(jack_server):
    """``attempt_cleanly(fn, tries=4)``: run ``fn()`` until no JACK client missed a cycle; (result, missed).

    A missed cycle (jackd logs an XRun: a client not finished, or the driver late) loses that cycle's MIDI whatever the
    code under test does: on a CPU-starved machine such a run says nothing about LSys Studio.
    """

    def missed() -> int:
        return jack_server.xruns()

    def attempt(fn, tries: int = 4):
        tries = tries_allowed(tries)
        for i in range(tries):
            before = missed()
            result = fn()
            lost = missed() - before
            if lost == 0 or i == tries - 1:
                return result, lost
        raise AssertionError("unreachable")

    return attempt


_TIMING_NOT_JUDGED: list[str] = []


class SentLog:
    """A MIDI output that keeps what LSys Studio sent, as (monotonic ns, mido message), and passes it on to the
    real port: what the program sent can be checked exactly even when JACK lost cycles on the way."""

    def __init__(self, port):
        self.port = port
        self.sent: list[tuple[int, object]] = []

    def send(self, message) -> bool:
        import mido

        data = bytes(message.bytes()) if hasattr(message, "bytes") else bytes(message)
        self.sent.append((time.monotonic_ns(), mido.Message.from_bytes(data)))
        return self.port.send(message)

    def __getattr__(self, name):
        return getattr(self.port, name)


_PROBE = """
import os, signal, sys, time
worst, done, parent = 0.0, False, os.getppid()
def stop(*_):
    global done
    done = True
signal.signal(signal.SIGTERM, stop)
print("ready", flush=True)
while not done and os.getppid() == parent:  # ends with the tests, however they end
    t = time.monotonic()
    time.sleep(0.001)
    worst = max(worst, (time.monotonic() - t) * 1000 - 1)
print(worst, flush=True)
"""


class _StallProbe:
    """A process of its own (no lock shared with the code under test) that sleeps 1 ms at a time and keeps its
    worst oversleep: how late the machine ran a process that asked for the CPU."""

    def __enter__(self):
        self.worst_ms = 0.0
        self._proc = subprocess.Popen([sys.executable, "-c", _PROBE], stdout=subprocess.PIPE, text=True)
        self._proc.stdout.readline()
        return self

    def __exit__(self, *exc) -> None:
        self._proc.terminate()
        out, _ = self._proc.communicate(timeout=30)
        try:
            self.worst_ms = float(out.strip() or "inf")
        except ValueError:
            self.worst_ms = float("inf")


class NotJudged(str):
    """What ``content`` returns when a run's result depends on MIDI that JACK may have lost in the cycles it missed
    (an input's Start never arrived, say): the run says nothing of LSys Studio, so it is tried again. The same
    result on a run in which JACK missed no cycle fails the test."""


class RealTime:
    """``realtime.judge(run, content, timing, tries=3)``: ``run()`` until JACK keeps time (no missed cycle).
    ``content(result, missed)`` (what was sent: content and order, exactly) is judged on EVERY run and fails the
    test at once, unless it returns :class:`NotJudged` on a run in which JACK missed cycles; ``timing(result)``
    is judged only on a run where JACK missed no cycle. When every run missed cycles the timing is reported as
    not judged (in the test's output and the session summary), never passed silently."""

    def __init__(self, jack_server, nodeid: str):
        self.jack_server, self.nodeid = jack_server, nodeid
        self.timing_judged: bool | None = None

    def _xruns(self) -> int:
        return 0 if self.jack_server is None else self.jack_server.xruns()

    STALL_MS = 5.0  # a 1 ms sleep in this process that overslept more than this: the OS did not keep time

    def judge(self, run, content, timing, tries: int = 3):
        tries = tries_allowed(tries)
        lost, stall, unjudged = 0, 0.0, NotJudged("")
        for _ in range(tries):
            before = self._xruns()
            with _StallProbe() as probe:
                result = run()
            lost, stall = self._xruns() - before, probe.worst_ms
            problem = content(result, lost)
            if isinstance(problem, NotJudged) and lost:
                unjudged = problem
                continue
            if problem is not None:
                pytest.fail(f"{problem} ({lost} JACK cycles missed)", pytrace=False)
            if lost == 0 and stall <= self.STALL_MS:
                problem = timing(result)
                if problem is not None:
                    pytest.fail(f"timing: {problem} (the machine kept time: no JACK cycle missed, this process "
                                f"never stalled more than {stall:.1f} ms)", pytrace=False)
                self.timing_judged = True
                return result
        self.timing_judged = False
        if isinstance(problem, NotJudged):
            note = (f"{self.nodeid}: NOT judged: in all {tries} runs JACK missed cycles and {unjudged} (last run: "
                    f"{lost} cycles missed) - the machine is too busy")
            _TIMING_NOT_JUDGED.append(note)
            print(f"\n{note}")
            return result
        note = (f"{self.nodeid}: content checked exactly; real time NOT judged: in all {tries} runs JACK missed "
                f"cycles or this process was not run on time (last run: {lost} cycles missed, a {stall:.0f} ms "
                f"stall) - the machine is too busy")
        _TIMING_NOT_JUDGED.append(note)
        print(f"\n{note}")
        return result


@pytest.fixture
def realtime(jack_server, request) -> RealTime:
    return RealTime(jack_server, request.node.nodeid)


def receiver_judged(nodeid: str, missed: int, what: str) -> bool:
    """Whether what a JACK receiver got can be judged: only when JACK missed no cycle during the run (a missed
    cycle loses that cycle's MIDI at the receiver whatever the code under test sent). Otherwise the session
    summary lists ``what`` as not judged, and the caller checks only what does not depend on the receiver."""
    if missed == 0:
        return True
    note = f"{nodeid}: {what} NOT judged: JACK missed {missed} cycles in the run - the machine did not keep time"
    _TIMING_NOT_JUDGED.append(note)
    print(f"\n{note}")
    return False


EXCUSED_WAIT_S = 0.005  # a GUI gap in which this process waited longer than this for a CPU says nothing of it


def gui_gaps_kept(nodeid: str, gaps, limit_s: float = 0.050) -> str | None:
    """The timing rule of a GUI-thread watchdog: ``gaps`` as (seconds, seconds this process's threads waited for
    a CPU meanwhile). A gap of ``limit_s`` or more during which the process was run (waited under
    ``EXCUSED_WAIT_S``) is the window's: the problem is returned. A long gap during which the machine kept the
    process waiting is not judged, and said so in the session summary, never passed silently."""
    long = [(g, w) for g, w in gaps if g >= limit_s]
    judged = [g for g, w in long if w < EXCUSED_WAIT_S]
    if judged:
        return (f"the GUI thread's longest gap was {1000 * max(judged):.1f} ms while this process was not kept "
                "waiting for a CPU")
    if long:
        g, w = max(long)
        note = (f"{nodeid}: {len(long)} GUI gaps of {1000 * limit_s:.0f} ms or more NOT judged: this process was "
                f"waiting for a CPU in each (the longest {1000 * g:.0f} ms, {1000 * w:.0f} ms of waits)")
        _TIMING_NOT_JUDGED.append(note)
        print(f"\n{note}")
    return None


@pytest.fixture
def wallclock(request) -> RealTime:
    """:class:`RealTime` for code that keeps time without JACK: timing is judged only on a run in which a
    separate probe process was never kept off the CPU for more than ``STALL_MS``."""
    return RealTime(None, request.node.nodeid)


def pytest_terminal_summary(terminalreporter) -> None:
    if _TIMING_NOT_JUDGED:
        terminalreporter.section("real time not judged (JACK missed cycles or the machine stalled)")
        for line in _TIMING_NOT_JUDGED:
            terminalreporter.write_line(line)


@pytest.fixture
def sent_log() -> type[SentLog]:
    """The :class:`SentLog` class: wrap a real output port in it to keep what was sent."""
    return SentLog
