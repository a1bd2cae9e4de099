"""MIDI ports through python-rtmidi: ALSA sequencer where it exists, JACK otherwise; named or virtual.

A port name is written as :func:`list_ports` prints it (for JACK ``client:port``); any part of it that
matches exactly one port is accepted. A named port that disappears is reported (``on_lost``) and
re-opened when it returns (``on_restored``); meanwhile output is dropped, never raised.
Messages are mido ``Message`` objects or raw bytes; input arrives as raw bytes with a monotonic
nanosecond stamp, which is what the MTC chaser and the clock follower want.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Iterable
from typing import Literal

import rtmidi

from lsys_studio.errors import MidiPortError

__all__ = [
    "CLIENT_NAME",
    "MidiInput",
    "MidiOutput",
    "MidiPortError",
    "list_ports",
    "midi_api",
    "midi_api_name",
    "resolve_port",
]

CLIENT_NAME = "LSys Studio"
GUARD_CLIENT = "SysEx guard"  # the JACK client of MidiInput's guard port (see MidiInput)
Direction = Literal["input", "output"]
_APIS = {"alsa": rtmidi.API_LINUX_ALSA, "jack": rtmidi.API_UNIX_JACK}


def midi_api() -> int:
    """rtmidi API: ``$LSYS_MIDI_API`` (alsa|jack) if set, else ALSA when /dev/snd/seq exists, else JACK."""
    wanted = os.environ.get("LSYS_MIDI_API", "").strip().lower()
    if wanted:
        if wanted not in _APIS:
            raise MidiPortError(f"LSYS_MIDI_API={wanted!r}: choose alsa or jack")
        return _APIS[wanted]
    return rtmidi.API_LINUX_ALSA if os.path.exists("/dev/snd/seq") else rtmidi.API_UNIX_JACK


def midi_api_name(api: int | None = None) -> str:
    """``"ALSA"`` or ``"JACK"`` (for messages and the CLI)."""
    return "ALSA" if (midi_api() if api is None else api) == rtmidi.API_LINUX_ALSA else "JACK"


_WHAT_TO_DO = {
    rtmidi.API_UNIX_JACK: "no JACK server is running: start one (QjackCtl, or `jackd -d alsa`) and connect a "
                          "synthesiser to LSys Studio's port, or use ALSA with LSYS_MIDI_API=alsa",
    rtmidi.API_LINUX_ALSA: "the ALSA sequencer (/dev/snd/seq) is not available: load the snd-seq module, or "
                           "use JACK with LSYS_MIDI_API=jack",
}
_LIBJACK_NOISE = ("Cannot connect to server", "JackShmReadWritePtr", "jack server is not running",
                  "Cannot open", "connect(2) call to", "attempt to connect to server failed")
_stderr_lock = threading.Lock()


def _client(direction: Direction, api: int, name: str) -> rtmidi.MidiIn | rtmidi.MidiOut:
    """An rtmidi client; when the MIDI system is missing, one message that says what to do (libjack's
    own lines about the server socket, printed straight to file descriptor 2, are held back)."""
    cls = rtmidi.MidiIn if direction == "input" else rtmidi.MidiOut
    with _stderr_lock, _held_stderr() as held:
        try:
            client = cls(api, name)
        except rtmidi.RtMidiError as err:  # no server, no sequencer
            held.drop(_LIBJACK_NOISE)
            raise MidiPortError(f"cannot reach the {midi_api_name(api)} MIDI system: "
                                f"{_WHAT_TO_DO[api]} (rendering to files works without it)") from err
    return client


class _held_stderr:  # noqa: N801 - used as a context manager, like contextlib's
    """Send file descriptor 2 to a temporary file for a moment, then write what came back out
    (less the lines :meth:`drop` names): C libraries print there directly."""

    def __enter__(self) -> _held_stderr:
        import tempfile

        self._drop: tuple[str, ...] = ()
        self._file = tempfile.TemporaryFile()
        try:
            self._saved = os.dup(2)
            os.dup2(self._file.fileno(), 2)
        except OSError:  # no descriptor 2 at all: nothing to hold
            self._saved = None
        return self

    def drop(self, prefixes: tuple[str, ...]) -> None:
        self._drop = prefixes

    def __exit__(self, *exc: object) -> None:
        if self._saved is None:
            self._file.close()
            return
        os.dup2(self._saved, 2)
        os.close(self._saved)
        self._file.seek(0)
        text = self._file.read().decode(errors="replace")
        self._file.close()
        kept = [line for line in text.splitlines(keepends=True) if not any(d in line for d in self._drop)]
        if kept:
            os.write(2, "".join(kept).encode())


def list_ports(direction: Direction = "output", api: int | None = None) -> list[str]:
    """Names of the ports one can send to (``output``) or receive from (``input``)."""
    api = midi_api() if api is None else api
    probe = _client(direction, api, f"{CLIENT_NAME} probe")
    try:
        return list(probe.get_ports())
    finally:
        probe.delete()


def resolve_port(name: str, available: Iterable[str], direction: Direction = "output") -> str:
    """The one port of ``available`` that is ``name``, or that contains it (case-insensitively)."""
    ports = list(available)
    if name in ports:
        return name
    matches = [p for p in ports if name.lower() in p.lower()]
    if len(matches) == 1:
        return matches[0]
    listing = "\n".join(f"  {p}" for p in ports) or "  (none)"
    if matches:
        raise MidiPortError(f"MIDI {direction} port {name!r} is ambiguous; it matches:\n"
                            + "\n".join(f"  {p}" for p in matches))
    raise MidiPortError(f"no MIDI {direction} port matches {name!r}; the {direction} ports are:\n{listing}")


class _Port:
    """Shared open / watch / re-open logic of inputs and outputs."""

    direction: Direction

    def __init__(self, name: str | None, virtual: bool, client_name: str, api: int | None,
                 on_lost: Callable[[str], None] | None, on_restored: Callable[[str], None] | None,
                 watch_interval_s: float) -> None:
        if (name is None) == (not virtual):
            raise MidiPortError("give a port name, or virtual=True for a virtual port")
        self.api = midi_api() if api is None else api
        self.client_name = client_name
        self.virtual = virtual
        self.on_lost, self.on_restored = on_lost, on_restored
        self._lock = threading.RLock()
        self._rt = _client(self.direction, self.api, client_name)
        self._closed = False
        self.connected = False
        try:
            if virtual:
                self.name = name or client_name
                self._rt.open_virtual_port(self.name)
                self._configure()
                self.connected = True
            else:
                assert name is not None
                self.name = resolve_port(name, self._rt.get_ports(), self.direction)
                self._open()
        except BaseException:
            self._rt.delete()  # leave no half-made client behind in the JACK graph
            raise
        self._stop = threading.Event()
        self._watcher: threading.Thread | None = None
        if not virtual and watch_interval_s > 0:
            self._watcher = threading.Thread(target=self._watch, args=(watch_interval_s,),
                                             name=f"midi-watch {self.name}", daemon=True)
            self._watcher.start()

    def _configure(self) -> None:
        """Set up a freshly opened port (rtmidi forgets the settings of a closed one)."""

    def _open(self) -> None:
        ports = self._rt.get_ports()
        if self.name not in ports:
            raise MidiPortError(f"MIDI {self.direction} port {self.name!r} is gone")
        try:
            self._rt.open_port(ports.index(self.name), "in" if self.direction == "input" else "out")
        except rtmidi.RtMidiError as err:
            raise MidiPortError(f"cannot open MIDI {self.direction} port {self.name!r}: {err}") from err
        self._configure()
        self.connected = True

    def check(self) -> bool:
        """Notice a named port that went away or came back (the watcher calls this); True if connected."""
        if self.virtual or self._closed:
            return self.connected
        with self._lock:
            try:
                present = self.name in self._rt.get_ports()
            except Exception:  # noqa: BLE001 - the MIDI system itself failed: treat as lost
                present = False
            if self.connected and not present:
                self.connected = False
                self._rt.close_port()
                callback = self.on_lost
            elif not self.connected and present:
                try:
                    self._open()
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
            self.check()

    def close(self) -> None:
        """Close the port and stop watching it (idempotent)."""
        if self._closed:
            return
        self._stop.set()
        if self._watcher is not None and self._watcher is not threading.current_thread():
            self._watcher.join(2)
        with self._lock:
            self._closed = True
            self.connected = False
            self._rt.close_port()
            self._rt.delete()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        kind = "virtual" if self.virtual else ("connected" if self.connected else "lost")
        return f"<{type(self).__name__} {self.name!r} {kind} ({midi_api_name(self.api)})>"


class MidiOutput(_Port):
    """An output to a named port (``MidiOutput("synth")``) or a virtual one (``MidiOutput(virtual=True)``)."""

    direction: Direction = "output"

    def __init__(self, name: str | None = None, *, virtual: bool = False, client_name: str = CLIENT_NAME,
                 api: int | None = None, on_lost: Callable[[str], None] | None = None,
                 on_restored: Callable[[str], None] | None = None, watch_interval_s: float = 0.5) -> None:
        super().__init__(name, virtual, client_name, api, on_lost, on_restored, watch_interval_s)

    def send(self, message: object) -> bool:
        """Send a mido ``Message`` or raw bytes now; False (message dropped) while the port is lost."""
        data = message.bytes() if hasattr(message, "bytes") else list(message)  # type: ignore[arg-type]
        with self._lock:
            if not self.connected:
                return False
            self._rt.send_message(data)
            return True


class MidiInput(_Port):
    """An input from a named or virtual port; ``callback(data: bytes, t_ns: int)`` runs on a reader thread.

    System-exclusive and timing messages are let through (rtmidi drops them by default), so MTC
    quarter-frames, full frames and MIDI clock arrive; active sensing is dropped.

    The reader polls rtmidi's queue rather than taking rtmidi's callback, so Python never runs (and
    waits for the GIL) inside JACK's real-time thread. Stamps come from rtmidi's own arrival times,
    taken in that thread, mapped onto the monotonic clock by the smallest offset seen (a late poll can
    only make a message look later): so they are as exact as JACK's cycle, whatever the poll delay.

    On JACK, rtmidi holds back every event that follows a SysEx event without its F7 (a broken device,
    random bytes) until some event ends in F7: one such event would blind the input for good. So a
    JACK input has a private guard port (client ``SysEx guard``) connected to it, which sends
    a lone F7 whenever nothing has arrived for ``GUARD_IDLE_S``: what rtmidi held back then comes out
    joined onto the broken SysEx, with no times of its own, and is dropped; a lone F7 is never delivered.
    """

    direction: Direction = "input"
    POLL_S = 0.001
    CLOCK_SLEW = 20e-6  # how fast (s/s) the offset between rtmidi's and the monotonic clock may grow
    GUARD_IDLE_S = 0.05  # silence after which the JACK guard ends a SysEx rtmidi may be holding open

    def __init__(self, name: str | None = None, *, callback: Callable[[bytes, int], None],
                 virtual: bool = False, client_name: str = CLIENT_NAME, api: int | None = None,
                 on_lost: Callable[[str], None] | None = None, on_restored: Callable[[str], None] | None = None,
                 watch_interval_s: float = 0.5, now_ns: Callable[[], int] = time.monotonic_ns) -> None:
        self.callback = callback
        self.now_ns = now_ns
        self._offset: int | None = None
        self._rt_ns = 0  # rtmidi's arrival time of the last message (sum of its deltas), ns
        api = midi_api() if api is None else api
        self._guard = _client("output", api, GUARD_CLIENT) if api == rtmidi.API_UNIX_JACK else None
        self._ports_before: set[str] = set()
        self._snapshot()
        try:
            super().__init__(name, virtual, client_name, api, on_lost, on_restored, watch_interval_s)
        except BaseException:
            if self._guard is not None:
                self._guard.delete()
            raise
        self._reader = threading.Thread(target=self._read, name=f"midi-in {self.name}", daemon=True)
        self._reader.start()

    def _snapshot(self) -> None:
        """The JACK input ports before ours is made: the one that is new afterwards is ours."""
        if self._guard is not None:
            self._ports_before = set(self._guard.get_ports())

    def _open(self) -> None:
        self._snapshot()
        super()._open()

    def _configure(self) -> None:
        self._rt.ignore_types(sysex=False, timing=False, active_sense=True)
        self._offset = None  # a re-opened port starts its delta times afresh
        self._connect_guard()

    def _connect_guard(self) -> None:
        """Connect the guard to the port just opened (found as the one new input port ending in its name)."""
        guard = self._guard
        if guard is None:
            return
        try:
            guard.close_port()
            ports = guard.get_ports()
            own = "in" if not self.virtual else self.name
            new = [p for p in ports if p not in self._ports_before and p.endswith(f":{own}")]
            if len(new) == 1:
                guard.open_port(ports.index(new[0]), "out")
        except rtmidi.RtMidiError:  # best effort: without the guard the input still works
            pass

    def _kick(self) -> None:
        """A lone F7 into our own port: ends a SysEx rtmidi holds open (nothing else sees it)."""
        guard = self._guard
        if guard is not None and guard.is_port_open():
            try:
                guard.send_message([0xF7])
            except (rtmidi.RtMidiError, ValueError):
                pass

    def _read(self) -> None:
        quiet_since = time.monotonic()
        while not self._stop.is_set():
            with self._lock:
                event = None if self._closed or not self.connected else self._rt.get_message()
            if event is None:
                now = time.monotonic()
                if now - quiet_since > self.GUARD_IDLE_S:
                    with self._lock:
                        if not self._closed:
                            self._kick()
                    quiet_since = now
                self._stop.wait(self.POLL_S)
                continue
            quiet_since = time.monotonic()
            data, delta = event
            t = self._stamp(self.now_ns(), delta)
            if data == [0xF7]:
                continue  # the guard's own F7
            if data and data[0] == 0xF0:
                # rtmidi may have joined several events into this SysEx; its delta is then only the last
                # one's, so its sum of deltas lost the span before: learn the offset afresh
                self._offset = None
                t = self._stamp(self.now_ns(), 0.0)
                if _held_back(data):
                    continue  # events joined onto a broken SysEx: their own times are lost
            try:
                self.callback(bytes(data), t)
            except Exception:  # noqa: BLE001 - a failing handler must not stop the input
                import traceback

                traceback.print_exc()

    def _stamp(self, now: int, delta_s: float) -> int:
        step = round(delta_s * 1e9)
        self._rt_ns += step
        seen = now - self._rt_ns
        if self._offset is None:
            self._offset = seen
        else:
            self._offset = min(self._offset + round(step * self.CLOCK_SLEW), seen)
        return self._rt_ns + self._offset

    def close(self) -> None:
        super().close()
        if self._reader is not threading.current_thread():
            self._reader.join(2)
        if self._guard is not None:
            guard, self._guard = self._guard, None
            guard.close_port()
            guard.delete()


def _held_back(data: list[int]) -> bool:
    """A SysEx with other messages' status bytes inside: rtmidi's JACK input joined the events after an
    unterminated SysEx onto it (a SysEx itself holds only data bytes and real-time bytes)."""
    return bool(data) and data[0] == 0xF0 and any(0x80 <= b < 0xF8 for b in data[1:-1])
