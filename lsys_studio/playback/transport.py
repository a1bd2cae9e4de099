"""The transport half of the Conductor (thesis 9.6.1.6, 9.6.2): stop, rewind, play, pause, step, locate and
the sync source, as commands.

A call from any thread (the GUI's, the CLI's) only posts a command and wakes the worker; the worker thread,
which alone touches the development, handles the commands one at a time between intervals. Every command
that moves or stops the music first silences it (the scheduler's note-offs, then all-notes-off), so no
note is ever left hanging. :class:`~lsys_studio.playback.conductor.Conductor` builds on this class.
"""

from __future__ import annotations

import queue
import threading
import traceback
from fractions import Fraction

from lsys_studio.errors import MidiPortError, UsageError
from lsys_studio.playback.buffer import Buffer
from lsys_studio.playback.tevents import as_offset
from lsys_studio.timing.smpte import Timecode
from lsys_studio.timing.tempo import Number, TempoMap, as_fraction
from lsys_studio.timing.tickers import FreeRunTicker, MtcTicker, RealTimeTicker

__all__ = ["CHASING", "STEP_BEATS", "SYNC_SOURCES", "Transport"]

SYNC_SOURCES = ("internal", "mtc", "clock", "link", "free")
CHASING = ("mtc", "clock", "link")  # followed through the MTC-slaved ticker
STEP_BEATS = 1  # what ``step()`` plays
_STEP_LEAD_NS = 5_000_000


