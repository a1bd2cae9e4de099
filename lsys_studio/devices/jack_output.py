"""Frame-accurate MIDI output on JACK: each message is written at its own frame offset inside the JACK period.

rtmidi's JACK output (:class:`~lsys_studio.devices.midi_ports.MidiOutput`) queues a message when it is
sent and JACK writes it at the start of the next cycle, so its error is bound to the period. This output
is a :class:`~lsys_studio.midi.scheduler.TimedSender`: the scheduler hands each message over ``lead_ns``
before its deadline (:meth:`JackMidiOutput.send_at`); it goes, with its deadline, into a preallocated
lock-free JACK ring buffer, and JACK-Client's process callback reads the ring and writes every message
that falls inside the cycle at the frame where its deadline falls (the cycle's start on the monotonic
clock is taken afresh each cycle, so nothing drifts). The callback takes no lock and builds no queue.

Nothing is lost or reordered: the ring is first in, first out, a full ring makes the writer wait (bounded),
and a message whose deadline has passed is written at once, after the ones before it. :meth:`cancel`
(stop, pause, locate) makes everything already in the ring stale: stale note-offs, and what was due
before the cancel, still go out at once (so no note started from the ring can hang, and nothing due
before a stop is lost); everything else stale is dropped.

:func:`open_midi_output` is where players choose an output: this one on JACK (``$LSYS_JACK_OUTPUT=rtmidi``
keeps rtmidi's), a :class:`MidiOutput` on ALSA.
"""

from __future__ import annotations

import os
import struct
import threading
import time
from collections.abc import Callable

import rtmidi

from lsys_studio.devices.midi_ports import (
    _LIBJACK_NOISE,
    CLIENT_NAME,
    MidiOutput,
    _held_stderr,
    _stderr_lock,
    midi_api,
    resolve_port,
)
from lsys_studio.errors import MidiPortError

try:
    import jack
except (ImportError, OSError) as _err:  # JACK-Client without libjack on this machine
    jack = None
    _IMPORT_PROBLEM = str(_err)
else:
    _IMPORT_PROBLEM = ""

__all__ = ["LEAD_NS", "JackMidiOutput", "frame_accurate", "open_midi_output"]

LEAD_NS = 50_000_000  # messages reach the ring this long before their deadline (absorbs scheduler lateness)
RING_BYTES = 1 << 18  # 256 KiB: about 16 000 short messages, far more than LEAD_NS ever holds
FULL_WAIT_S = 2.0  # how long a writer waits for room in a full ring before it gives up (JACK stopped)
DRAIN_S = 0.5  # how long close() lets the ring empty (the note-offs of a flush) before it leaves JACK
_HEADER = struct.Struct("<qBBH")  # deadline ns (0: now), epoch (mod 256), 1 if a note-off, length
_OFF = 1


def frame_accurate(api: int | None = None) -> bool:
    """Whether outputs are frame-accurate JACK outputs: on JACK, unless ``$LSYS_JACK_OUTPUT=rtmidi``."""
    api = midi_api() if api is None else api
    wanted = os.environ.get("LSYS_JACK_OUTPUT", "").strip().lower()
    if wanted not in ("", "frames", "rtmidi"):
        raise MidiPortError(f"LSYS_JACK_OUTPUT={wanted!r}: choose frames or rtmidi")
    return api == rtmidi.API_UNIX_JACK and wanted != "rtmidi" and jack is not None


def open_midi_output(name: str | None = None, *, virtual: bool = False):
    """The output players use for port ``name`` (or a virtual one): frame-accurate on JACK, rtmidi on ALSA."""
    if frame_accurate():
        return JackMidiOutput(name, virtual=virtual)
    return MidiOutput(name, virtual=virtual)


def _is_off(data: bytes) -> bool:
    status = data[0] & 0xF0 if data else 0
    return status == 0x80 or (status == 0x90 and len(data) > 2 and data[2] == 0)


