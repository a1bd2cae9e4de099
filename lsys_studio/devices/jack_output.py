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

What a missed JACK cycle does (measured on jackd2 1.9.21, dummy driver, a writer and a receiver client
logging every cycle): a MIDI port has ONE buffer; the receiver reads it when it runs, after the writer in
the same cycle. In JACK's default asynchronous mode the server does not wait for a late client: it starts
the next cycle (after a timeout, "client was not finished"), and then (a) the writer may be run twice at
once, for the same cycle or for two cycles in a row, before the receiver gets the CPU: the second run's
clear_buffer wipes what the first wrote (lost at the receiver); (b) the receiver may be run twice for one
cycle and read the same buffer twice (a duplicate); (c) a receiver that is late by a whole cycle (a Python
receiver's garbage collection did it) is overtaken and reads only the newer buffer. Nothing in JACK tells
the writer whether the receiver read its buffer. So this writer leaves a re-run cycle's buffer as it
is (a), and never drops or reorders a message (a message whose cycle JACK skipped goes at the first frame
of the next cycle it gets); (b) and (c) are the receiver's and JACK's. In synchronous mode (``jackd -S``),
where the server waits for the whole graph before the next cycle, a late client makes the cycle late and
nothing is lost (measured with two plain clients: 0 lost in 40 s where the asynchronous server lost 5 in
60 s). tests/devices/test_jack_delivery.py checks both; benchmarks/timing.py puts each loss down to the
writer (never written) or to JACK (written in a cycle the receiver never read). The writer's process
keeps its collector off the JACK thread's path (``gc.freeze``), libjack runs its process thread SCHED_FIFO
and its other threads (pipe reader, reporter, port watcher) ask for SCHED_FIFO 1, so none of them is
preempted while it holds the GIL the JACK thread waits for (:attr:`JackMidiOutput.scheduling` says what
they got).

:func:`open_midi_output` is where players choose an output: this one on JACK (``$LSYS_JACK_OUTPUT=rtmidi``
keeps rtmidi's), a :class:`MidiOutput` on ALSA.
"""

from __future__ import annotations

import array
import gc
import json
import os
import struct
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Callable

import rtmidi

from lsys_studio.devices.midi_ports import (
    _LIBJACK_NOISE,
    _WHAT_TO_DO,
    CLIENT_NAME,
    MidiOutput,
    _held_stderr,
    _stderr_lock,
    midi_api,
    resolve_port,
)
from lsys_studio.errors import MidiPortError
from lsys_studio.midi.scheduler import _try_realtime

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
MAX_NOTED = 1_000_000  # messages whose cycle is kept for cycle_report() (4-8 MB at most)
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


def _policy() -> str:
    """The calling thread's scheduling, e.g. "SCHED_FIFO 5" (libjack makes its process thread real-time)."""
    policy = os.sched_getscheduler(0)
    name = {os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR"}.get(policy, "normal")
    return f"{name} {os.sched_getparam(0).sched_priority}" if name != "normal" else name


def _is_off(data: bytes) -> bool:
    status = data[0] & 0xF0 if data else 0
    return status == 0x80 or (status == 0x90 and len(data) > 2 and data[2] == 0)


class RingWriter:
    """The JACK client of :class:`JackMidiOutput`'s process: a MIDI output port that writes each message at its
    deadline's frame (module docstring). In-process it needs the GIL in every JACK cycle, so it runs alone in a
    process of its own (``python -m lsys_studio.devices.jack_output``).

    Named: our port ``LSys Studio:out`` is connected to ``name`` (resolved as :func:`resolve_port` does),
    watched and re-connected when it returns (``on_lost``/``on_restored``, as a MidiOutput). Virtual: the
    port ``LSys Studio:LSys Studio`` for others to connect to.
    """

    def __init__(self, name: str | None = None, *, virtual: bool = False, client_name: str = CLIENT_NAME,
                 on_lost: Callable[[str], None] | None = None, on_restored: Callable[[str], None] | None = None,
                 watch_interval_s: float = 0.5, lead_ns: int = LEAD_NS, log_cycles: bool = False) -> None:
        if (name is None) == (not virtual):
            raise MidiPortError("give a port name, or virtual=True for a virtual port")
        if jack is None:
            raise MidiPortError(f"frame-accurate JACK output needs libjack: {_IMPORT_PROBLEM}")
        self.lead_ns = lead_ns
        self.log_cycles = log_cycles  # keep every cycle run and each message's cycle (cycle_report; benchmarks)
        self.virtual = virtual
        self.on_lost, self.on_restored = on_lost, on_restored
        self.dropped = 0  # messages given up because the ring stayed full (JACK stopped processing)
        self.retriggered = self.skipped = 0  # cycles JACK ran us twice for, cycles it never ran us for
        self.jack_thread: str | None = None  # the process callback thread's scheduling, seen in its first cycle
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
                raise MidiPortError(f"cannot reach the JACK MIDI system: {_WHAT_TO_DO[rtmidi.API_UNIX_JACK]} "
                                    "(rendering to files works without it)") from err
        try:
            self._ns_per_frame = 1e9 / self._client.samplerate
            self._ring = jack.RingBuffer(RING_BYTES)
            try:
                self._ring.mlock()
            except jack.JackError:
                pass  # not locked in memory: still correct, only a page fault could delay a cycle
            self._next: tuple[int, int, int, bytes] | None = None  # a record read, not yet due
            self._last_lft: int | None = None  # the frame time of the last cycle we were run for
            self._written_in = array.array("L")  # the cycle (frame time) each message was written in (log_cycles)
            self._ran = array.array("L")  # every cycle we were run for, twice if run twice (log_cycles)
            self._period = self._client.blocksize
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
        """JACK's process callback: write this cycle's messages at their frames (reads the ring only).

        After a missed cycle JACK may run a late client twice for one cycle, and a MIDI port has one buffer that
        the receiver reads when it runs next (module docstring, "What a missed JACK cycle does"): a call for a
        cycle already written leaves its buffer as it is (clearing it lost what the receiver had not read yet).
        """
        client = self._client
        lft = client.last_frame_time
        previous = self._last_lft
        if previous is None:
            self.jack_thread = _policy()
        if self.log_cycles and len(self._ran) < MAX_NOTED:
            self._ran.append(lft)
        if previous is not None:
            step = (lft - previous) & 0xFFFFFFFF
            if step == 0:
                self.retriggered += 1  # the same cycle again: its buffer was written, the receiver may not
                return  # have read it yet; clearing it would lose what it holds
            if frames < step < 1 << 31:
                self.skipped += step // frames - 1  # cycles JACK never ran us for
        self._last_lft = lft
        port = self._port
        port.clear_buffer()
        ring = self._ring
        record = self._next
        if record is None and ring.read_space < _HEADER.size:
            return
        nspf = self._ns_per_frame
        start = time.monotonic_ns() - round(client.frames_since_cycle_start * nspf)
        end = start + frames * nspf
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
            epoch = self._epoch & 0xFF  # afresh: a cancel in another thread during this cycle is seen now, and a
            stale = rec_epoch != epoch  # record written after it is current (not mistaken for an old epoch)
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
            if self.log_cycles and len(self._written_in) < MAX_NOTED:
                self._written_in.append(lft)  # the cycle each message went out in, for cycle_report()
        self._next = record

    def cycle_report(self) -> dict:
        """What JACK did to this writer's cycles: how many it ran twice, how many it never ran us for; with
        ``log_cycles`` also every cycle run (JACK frame times) and the cycle each message was written in."""
        report = {"retriggered": self.retriggered, "skipped": self.skipped, "written": self._consumed,
                  "period": self._period}
        if self.log_cycles:
            report.update(ran=list(self._ran), written_in=list(self._written_in))
        return report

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

    def cancel(self, at_ns: int | None = None) -> None:
        """Make everything in the ring stale: what was due by ``at_ns`` (default now) and every note-off go out
        at once (as a port that sends at the deadline would have sent them), the rest is dropped."""
        with self._write_lock:
            self._cancelled_at[self._epoch & 0xFF] = time.monotonic_ns() if at_ns is None else at_ns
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
        _try_realtime(PIPE_PRIORITY)  # it takes the GIL: never preempted holding it (see _writer_main)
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



# --- the process of its own ------------------------------------------------------------------------------
# JACK-Client runs the process callback in Python: each JACK cycle it must take the GIL. In the studio the GUI,
# the engine, the Conductor and the scheduler keep the GIL busy (it changes hands every 5 ms), so the callback
# missed whole cycles (1.33 ms at 64 frames) and JACK lost what it wrote in them: the notes "lost at the range
# end" were lost in cycles missed while the studio redrew and re-rendered. The ring writer therefore runs in a
# process whose only other thread waits on a pipe, and JackMidiOutput is that process's face.

_CMD = struct.Struct("<cq")  # b"R" + deadline ns (0: now) then a u16 length and the bytes, or b"C" + cancel time
_LEN = struct.Struct("<H")
PIPE_PRIORITY = 1  # SCHED_FIFO priority of the writer's pipe reader: as the scheduler's, below JACK's thread
START_S = 20.0  # how long opening the port (starting the writer process) may take


class JackMidiOutput:
    """A frame-accurate JACK MIDI output (module docstring), written by a process of its own (:class:`RingWriter`).

    Named: our port ``LSys Studio:out`` is connected to ``name`` (resolved as :func:`resolve_port` does), watched
    and re-connected when it returns (``on_lost``/``on_restored``, as a MidiOutput). Virtual: the port
    ``LSys Studio:LSys Studio`` for others to connect to. A :class:`~lsys_studio.midi.scheduler.TimedSender`.
    """

    def __init__(self, name: str | None = None, *, virtual: bool = False, client_name: str = CLIENT_NAME,
                 on_lost: Callable[[str], None] | None = None, on_restored: Callable[[str], None] | None = None,
                 watch_interval_s: float = 0.5, lead_ns: int = LEAD_NS, log_cycles: bool = False) -> None:
        if (name is None) == (not virtual):
            raise MidiPortError("give a port name, or virtual=True for a virtual port")
        if jack is None:
            raise MidiPortError(f"frame-accurate JACK output needs libjack: {_IMPORT_PROBLEM}")
        self.lead_ns, self.virtual = lead_ns, virtual
        self.on_lost, self.on_restored = on_lost, on_restored
        self.dropped = 0  # messages the writer gave up because its ring stayed full (JACK stopped processing)
        self.scheduling: dict[str, str] = {}  # the writer's threads: "jack" (process callback), "pipe", "reporter"
        self.cycles: dict | None = None  # after close(): RingWriter.cycle_report() (what JACK did to the cycles)
        self._written = 0  # records sent to the writer
        self._consumed = 0  # records the writer has written to JACK (as it last said)
        self._lock = threading.Lock()
        self._closed = False
        self.connected = False
        root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p))
        args = json.dumps({"name": name, "virtual": virtual, "client_name": client_name,
                           "watch_interval_s": watch_interval_s, "log_cycles": log_cycles})
        self._proc = subprocess.Popen([sys.executable, "-m", "lsys_studio.devices.jack_output", args],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, bufsize=0)
        assert self._proc.stdin is not None and self._proc.stdout is not None
        self._pipe = self._proc.stdin
        self._ready = threading.Event()
        self._problem: str | None = None
        self.name = ""
        self._reader = threading.Thread(target=self._read, args=(self._proc.stdout,), daemon=True,
                                        name="jack-output reader")
        self._reader.start()
        if not self._ready.wait(START_S) or self._problem is not None:
            problem = self._problem or f"the JACK output process did not start within {START_S:g} s"
            self._shut(wait_s=2)
            raise MidiPortError(problem)

    # --- what the writer process says ------------------------------------------------------------------
    def _read(self, stream) -> None:
        for raw in stream:
            word, _, rest = raw.decode("utf-8", "replace").rstrip("\n").partition(" ")
            if word == "ready":
                self.name, self.connected = rest, True
                self._ready.set()
            elif word == "error":
                self._problem = rest.replace("\\n", "\n")
                self._ready.set()
            elif word == "consumed":
                self._consumed = int(rest)
            elif word == "dropped":
                self.dropped = int(rest)
            elif word == "scheduling":
                key, _, value = rest.partition("=")
                self.scheduling[key] = value
            elif word == "cycles":
                self.cycles = json.loads(rest)
            elif word in ("lost", "restored"):
                self.connected = word == "restored"
                callback = self.on_restored if self.connected else self.on_lost
                if callback is not None:
                    try:
                        callback(self.name)
                    except Exception:  # noqa: BLE001 - a failing observer must not stop the output
                        traceback.print_exc()
        self.connected = False
        self._ready.set()  # the process ended (before it was ready: _problem or the timeout says why)

    # --- the sending side (scheduler thread) -----------------------------------------------------------
    def send_at(self, deadline_ns: int | None, message: object) -> bool:
        """Hand ``message`` to the writer, to be written at monotonic ``deadline_ns`` (None: at once)."""
        data = bytes(message.bytes() if hasattr(message, "bytes") else message)  # type: ignore[union-attr]
        if not data or len(data) > 0xFFFF:
            return False
        with self._lock:
            if self._closed or not self.connected:
                return False  # a lost target: dropped, as a MidiOutput drops it (the scheduler is told)
            try:
                self._pipe.write(_CMD.pack(b"R", max(0, int(deadline_ns or 0))) + _LEN.pack(len(data)) + data)
            except (BrokenPipeError, ValueError, OSError):
                self.connected = False
                return False
            self._written += 1
        return True

    def send(self, message: object) -> bool:
        """Send ``message`` now: written at the start of the next cycle, after what the writer holds."""
        return self.send_at(None, message)

    def pending(self) -> int:
        """Messages handed over and not yet written to JACK."""
        return 0 if self._proc.poll() is not None else max(0, self._written - self._consumed - self.dropped)

    def cancel(self) -> None:
        """What the writer holds becomes stale: what was due by now and every note-off go out at once, the
        rest is dropped (as :meth:`RingWriter.cancel`, stamped with the time of this call)."""
        with self._lock:
            if not self._closed:
                try:
                    self._pipe.write(_CMD.pack(b"C", time.monotonic_ns()))
                except (BrokenPipeError, ValueError, OSError):
                    self.connected = False

    def check(self) -> bool:
        """Whether the target port is connected (the writer process watches it)."""
        return self.connected

    def close(self) -> None:
        """Let the writer empty its ring (bounded), then leave JACK (idempotent; waits)."""
        if self._closed:
            return
        self._shut(wait_s=DRAIN_S + 3)

    def _shut(self, wait_s: float) -> None:
        with self._lock:
            self._closed = True
            try:
                self._pipe.close()  # end of input: the writer drains, closes its client and exits
            except OSError:
                pass
        try:
            self._proc.wait(wait_s)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait(5)
        self._reader.join(2)
        self.connected = False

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


def _writer_main(argv: list[str]) -> int:
    """The writer process: a RingWriter fed from stdin; says ready/error, what it consumed, lost/restored."""
    sys.setswitchinterval(0.0002)  # the GIL changes hands at once when the JACK callback asks for it
    out = sys.stdout.buffer
    say_lock = threading.Lock()

    def say(line: str) -> None:
        with say_lock:
            try:
                out.write((line + "\n").encode())
                out.flush()
            except (BrokenPipeError, OSError):
                pass

    options = json.loads(argv[0])
    try:
        writer = RingWriter(options["name"], virtual=options["virtual"], client_name=options["client_name"],
                            watch_interval_s=options["watch_interval_s"], log_cycles=options["log_cycles"],
                            on_lost=lambda _n: say("lost"), on_restored=lambda _n: say("restored"))
    except MidiPortError as exc:
        say("error " + str(exc).replace("\n", "\\n"))
        return 1
    pipe_realtime = _try_realtime(PIPE_PRIORITY)  # the hand-over from the pipe to the ring runs before busy work
    gc.freeze()  # what exists now is never scanned again: a collection in a JACK cycle stays microseconds long
    say(f"ready {writer.name}")
    say(f"scheduling pipe={'SCHED_FIFO ' + str(PIPE_PRIORITY) if pipe_realtime else 'normal'}")
    done = threading.Event()

    def report() -> None:
        # every thread that can hold the GIL runs SCHED_FIFO where allowed: one preempted by a busy normal
        # process while holding the GIL would keep the JACK thread waiting for it (a priority inversion)
        say(f"scheduling reporter={'SCHED_FIFO ' + str(PIPE_PRIORITY) if _try_realtime(PIPE_PRIORITY) else 'normal'}")
        told, said_thread = (-1, -1), False
        while not done.wait(0.005):
            now = (writer._consumed, writer.dropped)
            if writer.jack_thread is not None and not said_thread:
                say(f"scheduling jack={writer.jack_thread}")
                said_thread = True
            if now != told:
                if now[1] != told[1]:
                    say(f"dropped {now[1]}")
                say(f"consumed {now[0]}")
                told = now

    reporter = threading.Thread(target=report, daemon=True)
    reporter.start()
    stdin = sys.stdin.buffer
    try:
        while True:
            head = stdin.read(_CMD.size)
            if len(head) < _CMD.size:
                break  # the owner closed us (or died)
            kind, value = _CMD.unpack(head)
            if kind == b"C":
                writer.cancel(value)
                continue
            size = stdin.read(_LEN.size)
            data = stdin.read(_LEN.unpack(size)[0]) if len(size) == _LEN.size else b""
            writer.send_at(value or None, data)
    finally:
        writer.close()
        done.set()
        reporter.join(1)
        say(f"consumed {writer._consumed}")
        say("cycles " + json.dumps(writer.cycle_report()))
    return 0


if __name__ == "__main__":
    sys.exit(_writer_main(sys.argv[1:]))