class Transport:
    """Posted transport commands and the worker that runs them (state lives in the Conductor)."""

    _commands: queue.SimpleQueue
    _wake: threading.Event
    _rests: threading.Event

    # --- transport: post a command, wake the worker -------------------------------------------------------
    def play(self) -> None:
        self._post("play", interrupt=False)

    def pause(self) -> None:
        self._post("pause")

    def stop(self) -> None:
        self._post("stop")

    def rewind(self) -> None:
        self._post("rewind")

    def step(self, beats: Number = STEP_BEATS) -> None:
        self._post("step", as_fraction(beats))

    def locate(self, beats: Number) -> None:
        self._post("locate", as_fraction(beats))

    def locate_seconds(self, seconds: Number) -> None:
        self._post("locate_s", as_fraction(seconds))

    def set_sync(self, source: str, port: str | None = None) -> None:
        if source not in SYNC_SOURCES:
            raise UsageError(f"sync source must be one of {', '.join(SYNC_SOURCES)}, not {source!r}")
        if source != "internal" and self.links.mtc is not None:
            raise UsageError(f"MTC out runs on the internal clock: cannot send it with sync {source!r}")
        if source == "clock" and self.links.clock is not None:
            raise UsageError("cannot follow MIDI clock while sending it (--clock-out): choose one")
        self._post("sync", (source, port))

    def set_range(self, start_beats: Number, end_beats: Number | None, *, seconds: bool = False) -> None:
        """Play from ``start_beats`` to ``end_beats`` (None: the end); with ``seconds`` both are seconds."""
        end = None if end_beats is None else as_fraction(end_beats)
        self._post("range", (as_fraction(start_beats), end, seconds), interrupt=False)

    def set_interval(self, seconds: Number) -> None:
        self._post("interval", as_fraction(seconds), interrupt=False)

    def set_tempo(self, bpm: Number | None) -> None:
        """A fixed tempo for the main development (None: follow its own tempo events)."""
        self._post("tempo", None if bpm is None else as_fraction(bpm))

    def set_start_timecode(self, start: Timecode | str | Number) -> None:
        self._post("start_tc", as_offset(start, self.mtc_rate))

    def _post(self, name: str, arg=None, interrupt: bool = True) -> None:
        if self._closed:
            return
        self._rests.clear()
        self._commands.put((name, arg))
        self._ensure_worker()
        self._wake.set()
        if interrupt:
            stop = getattr(self._ticker, "stop", None)
            if stop is not None:
                stop()

    def sync(self, timeout: float | None = 5.0) -> bool:
        """Wait until the worker has handled every command posted so far."""
        done = threading.Event()
        self._post("barrier", done, interrupt=False)
        return done.wait(timeout)

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the transport rests (the piece or range ended, or it was stopped); False on timeout."""
        return self._rests.wait(timeout)

    # --- the worker ----------------------------------------------------------------------------------------
    def _ensure_worker(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="conductor", daemon=True)
            self._thread.start()

    def _run(self) -> None:
        while True:
            self._drain_commands()
            if self._closed:
                break
            if not self._playing:
                self._rests.set()
                if not self._indexed and self._commands.empty():
                    with self._lock:
                        self._indexed = self.root.prepare(budget_s=0.05)
                    continue
                self._wake.wait(0.5)
                self._wake.clear()
                continue
            try:
                self._tick()
            except Exception as exc:  # noqa: BLE001 - report, stop, keep the thread alive

                traceback.print_exc()
                self._notify("error", f"playback stopped: {type(exc).__name__}: {exc}")
                self._halt()
        self._halt()

    def _drain_commands(self) -> None:
        while True:
            try:
                name, arg = self._commands.get_nowait()
            except queue.Empty:
                return
            try:
                with self._lock:
                    getattr(self, f"_do_{name}")(arg)
            except Exception as exc:  # noqa: BLE001 - a bad command is reported, never kills the worker
                self._notify("error", f"{name}: {exc}")

    # --- commands (worker thread, lock held) --------------------------------------------------------------
    def _do_barrier(self, done: threading.Event) -> None:
        done.set()

    def _do_close(self, _arg) -> None:
        self._halt()
        self._closed = True

    def _do_play(self, _arg) -> None:
        if self._playing:
            return
        stop_s = self._stop_s()
        if self._pos_s < self._start_s() or (stop_s is not None and self._pos_s >= stop_s):
            self._seek_start()
        self._playing, self._ended = True, False
        self.loops = 0
        self._roll(count_in=True)

    def _do_pause(self, _arg) -> None:
        heard = self._heard_s()
        self._halt(heard)
        self._seek(heard)

    def _do_stop(self, _arg) -> None:
        self._halt()
        self._seek_start()

    def _do_rewind(self, _arg) -> None:
        self._silence()
        self._seek_start()
        if self._playing:
            self._roll()

    def _do_locate(self, beats: Fraction) -> None:
        self.main.learn_to(beats)  # the tempo up to there, so the beats become the right seconds
        self._do_locate_s(self.seconds_at(beats))

    def _do_locate_s(self, seconds: Fraction) -> None:
        self._silence()
        self._seek(seconds)
        if self._playing:
            self._roll()
        else:
            self.links.locate(self._pos_s, self.beats_at(self._pos_s), self.clock.now_ns())

    def _do_step(self, beats: Fraction) -> None:
        if self._playing:
            self._halt()
        start = self._pos_s
        end = self.seconds_at(self.beats_at(start) + beats)
        at = self.clock.now_ns() + _STEP_LEAD_NS
        self.perform(start, end - start, end - start, at)
        self._schedule(self.root.drain(), Buffer(start, end, end - start, at))
        self._pos_s = end
        self._report(force=True)

    def _do_sync(self, arg: tuple[str, str | None]) -> None:
        source, port = arg
        heard = self._heard_s()
        self._silence()
        if self._playing:
            self._relocate(heard)  # what was queued ahead is dropped: play on from what was heard
        self.links.close_input()
        self.sync_source, self.sync_port = source, port
        self._ticker = None
        if source in CHASING:
            self._open_input()
        if self._playing:
            self._roll()

    def _do_range(self, arg) -> None:
        self._range = arg

    def _do_interval(self, seconds: Fraction) -> None:
        self.adaptive.desired(seconds)
        if self._ticker is not None:
            self._ticker.interval_s = self.adaptive.current
        self._notify("interval", float(self.adaptive.current))

    def _do_tempo(self, bpm: Fraction | None) -> None:
        beats = self.beats_at(self._heard_s())
        self._silence()
        self.main.set_tempo(None if bpm is None else TempoMap([(0, bpm)]))
        self._seek(self.seconds_at(beats))
        if self._playing:
            self._roll()

    def _do_start_tc(self, seconds: Fraction) -> None:
        self.start_timecode_s = seconds
        if self.links.mtc is not None:
            self.links.mtc.start_s = seconds
        if isinstance(self._ticker, MtcTicker):
            self._ticker.offset_s = seconds

    # --- transport helpers ---------------------------------------------------------------------------------
    def _silence(self) -> None:
        """Drop what is queued (notes and sync) and end every sounding note (note-offs, then CC 123)."""
        self.links.flush()
        if self.scheduler is not None:
            self.scheduler.flush()
        self.voicing.reset()
        self._heard = None
        self._recent = []

    def _halt(self, heard: Fraction | None = None) -> None:
        was = self._playing
        heard = self._heard_s() if heard is None else heard
        self._playing = False
        self._silence()
        if was:
            self.links.stop(heard, self.clock.now_ns())
        self._set_state("stopped")
        self._report(force=True)

    def _seek_start(self) -> None:
        if not self._range[2]:
            self.main.learn_to(self._range[0])
        self._seek(self._start_s())

    def _seek(self, seconds: Fraction) -> None:
        """Re-develop to ``seconds`` (snapshots make it quick); the chase events go out with the next interval."""
        self._relocate(seconds)
        self._report(force=True)

    def _relocate(self, seconds: Fraction) -> None:
        self._chase = self.root.locate(seconds)
        self._pos_s = self._run_s = seconds
        self._ended = False
        self._heard = None
        self._recent = []
        self._notify("relocated", (float(self.beats_at(seconds)), float(seconds)))

    def _roll(self, count_in: bool = False) -> None:
        """(Re)start the ticker of the sync source from the current position (after the metronome's
        count-in, with ``count_in``, on the internal clock)."""
        source = self.sync_source
        ticker = self._ticker
        self._run_s = self._pos_s
        if source == "internal":
            if not isinstance(ticker, RealTimeTicker):
                ticker = RealTimeTicker(self._pos_s, self.adaptive.current, self.lookahead_s, self.clock)
            ticker.interval_s = self.adaptive.current
            ticker.start(self._pos_s)
            if count_in:
                self._count_in(ticker)
            self._set_state("playing")
            beats = self.beats_at(self._pos_s)
            self.links.start(self._pos_s, beats, ticker.deadline_ns(self._pos_s), self.main.tempo.bpm_at(beats))
        elif source == "free":
            if not isinstance(ticker, FreeRunTicker):
                ticker = FreeRunTicker(self._pos_s, self.adaptive.current)
            ticker.locate(self._pos_s)
            self._set_state("playing")
        else:
            if source in ("clock", "link"):  # a clock's (or Link's) beats become seconds through the piece's tempo: learn it
                self.main.learn_to(self.beats_at(self._pos_s) + Fraction(1, 1000))  # (a relocation follows)
            if not isinstance(ticker, MtcTicker):
                if self.links.chaser is None:
                    self._open_input()
                ticker = MtcTicker(self.links.chaser, offset_s=self.start_timecode_s, interval_s=self.adaptive.current,
                                   lookahead_s=self.lookahead_s, clock=self.clock)
            self._set_state("waiting")  # until the timecode (or clock) is locked
        self._ticker = ticker
        self._warned = False

    def _open_input(self) -> None:
        try:
            self.links.open_input(self.sync_source, self.sync_port, lambda: self.main.tempo, self._sync_moved)
        except MidiPortError as exc:
            self._notify("error", f"sync input: {exc}")

    def _sync_moved(self) -> None:
        """(MIDI reader thread) The chaser locked or jumped: wake the worker to relocate at once."""
        if isinstance(self._ticker, MtcTicker):
            self._ticker.stop()
