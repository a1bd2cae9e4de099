"""Thousands of messages through the frame-accurate JACK output into a receiver process: none lost, order kept.

Real parts only: dummy-driver jackd servers (JACK's default asynchronous mode, and ``-S``), LSys Studio's scheduler and :class:`JackMidiOutput` (its writer
in a process of its own), the receiver of ``jack_peer.py`` in another process, which reports every JACK
cycle it ran. ``jack_peer.delivery`` pairs each message sent with what arrived (the messages are unique), so
a loss is counted exactly and put down either to the writer (never written) or to JACK (written in a
cycle the receiver never read). Timing is judged by ``realtime.judge``: only on a run where JACK kept time.
"""

from __future__ import annotations

import random
import time

import mido
import pytest
from support.jack_fixtures import RealTime

from lsys_studio.devices.jack_output import JackMidiOutput
from lsys_studio.midi.scheduler import Scheduler

#: real-time: run alone, after the parallel part of `make test`.
pytestmark = pytest.mark.realtime

COUNT = 3000  # messages, over SPAN_S: about 2 a JACK cycle, some cycles with a dozen


def thousands():
    """COUNT unique controller messages at random times over SPAN_S seconds (time order; ties keep order)."""
    rng = random.Random(19)
    t0 = time.monotonic_ns() + 300_000_000
    times = sorted(t0 + rng.randrange(0, 3_000_000_000) for _ in range(COUNT))
    return [(t, mido.Message("control_change", channel=k % 16, control=(k // 16) % 120, value=k // 1920))
            for k, t in enumerate(times)]


def play(jp, name):
    """Send thousands() through a JackMidiOutput into a receiver; (plan, delivery report, writer report)."""
    with jp.peer("receive", name, "--cycles") as proc:
        out = JackMidiOutput(f"{name}:in", log_cycles=True)
        sched = Scheduler(out).start()
        plan = thousands()
        sched.schedule_many(plan)
        time.sleep(max(0.0, (plan[-1][0] - time.monotonic_ns()) / 1e9) + 0.3)
        sched.close()
        out.close()
        received = jp.finish(proc)
    sent = [(t, m) for t, m in plan]
    return plan, jp.delivery(sent, received, out.cycles, 1e9 * 64 / 48000), out


def percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else 0


def timing(result):
    _plan, report, _out = result
    kept = report["kept"]
    if percentile(kept, 0.99) > 100_000 or max(kept, default=0) > 200_000:
        return (f"over the {len(kept)} messages in cycles JACK kept: p99 {percentile(kept, 0.99)} ns, "
                f"max {max(kept)} ns")
    return None


def test_none_lost_in_order_on_a_synchronous_server(jack_sync_server, jack_peers, request):
    """A server that waits for its clients (``jackd -S``): every message arrives, once, in order, every run."""

    def content(result, missed):
        _plan, report, out = result
        if report["lost"] or report["duplicates"] or not report["in_order"]:
            return (f"of {report['sent']}: {report['lost']} lost ({report['by_writer']} never written), "
                    f"{report['duplicates']} twice, in order: {report['in_order']}; writer {out.scheduling}")
        return None

    RealTime(jack_sync_server, request.node.nodeid).judge(lambda: play(jack_peers, "lsys-many-sync"), content,
                                                          timing)


def test_the_writer_loses_nothing_on_the_default_server(jack_server, jack_peers, realtime):
    """JACK's default asynchronous server: the writer writes every message, once, in order; a message is lost
    only when JACK did not run the receiver for the cycle it was written in, and none when JACK missed no cycle."""

    def content(result, missed):
        _plan, report, out = result
        print(f"\n{report['sent']} sent: {report['lost']} lost (in cycles the receiver never ran: "
              f"{report['lost_in_unread_cycles']}), {report['duplicates']} twice, {report['rereads']} cycles "
              f"re-read; writer re-run {out.cycles['retriggered']}, skipped {out.cycles['skipped']} cycles; "
              f"{missed} JACK cycles missed; writer threads {out.scheduling}")
        if report["by_writer"]:
            return f"the writer never wrote {report['by_writer']} of {report['sent']} messages"
        # a missed cycle can run the receiver late or twice: arrival order is JACK's then, not the writer's
        # (the synchronous server's test above judges the order on every run)
        if missed == 0 and not report["in_order"]:
            return "what arrived is out of order though JACK missed no cycle"
        if missed == 0 and (report["lost"] or report["duplicates"]):
            return f"{report['lost']} lost, {report['duplicates']} twice though JACK missed no cycle"
        return None

    realtime.judge(lambda: play(jack_peers, "lsys-many"), content, timing)
