"""A small stand-in for ``lsys_studio.timing.conductor.Conductor`` until that lands (same API).

It plays a Development through :class:`~lsys_studio.midi.scheduler.Scheduler` on a real port: a worker
thread takes intervals from a ticker (internal clock, MTC, MIDI clock or free run), advances the
development to each interval's end and schedules the events' messages at their absolute deadlines.
Transport calls only post a command and wake the worker, so they never block the caller.
"""

from __future__ import annotations

import queue
import threading
import time
from fractions import Fraction

import mido

from lsys_studio.midi.clock import ClockFollower
from lsys_studio.midi.mtc import MtcChaser
from lsys_studio.midi.scheduler import Scheduler
from lsys_studio.music.events import ChannelPressure, ControlChange, Note, PitchBend, ProgramChange
from lsys_studio.timing.tempo import TempoMap, as_fraction
from lsys_studio.timing.tickers import FreeRunTicker, MtcTicker, RealTimeTicker

__all__ = ["StandInConductor", "event_messages", "SYNC_SOURCES"]

SYNC_SOURCES = ("internal", "mtc", "clock", "free")
_STEP_BEATS = 1.0


def event_messages(event) -> list[tuple[float, mido.Message]]:
    """(beats, message) pairs that play one event live: a note gives its note-on and note-off."""
    ch = getattr(event, "channel", 1) - 1
    if isinstance(event, Note):
        return [(event.start_beats, mido.Message("note_on", channel=ch, note=event.pitch, velocity=event.velocity)),
                (event.end_beats, mido.Message("note_off", channel=ch, note=event.pitch,
                                               velocity=event.release_velocity))]
    if isinstance(event, ControlChange):
        return [(event.start_beats, mido.Message("control_change", channel=ch, control=event.controller,
                                                 value=event.value))]
    if isinstance(event, ProgramChange):
        return [(event.start_beats, mido.Message("program_change", channel=ch, program=event.program))]
    if isinstance(event, PitchBend):
        return [(event.start_beats, mido.Message("pitchwheel", channel=ch, pitch=event.value))]
    if isinstance(event, ChannelPressure):
        return [(event.start_beats, mido.Message("aftertouch", channel=ch, value=event.value))]
    return []


class _ClockChaser:
    """A MIDI clock follower seen as a chaser (state, seconds, speed), so MtcTicker can slave to it."""

    def __init__(self, follower: ClockFollower, tempo: TempoMap) -> None:
        self.follower, self.tempo = follower, tempo

    @property
    def epoch(self) -> int:
        return self.follower.epoch

    def position(self, t_ns: int | None = None):
        state, beats, bpm = self.follower.position(t_ns)
        if state != "playing":
            return "stopped", float(self.tempo.seconds_at(beats)), 0.0
        speed = (bpm or float(self.tempo.bpm_at(beats))) / float(self.tempo.bpm_at(beats))
        return "locked", float(self.tempo.seconds_at(beats)), speed