class JackMidiOutput:
    """A JACK MIDI output port that writes each message at its deadline's frame (module docstring).

    Named: our port ``LSys Studio:out`` is connected to ``name`` (resolved as :func:`resolve_port` does),
    watched and re-connected when it returns (``on_lost``/``on_restored``, as a MidiOutput). Virtual: the
    port ``LSys Studio:LSys Studio`` for others to connect to.
    """

    def __init__(self, name: str | None = None, *, virtual: bool = False, client_name: str = CLIENT_NAME,
                 on_lost: Callable[[str], None] | None = None, on_restored: Callable[[str], None] | None = None,
                 watch_interval_s: float = 0.5, lead_ns: int = LEAD_NS) -> None:
        if (name is None) == (not virtual):
            raise MidiPortError("give a port name, or virtual=True for a virtual port")
        if jack is None:
            raise MidiPortError(f"frame-accurate JACK output needs libjack: {_IMPORT_PROBLEM}")
        self.lead_ns = lead_ns
        self.virtual = virtual
        self.on_lost, self.on_restored = on_lost, on_restored
        self.dropped = 0  # messages given up because the ring stayed full (JACK stopped processing)
        self._written = 0  # records put in the ring (writer side)
        self._consumed = 0  # records taken out of it (process callback)
        self._epoch = 0  # raised by cancel(): records of an older epoch are stale
        self._cancelled_at = [0] * 256  # per epoch (mod 256): when it was cancelled (monotonic ns)
        self._write_lock = threading.Lock()  # writers only; the process callback never takes a lock
        self._closed = False
        self.connected = False
        with _stderr_lock, _held_stderr() as held:
            try:
                self._client = jack.Client(client_name, no_start_server=True)
            except jack.JackError as err:
                held.drop(_LIBJACK_NOISE)
                raise MidiPortError("cannot reach the JACK MIDI system: no JACK server is running: start one "
                                    "(QjackCtl, or `jackd -d alsa`), or use ALSA with LSYS_MIDI_API=alsa "
                                    "(rendering to files works without it)") from err
        try:
            self._ns_per_frame = 1e9 / self._client.samplerate
            self._ring = jack.RingBuffer(RING_BYTES)
            try:
                self._ring.mlock()
            except jack.JackError:
                pass  # not locked in memory: still correct, only a page fault could delay a cycle
            self._next: tuple[int, int, int, bytes] | None = None  # a record read, not yet due
            self._port = self._client.midi_outports.register(name or client_name if virtual else "out")
            self._client.set_process_callback(self._process)
            self._client.activate()
            if virtual:
                self.name = f"{self._client.name}:{self._port.shortname}"
                self.connected = True
            else:
                assert name is not None
                self.name = resolve_port(name, self._targets(), "output")
                self._connect()
        except BaseException:
            self._client.close()
            raise
        self._stop = threading.Event()
        self._watcher: threading.Thread | None = None
        if not virtual and watch_interval_s > 0:
            self._watcher = threading.Thread(target=self._watch, args=(watch_interval_s,),
                                             name=f"jack-watch {self.name}", daemon=True)
            self._watcher.start()

    # --- the real-time side ---------------------------------------------------------------------------
    def _process(self, frames: int) -> None:
        """JACK's process callback: write this cycle's messages at their frames (reads the ring only)."""
        port = self._port
        port.clear_buffer()
        ring = self._ring
        record = self._next
        if record is None and ring.read_space < _HEADER.size:
            return
        nspf = self._ns_per_frame
        start = time.monotonic_ns() - round(self._client.frames_since_cycle_start * nspf)
        end = start + frames * nspf
        epoch = self._epoch & 0xFF
        last = 0  # JACK wants a cycle's events in time order
        while True:
            if record is None:
                space = ring.read_space
                if space < _HEADER.size:
                    break
                deadline, rec_epoch, flags, length = _HEADER.unpack(ring.peek(_HEADER.size))
                if space < _HEADER.size + length:
                    break  # the writer is mid-record (a write across the ring's end): next cycle
                data = ring.read(_HEADER.size + length)[_HEADER.size:]
                record = (deadline, rec_epoch, flags, data)
            deadline, rec_epoch, flags, data = record
            stale = rec_epoch != epoch
            if stale and not flags & _OFF and deadline > self._cancelled_at[rec_epoch]:
                record = None  # cancelled before its time: dropped
                self._consumed += 1
                continue
            if not stale and deadline >= end:
                break  # not due in this cycle
            if not stale and deadline > start:
                last = max(last, min(frames - 1, round((deadline - start) / nspf)))
            try:
                port.write_midi_event(last, data)
            except jack.JackError:
                break  # this cycle's buffer is full: it goes first in the next one
            record = None
            self._consumed += 1
        self._next = record

    # --- the sending side (scheduler thread) -----------------------------------------------------------
    def send_at(self, deadline_ns: int | None, message: object) -> bool:
        """Put ``message`` in the ring, to be written at monotonic ``deadline_ns`` (None: at once)."""
        data = bytes(message.bytes() if hasattr(message, "bytes") else message)  # type: ignore[union-attr]
        if not data or len(data) > 0xFFFF:
            return False
        record = _HEADER.pack(max(0, int(deadline_ns or 0)), self._epoch & 0xFF, _OFF if _is_off(data) else 0,
                              len(data)) + data
        give_up = time.monotonic() + FULL_WAIT_S
        with self._write_lock:
            if self._closed or not self.connected:
                return False  # a lost target: dropped, as a MidiOutput drops it (the scheduler is told)
            while self._ring.write_space < len(record):  # never drop for want of room while JACK runs
                if time.monotonic() > give_up:
                    self.dropped += 1
                    return False
                time.sleep(0.001)
            self._ring.write(record)
            self._written += 1
        return True

    def send(self, message: object) -> bool:
        """Send ``message`` now: written at the start of the next cycle, after what is in the ring."""
        return self.send_at(None, message)

    def pending(self) -> int:
        """Messages in the ring, not yet written to JACK."""
        return max(0, self._written - self._consumed)

    def cancel(self) -> None:
        """Make everything in the ring stale: what was due by now and every note-off go out at once (as a
        port that sends at the deadline would have sent them), the rest is dropped."""
        with self._write_lock:
            self._cancelled_at[self._epoch & 0xFF] = time.monotonic_ns()
            self._epoch += 1

    # --- the port --------------------------------------------------------------------------------------
    def _targets(self) -> list[str]:
        return [p.name for p in self._client.get_ports(is_midi=True, is_input=True)
                if not p.name.startswith(self._client.name + ":")]

    def _connect(self) -> None:
        try:
            if not self._port.is_connected_to(self.name):
                self._port.connect(self.name)
        except jack.JackError as err:
            raise MidiPortError(f"cannot connect to MIDI output port {self.name!r}: {err}") from err
        self.connected = True

    def check(self) -> bool:
        """Notice a target port that went away or came back (the watcher calls this); True if connected."""
        if self.virtual or self._closed:
            return self.connected
        present = self.name in self._targets()
        if self.connected and not present:
            self.connected = False
            callback = self.on_lost
        elif not self.connected and present:
            try:
                self._connect()
            except MidiPortError:
                return False
            callback = self.on_restored
        else:
            return self.connected
        if callback is not None:
            callback(self.name)
        return self.connected

    def _watch(self, interval_s: float) -> None:
        while not self._stop.wait(interval_s):
            try:
                self.check()
            except jack.JackError:  # the server itself went away
                self.connected = False

    def close(self) -> None:
        """Let the ring empty (bounded), then leave JACK (idempotent)."""
        if self._closed:
            return
        self._stop.set()
        if self._watcher is not None and self._watcher is not threading.current_thread():
            self._watcher.join(2)
        drained = time.monotonic() + DRAIN_S
        while self.pending() and time.monotonic() < drained:
            time.sleep(0.002)
        with self._write_lock:
            self._closed = True
        self.connected = False
        try:
            self._client.deactivate()
        except jack.JackError:
            pass
        self._client.close()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> JackMidiOutput:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        kind = "virtual" if self.virtual else ("connected" if self.connected else "lost")
        return f"<JackMidiOutput {self.name!r} {kind} (JACK, frame-accurate)>"
