"""The real-time MIDI scheduler: a thread that sends each message at its absolute deadline, and never
leaves a note hanging.

Deadlines are monotonic nanoseconds; the thread sleeps until just before the earliest one and spins to
it (see :class:`~lsys_studio.timing.tickers.MonotonicClock`), so timing never drifts the way summed
sleeps do. Every note-on sent is tracked until its note-off; :meth:`Scheduler.flush` (stop, pause,
locate), port loss and :meth:`Scheduler.close` (exit) send the matching note-offs and then all-notes-off
(CC 123) on every channel used.

An output that renders messages at their own times (the built-in synthesiser: a :class:`TimedSender`)
says how early it wants them (``lead_ns``); it gets each ``lead_ns`` before its deadline with the deadline
(``send_at``), its queue is dropped by ``cancel()`` on a flush, and ``pending()`` counts what it holds.
"""

from __future__ import annotations

import atexit
import heapq
import itertools
import os
import threading
import weakref
from collections import Counter
from collections.abc import Callable, Iterable
from typing import Protocol

import mido

from lsys_studio.midi.messages import ALL_NOTES_OFF, ALL_SOUND_OFF
from lsys_studio.timing.tickers import Clock, MonotonicClock

__all__ = [
    "REALTIME_PRIORITY",
    "Scheduler",
    "Sender",
]

REALTIME_PRIORITY = 1  # SCHED_FIFO priority of the sending thread: above normal threads, below JACK clients (5+)



class Sender(Protocol):
    """Where messages go: a :class:`~lsys_studio.devices.midi_ports.MidiOutput`, a mido output port, a recorder."""

    def send(self, message: mido.Message) -> object: ...


class TimedSender(Sender, Protocol):
    """An output that plays each message at its deadline itself (``lead_ns > 0``: hand it over that early)."""

    lead_ns: int

    def send_at(self, deadline_ns: int, message: mido.Message) -> object: ...

    def cancel(self) -> None: ...

    def pending(self) -> int: ...


def _as_message(message: mido.Message | bytes | bytearray | list[int]) -> mido.Message:
    return message if isinstance(message, mido.Message) else mido.Message.from_bytes(list(message))