class StandInConductor:
    """Transport and sync for one Development; observers get ``notify(kind, payload)`` from the worker:
    ``"state"`` (state), ``"position"`` ((beats, seconds)), ``"events"`` (list), ``"load"`` (0..1+),
    ``"warning"``/``"error"`` (text)."""

    def __init__(self, development, *, ticker=None, output=None, tempo_map: TempoMap | None = None,
                 interval_s: float = 0.04, lookahead_s: float = 0.1) -> None:
        self.development = development
        self.tempo = tempo_map or TempoMap()
        self.interval_s = as_fraction(interval_s)
        self.lookahead_s = lookahead_s
        self.output = output
        self.scheduler = Scheduler(output).start() if output is not None else None
        self.observers: list = []
        self.sync_source = "internal"
        self.sync_port: str | None = None
        self.start_beats = 0.0
        self.end_beats: float | None = getattr(development, "end_beats", None)
        self._ticker = ticker
        self._input = None
        self._state = "stopped"
        self._playing = False  # transport: playing (or waiting for sync) vs stopped/paused
        self._position = Fraction(0)  # beats where the next interval starts
        self._load = 0.0
        self._commands: queue.SimpleQueue = queue.SimpleQueue()
        self._wake = threading.Event()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="conductor", daemon=True)
        self._thread.start()

    # ---- observers
    def add_observer(self, observer) -> None:
        self.observers.append(observer)

    def remove_observer(self, observer) -> None:
        if observer in self.observers:
            self.observers.remove(observer)

    def _notify(self, kind: str, payload) -> None:
        for obs in list(self.observers):
            try:
                obs.notify(kind, payload)
            except Exception:  # noqa: BLE001 - an observer must not stop the music
                pass

    # ---- transport (non-blocking: each posts a command)
    def play(self) -> None:
        self._post("play")

    def pause(self) -> None:
        self._post("pause")

    def stop(self) -> None:
        self._post("stop")

    def rewind(self) -> None:
        self._post("rewind")

    def step(self) -> None:
        self._post("step")

    def locate(self, beats: float) -> None:
        self._post("locate", float(beats))

    def set_sync(self, source: str, port: str | None = None) -> None:
        if source not in SYNC_SOURCES:
            raise ValueError(f"sync source must be one of {', '.join(SYNC_SOURCES)}, not {source!r}")
        self._post("sync", (source, port))

    def set_range(self, start_beats: float, end_beats: float | None) -> None:
        self._post("range", (float(start_beats), end_beats))

    def set_interval(self, seconds: float) -> None:
        self._post("interval", float(seconds))

    def set_tempo(self, bpm: float) -> None:
        self._post("tempo", float(bpm))

    @property
    def status(self) -> tuple[str, float, float, float]:
        beats = self._position
        return self._state, float(beats), float(self.tempo.seconds_at(beats)), self._load

    def perform(self, start: float, duration: float, real: bool = False) -> list:
        """Events of [start, start + duration) beats, developed offline (the same path as playing)."""
        self.development.reset()
        self.development.advance(start)
        return list(self.development.advance(start + duration))

    def close(self) -> None:
        """Stop the worker, silence every note and close the sync input (waits for the worker)."""
        if self._closed:
            return
        self._closed = True
        self._wake_worker()
        self._thread.join(3)
        if self.scheduler is not None:
            self.scheduler.close()
        self._close_input()

    # ---- worker
    def _post(self, name: str, arg=None) -> None:
        self._commands.put((name, arg))
        self._wake_worker()

    def _wake_worker(self) -> None:
        self._wake.set()
        stop = getattr(self._ticker, "stop", None)
        if stop is not None:
            stop()

    def _set_state(self, state: str) -> None:
        if state != self._state:
            self._state = state
            self._notify("state", state)

    def _position_changed(self) -> None:
        self._notify("position", (float(self._position), float(self.tempo.seconds_at(self._position))))

    def _run(self) -> None:
        while not self._closed:
            self._drain()
            if self._closed:
                break
            if not self._playing:
                self._wake.wait(0.5)
                self._wake.clear()
                continue
            try:
                self._tick()
            except Exception as exc:  # noqa: BLE001 - report, stop, keep the thread alive
                self._notify("error", f"playback stopped: {type(exc).__name__}: {exc}")
                self._halt("stopped")

    def _drain(self) -> None:
        while True:
            try:
                name, arg = self._commands.get_nowait()
            except queue.Empty:
                return
            getattr(self, f"_do_{name}")(arg)

    def _do_play(self, _arg) -> None:
        if self.end_beats is not None and self._position >= as_fraction(self.end_beats):
            self._seek(self.start_beats)
        self._playing = True
        self._new_ticker()
        self._set_state("playing" if self.sync_source in ("internal", "free") else "stopped")

    def _do_pause(self, _arg) -> None:
        self._halt("stopped")

    def _do_stop(self, _arg) -> None:
        self._halt("stopped")
        self._seek(self.start_beats)

    def _do_rewind(self, _arg) -> None:
        self._flush()
        self._seek(self.start_beats)
        if self._playing:
            self._new_ticker()

    def _do_step(self, _arg) -> None:
        self._halt("stopped")
        start = self._position
        end = start + as_fraction(_STEP_BEATS)
        now = time.monotonic_ns()
        self._schedule(self.development.advance(float(end)), lambda b: now + self.tempo.ns_at(b)
                       - self.tempo.ns_at(start))
        self._position = end
        self._position_changed()

    def _do_locate(self, beats: float) -> None:
        self._flush()
        self._seek(beats)
        if self._playing:
            self._new_ticker()

    def _do_sync(self, arg) -> None:
        source, port = arg
        self.sync_source, self.sync_port = source, port
        if self._playing:
            self._flush()
            self._new_ticker()
            self._set_state("playing" if source in ("internal", "free") else "stopped")

    def _do_range(self, arg) -> None:
        self.start_beats, self.end_beats = arg

    def _do_interval(self, seconds: float) -> None:
        self.interval_s = as_fraction(seconds)
        if self._ticker is not None:
            self._ticker.interval_s = self.interval_s

    def _do_tempo(self, bpm: float) -> None:
        self.tempo = TempoMap([(0, bpm)])
        if self._playing:
            self._new_ticker()

    def _halt(self, state: str) -> None:
        self._playing = False
        self._flush()
        self._set_state(state)

    def _flush(self) -> None:
        if self.scheduler is not None:
            self.scheduler.flush()

    def _seek(self, beats: float) -> None:
        """Re-develop from the start to ``beats`` (what playing through would have given)."""
        beats = max(0.0, float(beats))
        self.development.reset()
        if beats > 0:
            self.development.advance(beats)
        self._position = as_fraction(beats)
        self._position_changed()

    def _close_input(self) -> None:
        if self._input is not None:
            self._input.close()
            self._input = None

    def _new_ticker(self) -> None:
        self._close_input()
        start_s = self.tempo.seconds_at(self._position)
        source = self.sync_source
        if source == "internal":
            self._ticker = RealTimeTicker(start_s, self.interval_s, self.lookahead_s)
            self._ticker.start()
        elif source == "free":
            self._ticker = FreeRunTicker(start_s, self.interval_s)
        else:
            from lsys_studio.midi.ports import MidiInput, MidiPortError

            chaser = MtcChaser() if source == "mtc" else ClockFollower()
            try:
                self._input = (MidiInput(self.sync_port, callback=chaser.feed) if self.sync_port
                               else MidiInput(virtual=True, callback=chaser.feed, client_name="LSys Studio sync in"))
            except MidiPortError as exc:
                self._notify("error", f"sync input: {exc}")
            target = chaser if source == "mtc" else _ClockChaser(chaser, self.tempo)
            self._ticker = MtcTicker(target, interval_s=self.interval_s, lookahead_s=self.lookahead_s)

    def _tick(self) -> None:
        ticker = self._ticker
        tick = ticker.next_tick()
        if not self._commands.empty() or self._closed or not self._playing:
            return
        if tick.state == "stopped":
            if self.sync_source in ("mtc", "clock"):
                if self._state != "stopped":
                    self._flush()
                self._set_state("stopped")
                time.sleep(float(self.interval_s) / 4)
            return
        began = time.perf_counter()
        start_b = self.tempo.beats_at(tick.start_s)
        if tick.relocated or (self.sync_source in ("mtc", "clock") and abs(start_b - self._position) > 1e-9):
            self._flush()
            self._seek(float(start_b))
        end_b = self.tempo.beats_at(tick.end_s)
        stop_at = as_fraction(self.end_beats) if self.end_beats is not None else None
        if stop_at is not None and end_b >= stop_at:
            end_b = stop_at
        events = self.development.advance(float(end_b)) if end_b > self._position else []
        if tick.deadline_ns is None:
            now = time.monotonic_ns()
            self._schedule(events, lambda _b: now)
        else:
            self._schedule(events, lambda b: tick.real_ns(self.tempo.seconds_at(b)))
        self._position = max(self._position, end_b)
        self._set_state(tick.state if tick.state != "playing" or self.sync_source in ("internal", "free")
                        else "locked")
        spent = time.perf_counter() - began
        span = float(tick.end_s - tick.start_s) or float(self.interval_s)
        self._load = spent / span if span > 0 else 0.0
        if events:
            self._notify("events", events)
        self._position_changed()
        self._notify("load", self._load)
        if stop_at is not None and self._position >= stop_at:
            self._playing = False
            self._set_state("stopped")
            self._notify("end", float(stop_at))

    def _schedule(self, events, deadline) -> None:
        if self.scheduler is None or not events:
            return
        items = []
        for e in events:
            for beats, message in event_messages(e):
                items.append((deadline(beats), message))
        self.scheduler.schedule_many(items)