class Scheduler:
    """Send ``(deadline_ns, message)`` pairs to ``output`` at their deadlines, from a background thread.

    Messages are mido ``Message`` objects (or their bytes); equal deadlines keep the order they were
    scheduled in. With an injected ``clock`` and no thread, :meth:`pump` sends what is due, so the
    logic is testable without real time. ``on_sent(deadline_ns, sent_ns, message)`` observes timing.
    The thread asks for real-time scheduling (``realtime_priority``, None: do not) where it is allowed.
    """

    def __init__(self, output: Sender, clock: Clock | None = None,
                 on_sent: Callable[[int, int, mido.Message], None] | None = None,
                 realtime_priority: int | None = REALTIME_PRIORITY) -> None:
        self.output = output
        self.realtime_priority = realtime_priority
        self.clock = clock or MonotonicClock()
        self.on_sent = on_sent
        self._queue: list[tuple[int, int, mido.Message]] = []
        self._order = itertools.count()
        self._lock = threading.RLock()
        self._wake = threading.Event()
        self._sounding: Counter[tuple[int, int]] = Counter()  # (channel 0-15, note) -> note-ons pending
        self._channels: set[int] = set()  # channels that carried a note since the last silence
        self._ever: set[int] = set()  # channels that ever carried a note: all get CC 123 at close
        self._thread: threading.Thread | None = None
        self._running = False
        self._closed = False
        self._atexit = _close_at_exit(self)
        self.realtime = False  # whether the sending thread got real-time scheduling

    # --- lifecycle -----------------------------------------------------------------------------------
    def start(self) -> Scheduler:
        """Start the sending thread (idempotent); returns self."""
        with self._lock:
            if self._thread is None and not self._closed:
                self._running = True
                self._thread = threading.Thread(target=self._run, name="midi-scheduler", daemon=True)
                self._thread.start()
        return self

    def close(self) -> None:
        """Stop the thread, drop what is queued and silence every sounding note (idempotent)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._running = False
        self._wake.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(2)
        with self._lock:
            self._channels |= self._ever  # belt and braces: a note-off lost on the way is covered too
            self.flush()
        atexit.unregister(self._atexit)

    def __enter__(self) -> Scheduler:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- scheduling ----------------------------------------------------------------------------------
    def schedule(self, deadline_ns: int, message: mido.Message | bytes | list[int]) -> None:
        """Queue ``message`` to be sent at monotonic time ``deadline_ns`` (at once if that has passed)."""
        self.schedule_many([(deadline_ns, message)])

    def schedule_many(self, items: Iterable[tuple[int, mido.Message | bytes | list[int]]]) -> None:
        """Queue several ``(deadline_ns, message)`` pairs (one buffer of the Conductor's output)."""
        entries = [(int(t), next(self._order), _as_message(m)) for t, m in items]
        with self._lock:
            if self._closed:
                return
            head = self._queue[0][0] if self._queue else None
            for entry in entries:
                heapq.heappush(self._queue, entry)
            if entries and (head is None or self._queue[0][0] < head):
                self._wake.set()  # an earlier deadline than the one being waited for

    def pending(self) -> int:
        """Messages queued and not yet sent."""
        with self._lock:
            queued = len(self._queue)
        return queued + (self.output.pending() if self._lead() else 0)

    def _lead(self) -> int:
        """How early the output wants its messages (0: at their deadlines, as a MIDI port does)."""
        return int(getattr(self.output, "lead_ns", 0) or 0)

    def sounding(self) -> set[tuple[int, int]]:
        """``(channel 0-15, note)`` of the notes sent on and not yet off."""
        with self._lock:
            return {key for key, count in self._sounding.items() if count > 0}

    # --- sending -------------------------------------------------------------------------------------
    def pump(self) -> int:
        """Send every message whose deadline has come; returns how many were sent."""
        sent = 0
        with self._lock:
            lead = self._lead()
            now = self.clock.now_ns() + lead
            while self._queue and self._queue[0][0] <= now:
                deadline, _, message = heapq.heappop(self._queue)
                self._send(message, deadline, timed=lead > 0)
                sent += 1
        return sent

    def _send(self, message: mido.Message, deadline: int | None = None, timed: bool = False) -> None:
        self._track(message)
        if timed:
            self.output.send_at(deadline, message)  # type: ignore[attr-defined]
        else:
            self.output.send(message)
        if self.on_sent is not None and deadline is not None:
            self.on_sent(deadline, self.clock.now_ns(), message)

    def _track(self, message: mido.Message) -> None:
        if message.type == "note_on" and message.velocity > 0:
            self._sounding[(message.channel, message.note)] += 1
            self._channels.add(message.channel)
            self._ever.add(message.channel)
        elif message.type in ("note_on", "note_off"):
            key = (message.channel, message.note)
            if self._sounding[key] > 0:
                self._sounding[key] -= 1
            if self._sounding[key] == 0:
                del self._sounding[key]

    def _run(self) -> None:
        self.realtime = _try_realtime(self.realtime_priority)
        while True:
            self._wake.clear()
            with self._lock:
                if not self._running:
                    return
                head = self._queue[0][0] if self._queue else None
            if head is None:
                self._wake.wait()
            elif self.clock.sleep_until(head - self._lead(), self._wake):
                self.pump()

    # --- silencing -----------------------------------------------------------------------------------
    def flush(self, due_first: bool = False) -> None:
        """Drop every queued message, then silence: note-offs for sounding notes, CC 123 on used channels.

        Call it on stop, pause and locate; a later :meth:`schedule` starts afresh. ``due_first`` sends what
        is already due before dropping the rest: a sync output's late thread must not lose the clock pulses
        and quarter-frames of time that has passed, or a follower counting them stops behind the piece.
        """
        with self._lock:
            if due_first:
                self.pump()
            self._queue.clear()
            if self._lead():
                self.output.cancel()  # type: ignore[attr-defined]  # what it holds for later goes too
            self._silence()
        self._wake.set()

    def panic(self) -> None:
        """:meth:`flush`, then all-sound-off and all-notes-off on all 16 channels."""
        with self._lock:
            self.flush()
            for channel in range(16):
                for control in (ALL_SOUND_OFF, ALL_NOTES_OFF):
                    self._send(mido.Message("control_change", channel=channel, control=control, value=0))

    def _silence(self) -> None:
        for (channel, note), count in sorted(self._sounding.items()):
            for _ in range(count):
                self._send(mido.Message("note_off", channel=channel, note=note, velocity=0))
        for channel in sorted(self._channels):
            self._send(mido.Message("control_change", channel=channel, control=ALL_NOTES_OFF, value=0))
        self._sounding.clear()
        self._channels.clear()

    def port_lost(self, _name: str = "") -> None:
        """The output vanished: its notes went with it; drop them (and the queue) without sending."""
        with self._lock:
            self._queue.clear()
            self._sounding.clear()
        self._wake.set()

    def port_restored(self, _name: str = "") -> None:
        """The output is back: all-notes-off on every channel it may have been playing on."""
        with self._lock:
            channels, self._channels = self._channels, set()
            for channel in sorted(channels):
                self._send(mido.Message("control_change", channel=channel, control=ALL_NOTES_OFF, value=0))


def _try_realtime(priority: int | None) -> bool:
    """Ask for SCHED_FIFO for the calling thread, as JACK clients do; without the right, carry on as is."""
    if priority is None or not hasattr(os, "sched_setscheduler"):
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))  # 0: this thread (Linux)
    except (PermissionError, OSError):
        return False
    return True


def _close_at_exit(scheduler: Scheduler) -> Callable[[], None]:
    """An exit hook that silences ``scheduler`` if it is still open, without keeping it alive."""
    ref = weakref.ref(scheduler)

    def hook() -> None:
        live = ref()
        if live is not None:
            live.close()

    atexit.register(hook)
    return hook
