"""The Conductor (thesis 9.6.1.6-9.6.1.8, 9.6.2): transport, synchronisation and the timed performance of
a development -- or of a tree of timed events (:mod:`lsys_studio.playback.tevents`) -- into MIDI.

A worker thread takes intervals from a ticker (:mod:`lsys_studio.timing.tickers`) and performs each in
three stages (:meth:`Conductor.perform`): *pre* allocates the output buffer, *inner* develops the event
tree over the interval, *post* turns the buffer into time-stamped messages and hands them to the
scheduler (and to the MTC / MIDI clock masters, observers and sinks). Offline rendering
(:meth:`Conductor.render`) of one development is the engine's one offline render
(:func:`lsys_studio.interpret.select.perform`, what the studio and evolution render too); a tree of timed
events renders through the same ``perform`` as live playback, with the free-run ticker. Live playback is
tested against the offline render: what you hear is what you
export. Under real time the interval adapts (9.6.1.7, :class:`AdaptiveInterval`). The transport commands
and the worker that runs them are :class:`~lsys_studio.playback.transport.Transport`, which this extends.

API (the GUI's engine bridge and ``lsys-studio play`` use exactly this)::

    c = Conductor(development_or_tevent, *, ticker=None, output=None, tempo_map=None, interval_s=0.04,
                  lookahead_s=0.1, start_timecode=None, mtc_out=None, mtc_rate=FrameRate.FPS_25,
                  clock_out=None, clock=None, midi_input=None, link=None)   # link: a Link session
    c.play(); c.pause(); c.stop(); c.rewind(); c.step(); c.locate(beats)      # never block: posted
    c.set_sync("internal" | "mtc" | "clock" | "link" | "free", port=None)      # also while running
    c.set_range(start_beats, end_beats_or_None); c.set_interval(s); c.set_tempo(bpm_or_None)
    c.set_loop(start_beats, end_beats) / c.set_loop(None)   # a cycle: wraps seamlessly, no note left hanging
    c.set_metronome(on, count_in_bars=0, meter=None)        # clicks on the beats; a count-in before Play
    c.status -> Status(state, position_beats, position_seconds, load)
    c.perform(start_s, duration_s, real_s=None, at_ns=None) -> Buffer          # one interval, 3 stages
    c.render(progress=None) -> Performance                                     # offline, free run
    c.add_observer(obs)      # obs.notify(kind, payload) (or obs(kind, payload)) from the worker thread
    c.wait(timeout) -> bool  # until the transport rests (the piece ended, or stopped)
    c.open_live(port=None); c.live_set(name, value); c.live_feed(data); c.save_take(path)   # live inputs
    c.close()                # silence every note, close sync ports

States: ``stopped``, ``waiting`` (Play pressed, chasing MTC or MIDI clock, and nothing has arrived yet),
``playing`` (internal clock or free run), ``locked`` (to MTC or MIDI clock), ``freewheeling`` (timecode
paused; coasting). Observer kinds: ``state`` (str),
``position`` ((beats, seconds)), ``events`` (list of events played), ``load`` (computation / interval),
``interval`` (seconds), ``relocated`` ((beats, seconds) after a locate or a jump of the sync source),
``warning`` and ``error`` (text), ``end`` (beats where the piece or range ended), ``live`` ({name: value}
of the live names just moved), ``looped`` (beats of the loop's start, at each wrap), ``count_in`` (seconds
of count-in before the music starts).
Positions are performance seconds: 0 is where the piece begins, which is timecode ``start_timecode``.
Stop, pause, locate, a relocation, switching sync and ``close`` silence every sounding note.

Live inputs (thesis 11.8): ``live=`` is the :class:`~lsys_studio.music.live.LiveInputs` the development reads
(built with the same object). What arrives on the live port (:meth:`Conductor.open_live`, through
``midi_input``), or from the studio's sliders (:meth:`Conductor.live_set`), is queued and taken in at the start
of the next interval the worker performs, stamped with that interval's first beat: so it changes what develops
from the next step on, and the timeline is the take (:meth:`Conductor.save_take`), replayed exactly by a
development built with the take (``lsys-studio render --take``).
"""

from __future__ import annotations

import json
import queue
import threading
import time
import traceback
from fractions import Fraction
from pathlib import Path
from typing import NamedTuple

from lsys_studio.errors import UsageError
from lsys_studio.interpret.select import perform
from lsys_studio.midi.scheduler import Scheduler
from lsys_studio.midi.sync import ClockMaster, MtcMaster, SyncLinks
from lsys_studio.music.events import Performance
from lsys_studio.music.live import LiveInputs
from lsys_studio.playback.buffer import Buffer, LiveVoicing, Stamped
from lsys_studio.playback.metronome import CLICK_S, Metronome
from lsys_studio.playback.tevents import TDevelopment, TEvent, Timed, as_offset, performance_of
from lsys_studio.playback.transport import CHASING, SYNC_SOURCES, Transport
from lsys_studio.timing.smpte import FrameRate, Timecode
from lsys_studio.timing.tempo import Number, TempoMap, as_fraction, ns_to_seconds, seconds_to_ns
from lsys_studio.timing.tickers import Clock, FreeRunTicker, MonotonicClock, MtcTicker, RealTimeTicker

__all__ = ["SYNC_SOURCES", "AdaptiveInterval", "Conductor", "Status"]

NOTIFY_EVERY_S = 0.02  # position / load / events notifications at most this often
RENDER_INTERVAL_S = 4  # interval of the free-run ticker when rendering a tree of timed events offline
RENDER_CHUNK_BEATS = 8.0  # progress is told after each stretch this long when rendering one development
LIVE_INPUT_CLIENT = "LSys Studio live"  # the virtual port the live names listen to, without a named port
LATE_TOLERANCE_S = Fraction(1, 100)  # a message handed over later than its deadline by more is "late"
MIN_LOOP_S = Fraction(1, 20)  # a shorter loop would wrap several times per interval: refused


class Status(NamedTuple):
    state: str
    position_beats: float
    position_seconds: float
    load: float


class AdaptiveInterval:
    """The adaptive interval of 9.6.1.7: ``delta`` = interval - computation time. A negative delta widens
    the interval by ``gain * -delta`` (up to ``max_s``); a delta larger than the desired interval goes back
    to the previous width. ``saturated`` says real time cannot be held: computation outruns the maximum."""

    def __init__(self, desired_s: Number = Fraction(1, 25), min_s: Number = Fraction(1, 200),
                 max_s: Number = Fraction(1, 2), gain: Number = 2) -> None:
        self.min_s, self.max_s = as_fraction(min_s), as_fraction(max_s)
        if not 0 < self.min_s <= self.max_s:
            raise UsageError(f"interval limits must satisfy 0 < min <= max, not {min_s!r}, {max_s!r}")
        self.gain = as_fraction(gain)
        self.desired(desired_s)

    def desired(self, desired_s: Number) -> None:
        """Set the target interval (clamped to the limits) and start from it."""
        self.target = min(max(as_fraction(desired_s), self.min_s), self.max_s)
        self.current = self.target
        self._previous: list[Fraction] = []
        self.delta = Fraction(0)
        self.saturated = False

    def update(self, compute_s: Number) -> Fraction:
        """Take one interval's computation time; the interval to use next."""
        compute = as_fraction(compute_s)
        self.delta = self.current - compute
        if self.delta < 0 and self.current < self.max_s:
            self._previous.append(self.current)
            self.current = min(self.max_s, self.current - self.gain * self.delta)
        elif self.delta > self.target and self._previous:
            self.current = self._previous.pop()
        self.saturated = compute > self.current >= self.max_s
        return self.current


class _Observer:
    """An observer (``notify(kind, payload)``) or a callable; a failing front end never stops the music."""

    def __init__(self, target) -> None:
        self.target = target
        self.call = getattr(target, "notify", target)

    def __call__(self, kind: str, payload) -> None:
        try:
            self.call(kind, payload)
        except Exception:  # noqa: BLE001 - an observer must not stop the music

            traceback.print_exc()


class Conductor(Transport):
    """Transport, sync and timed performance for one development or TEvent tree (module docstring)."""

    def __init__(self, development, *, ticker=None, output=None, tempo_map: TempoMap | None = None,
                 interval_s: Number | None = None, lookahead_s: Number = Fraction(1, 10),
                 min_interval_s: Number = Fraction(1, 200), max_interval_s: Number = Fraction(1, 2),
                 start_timecode: Timecode | str | Number | None = None, mtc_out=None,
                 mtc_rate: FrameRate | str = FrameRate.FPS_25, clock_out=None, clock: Clock | None = None,
                 snapshots: bool = True, index_when_idle: bool = True, midi_input=None, link=None,
                 live: LiveInputs | None = None) -> None:
        self.root: TEvent = development if isinstance(development, TEvent) else TDevelopment(
            development, tempo_map=tempo_map, snapshots=snapshots)
        leaves = list(self.root.leaves())
        if not leaves:
            raise UsageError("nothing to conduct: the timed-event tree has no development in it")
        self.main = leaves[0]
        self.clock = clock or getattr(ticker, "clock", None) or MonotonicClock()
        interval = interval_s if interval_s is not None else getattr(ticker, "interval_s", Fraction(1, 25))
        self.adaptive = AdaptiveInterval(interval, min_interval_s, max_interval_s)
        self.lookahead_s = as_fraction(lookahead_s)
        self.mtc_rate = mtc_rate if isinstance(mtc_rate, FrameRate) else FrameRate.parse(mtc_rate)
        self.start_timecode_s = as_offset(start_timecode, self.mtc_rate)
        self.output = output
        self._observers: list[_Observer] = []
        self.scheduler = self._scheduler(output)
        self.links = SyncLinks(
            None if mtc_out is None else MtcMaster(self._scheduler(mtc_out), self.mtc_rate, self.start_timecode_s),
            None if clock_out is None else ClockMaster(self._scheduler(clock_out)), midi_input, link)
        self.voicing = LiveVoicing()
        self.sinks: list = []  # callables given every Buffer after the post stage (recorders, tests)
        #: the live inputs the development reads; the queue of what arrived since the last interval
        self.live = live if live is not None and live.bindings else None
        self._live_queue: queue.SimpleQueue = queue.SimpleQueue()
        self._live_port = None
        self._live_reach: float | None = None  # the beat the current run has performed to (None: nothing yet)
        self._last_take: dict | None = None  # the take of the run before the last relocation
        if self.live is not None and not self.live.fixed:
            index_when_idle = False  # developing ahead when idle would read inputs before they arrive
        self.index_when_idle = index_when_idle
        self._lock = threading.RLock()  # held while performing; the worker owns the development
        self._commands: queue.SimpleQueue = queue.SimpleQueue()
        self._wake = threading.Event()
        self._rests = threading.Event()
        self._rests.set()
        self._thread: threading.Thread | None = None
        self._closed = False
        self.sync_source, self.sync_port = "internal", None
        self._ticker = ticker
        if isinstance(ticker, FreeRunTicker):
            self.sync_source = "free"
        elif isinstance(ticker, MtcTicker):
            self.sync_source, self.links.chaser = "mtc", ticker.chaser
        self._range: tuple[Fraction, Fraction | None, bool] = (Fraction(0), None, False)  # start, end, seconds?
        self._playing = False  # the transport rolls (or waits for sync); the GUI reads this
        self._state = "stopped"
        self._pos_s = Fraction(0)  # performance seconds where the next interval starts
        self._heard: Buffer | None = None  # the newest buffer performed in real time
        self._run_s = Fraction(0)  # where the current run (since play or a relocation) began
        self._chase: list[Timed] = []
        self._ended = False
        self._indexed = not index_when_idle
        self._load = 0.0
        self._warned = False
        self._last_note = 0.0
        self._events_out: list = []
        self.realtime_lost = 0  # intervals computed too late for real time
        self.late_ns = 0  # how late the latest real-time interval's first message was handed over
        self._recent: list[Buffer] = []  # the last real-time buffers (what sounds now is in one of them)
        self._loop: tuple[Fraction, Fraction] | None = None  # beats
        self.metronome = Metronome()
        self.loops = 0  # wraps since the last Play

    def _scheduler(self, output) -> Scheduler | None:
        if output is None:
            return None
        if isinstance(output, Scheduler):
            return output
        scheduler = Scheduler(output, clock=self.clock).start()
        if hasattr(output, "on_lost"):  # a MidiOutput: report a lost port, carry on when it is back
            self._watch(output, scheduler)
        return scheduler

    def _watch(self, port, scheduler: Scheduler) -> None:
        lost, restored = port.on_lost, port.on_restored

        def on_lost(name: str) -> None:
            scheduler.port_lost(name)
            self._notify("warning", f"MIDI port {name} is gone: the performance goes on and it is re-opened "
                                    "when it returns")
            if lost is not None:
                lost(name)

        def on_restored(name: str) -> None:
            scheduler.port_restored(name)
            self._notify("warning", f"MIDI port {name} is back")
            if restored is not None:
                restored(name)

        port.on_lost, port.on_restored = on_lost, on_restored

    # --- observers --------------------------------------------------------------------------------------
    def add_observer(self, observer) -> None:
        self._observers.append(_Observer(observer))

    def remove_observer(self, observer) -> None:
        self._observers = [o for o in self._observers if o.target is not observer]

    def _notify(self, kind: str, payload) -> None:
        for observer in list(self._observers):
            observer(kind, payload)

    # --- time ---------------------------------------------------------------------------------------------
    def _main_start(self) -> Fraction:
        start = self.root.start_of(self.main)
        return Fraction(0) if start is None else start

    def beats_at(self, seconds: Number) -> Fraction:
        """Beats of the main development at performance ``seconds``."""
        return self.main.beats_at(as_fraction(seconds) - self._main_start())

    def seconds_at(self, beats: Number) -> Fraction:
        """Performance seconds at which the main development reaches ``beats``."""
        return self._main_start() + self.main.seconds_at(max(as_fraction(beats), Fraction(0)))

    def _range_s(self, value: Fraction | None) -> Fraction | None:
        if value is None:
            return None
        return value if self._range[2] else self.seconds_at(value)

    def _start_s(self) -> Fraction:
        return self._range_s(self._range[0]) or Fraction(0)

    def _stop_s(self) -> Fraction | None:
        ends = [s for s in (self._range_s(self._range[1]), self.root.end_s) if s is not None]
        return min(ends) if ends else None

    def _heard_s(self) -> Fraction:
        """Performance seconds sounding now (what a listener hears; intervals are computed ahead of it).

        The newest real-time buffer's mapping from time to music, followed back to now: the intervals of a
        run are contiguous on one time line, so this is exact.
        """
        buf = self._heard
        if buf is None or buf.at_ns is None or buf.real_s is None or not self._playing:
            return self._pos_s
        now = self.clock.now_ns()
        for older in reversed(self._recent):  # a loop's wrap: the buffer before it may still be sounding
            if older.at_ns is not None and older.at_ns <= now:
                if older is not buf and older.real_s:
                    t = older.start_s + ns_to_seconds(now - older.at_ns) * (older.end_s - older.start_s) / older.real_s
                    return min(max(t, older.start_s), older.end_s)
                break
        span = buf.end_s - buf.start_s
        speed = span / buf.real_s if buf.real_s else Fraction(1)
        t = buf.start_s + ns_to_seconds(now - buf.at_ns) * speed
        return min(max(t, self._run_s), self._pos_s)

    # --- status -------------------------------------------------------------------------------------------
    @property
    def status(self) -> Status:
        seconds = self._heard_s()
        return Status(self._state, float(self.beats_at(seconds)), float(seconds), self._load)

    @property
    def state(self) -> str:
        return self._state

    @property
    def interval_s(self) -> Fraction:
        return self.adaptive.current

    @property
    def end_beats(self) -> float | None:
        end = self._stop_s()
        return None if end is None else float(self.beats_at(end))

    def sections(self) -> list[tuple[float, str]]:
        """(beats, name) of the piece's named sections, in order: the main development's "section"
        markers. Stopped, a piece with an end is developed ahead to its end (and back) to learn them all;
        playing, or growing for ever, the ones learnt so far."""
        main = self.main
        with self._lock:
            end = main.end_beats
            ahead = self.live is None or self.live.fixed  # never develop ahead of arriving inputs
            if ahead and not self._playing and end is not None and main.seeker.now < end:
                here = main.seeker.now
                main.seeker.seek(end)
                main.seeker.seek(here)
        return sorted(main.sections)

    def locate_section(self, name: str) -> float:
        """Move the transport to the first section called ``name``; returns its beat."""
        for beats, text in self.sections():
            if text == name:
                self.locate(beats)
                return beats
        known = ", ".join(dict.fromkeys(t for _b, t in self.sections())) or "none known yet"
        raise UsageError(f"no section named '{name}' (sections: {known})")

    def timecode(self, seconds: Number | None = None) -> Timecode:
        """SMPTE label of performance ``seconds`` (default: now), at the MTC rate, from the start timecode."""
        t = self._heard_s() if seconds is None else as_fraction(seconds)
        return Timecode.from_seconds(max(self.start_timecode_s + t, Fraction(0)), self.mtc_rate)

    def prepare(self, budget_s: float | None = None) -> bool:
        """Index the developments for quick relocation now (otherwise done when idle); True when done."""
        with self._lock:
            self._indexed = self.root.prepare(budget_s)
            return self._indexed

    def close(self) -> None:
        """Stop, silence every note, close the sync input and the schedulers (idempotent; waits)."""
        if self._closed:
            return
        self._post("close")
        self._closed = True
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(5)
        if self.scheduler is not None:
            self.scheduler.close()
        self.links.close(self._pos_s)
        self.close_live()
        self._rests.set()

    def drained(self, timeout: float | None = None) -> bool:
        """Wait until every message queued for the outputs has been sent (the last note-offs)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        schedulers = [s for s in (self.scheduler, *(m.scheduler for m in self.links.masters)) if s is not None]
        while any(s.pending() for s in schedulers):
            if deadline is not None and time.monotonic() > deadline:
                return False
            time.sleep(0.01)
        return True

    def __enter__(self) -> Conductor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- the three stages (9.6.1.6) ----------------------------------------------------------------------
    def perform(self, start_s: Number, duration_s: Number, real_s: Number | None = None,
                at_ns: int | None = None, send: bool = True) -> Buffer:
        """Develop ``[start_s, start_s + duration_s)`` of performance time and send it.

        ``real_s`` is how long the interval takes in real time and ``at_ns`` the monotonic time at which
        ``start_s`` sounds; without them the interval is performed offline (messages go out at once).
        """
        with self._lock:
            buffer = self._pre(as_fraction(start_s), as_fraction(duration_s), real_s, at_ns)
            self._inner(buffer)
            self._post_stage(buffer, send)
            return buffer

    def _pre(self, start: Fraction, duration: Fraction, real_s: Number | None, at_ns: int | None) -> Buffer:
        if self.live is not None:
            self._take_live(start)
            self._live_reach = float(self.beats_at(start + duration))
        real = None if real_s is None else as_fraction(real_s)
        buffer = Buffer(start, start + duration, real, at_ns if real is not None else None)
        buffer.items.extend(self._chase)  # a relocation's controller state goes out first
        self._chase = []
        return buffer

    def _inner(self, buffer: Buffer) -> None:
        buffer.items.extend(self.root.perform(buffer.start_s, buffer.end_s))
        buffer.items.sort(key=Timed.order.fget)

    def _post_stage(self, buffer: Buffer, send: bool) -> None:
        if send or self.sinks:
            buffer.messages = self.voicing.messages(buffer)
        clicks = self._clicks(buffer) if send else []
        if send and self.scheduler is not None and (buffer.messages or clicks):
            self.scheduler.schedule_many([(0 if d is None else d, m) for _, d, m in (*buffer.messages, *clicks)])
            if buffer.at_ns is not None and buffer.messages:
                first = min(d for _, d, _ in buffer.messages if d is not None)
                self.late_ns = max(self.late_ns, self.clock.now_ns() - first)
        until = buffer.deadline_ns(buffer.end_s)
        if send and until is not None and self.links.masters:
            self.links.post(until, self.beats_at(buffer.end_s), lambda b: buffer.deadline_ns(self.seconds_at(b)))
        master = self.links.link_master
        if send and master is not None and master.rolling and buffer.at_ns is not None:
            master.post(self.main.tempo.bpm_at(self.beats_at(buffer.start_s)), buffer.at_ns)
        for sink in list(self.sinks):
            sink(buffer)
        self._events_out.extend(buffer.events())

    def _clicks(self, buffer: Buffer) -> list[Stamped]:
        """The metronome's messages for a real-time interval (never for an offline one)."""
        if not self.metronome.on or buffer.at_ns is None:
            return []
        out = []
        for click in self.metronome.clicks(self.beats_at(buffer.start_s), self.beats_at(buffer.end_s),
                                           self.seconds_at):
            on, off = click.messages(self.metronome.channel)
            out.append(Stamped(click.seconds, buffer.deadline_ns(click.seconds), on))
            out.append(Stamped(click.seconds, buffer.deadline_ns(click.seconds + CLICK_S), off))
        return out

    def set_loop(self, start_beats: Number | None, end_beats: Number | None = None) -> None:
        """Loop (cycle) ``[start_beats, end_beats)`` while playing on the internal clock; None: no loop."""
        if start_beats is None:
            self._post("loop", None, interrupt=False)
            return
        if end_beats is None or as_fraction(end_beats) <= as_fraction(start_beats):
            raise UsageError(f"a loop must end after it starts, not {start_beats!r} to {end_beats!r} beats")
        self._post("loop", (max(as_fraction(start_beats), Fraction(0)), as_fraction(end_beats)), interrupt=False)

    def set_metronome(self, on: bool, count_in_bars: int = 0, meter=None) -> None:
        """Clicks on every beat while playing (``on``); ``count_in_bars`` bars of clicks before Play starts
        the music; ``meter`` (a :class:`~lsys_studio.music.meter.Meter`) accents the bars."""
        self._post("metronome", Metronome(meter or self.metronome.meter, on=on, count_in_bars=count_in_bars),
                   interrupt=False)

    def _count_in(self, ticker: RealTimeTicker) -> None:
        """(Play) the metronome's count-in: its clicks go out now and the music starts after them."""
        beats = self.beats_at(self._pos_s)
        beat_s = self.seconds_at(beats + 1) - self.seconds_at(beats)
        clicks = self.metronome.count_in(beats, beat_s)
        if not clicks or self.scheduler is None:
            return
        first = ticker.deadline_ns(self._pos_s)
        ticker.delay(seconds_to_ns(beat_s * len(clicks)))
        messages = []
        for click in clicks:
            on, off = click.messages(self.metronome.channel)
            at = first + round(click.seconds * 1e9)
            messages += [(at, on), (at + round(CLICK_S * 1e9), off)]
        self.scheduler.schedule_many(messages)
        self._notify("count_in", float(beat_s * len(clicks)))

    def _do_loop(self, loop) -> None:
        if loop is not None and not self._playing:  # the tempo up to its end: its seconds are right (while
            self.main.learn_to(loop[1])  # playing it is learnt on the way there: developing ahead would skip music)
        self._loop = loop

    def _do_metronome(self, metronome: Metronome) -> None:
        self.metronome = metronome

    def _loop_s(self) -> tuple[Fraction, Fraction] | None:
        """The loop in performance seconds (None: none, or the transport follows another clock)."""
        if self._loop is None or self.sync_source in CHASING:
            return None
        start, end = self.seconds_at(self._loop[0]), self.seconds_at(self._loop[1])
        stop_s = self._stop_s()
        if stop_s is not None:
            end = min(end, stop_s)
        return (start, end) if end - start >= MIN_LOOP_S else None

    # --- live inputs (thesis 11.8) ----------------------------------------------------------------------
    def open_live(self, port: str | None = None) -> str:
        """Open the MIDI input the program's ``live`` names listen to (a virtual port without ``port``);
        its name. Needs ``live=`` and ``midi_input=``."""
        if self.live is None:
            raise UsageError("this program binds no live names ('live NAME = cc(1);')")
        factory = self.links.midi_input
        if factory is None:
            raise UsageError("no MIDI input: this Conductor was made without midi_input")
        self.close_live()

        def arrived(data: bytes, _t_ns: int) -> None:
            self._live_queue.put(("midi", bytes(data)))

        if port:
            self._live_port = factory(port, callback=arrived)
        else:
            self._live_port = factory(virtual=True, client_name=LIVE_INPUT_CLIENT, callback=arrived)
        return str(getattr(self._live_port, "name", port or LIVE_INPUT_CLIENT))

    def close_live(self) -> None:
        if self._live_port is not None:
            self._live_port.close()
            self._live_port = None

    def live_feed(self, data: bytes) -> None:
        """A MIDI message for the live names, as if it had arrived on the live port (any thread)."""
        self._live_queue.put(("midi", bytes(data)))

    def live_set(self, name: str, value: float) -> None:
        """Move a bound name (the studio's sliders; any thread): taken in at the next interval."""
        if self.live is None or name not in self.live.names:
            raise UsageError(f"no live name '{name}'")
        self._live_queue.put(("set", name, float(value)))

    def _take_live(self, start_s: Fraction) -> None:
        """Take in what arrived since the last interval, stamped with this interval's first beat."""
        live = self.live
        if live.fixed:
            return
        beat = None
        changed: dict[str, float] = {}
        while True:
            try:
                item = self._live_queue.get_nowait()
            except queue.Empty:
                break
            if beat is None:
                beat = float(self.beats_at(start_s))
            try:
                if item[0] == "midi":
                    changed.update(live.feed(item[1], beat))
                else:
                    live.set(item[1], item[2], beat)
                    changed[item[1]] = item[2]
            except UsageError as exc:
                self._notify("warning", str(exc))
        if changed:
            self._notify("live", changed)  # the studio's sliders follow the controllers

    def take(self) -> dict:
        """The take's data (what :meth:`save_take` writes)."""
        with self._lock:
            if self._live_reach is not None or self._last_take is None:
                return self.live.take(self._live_reach or 0.0)
            return self._last_take

    def save_take(self, path) -> float:
        """Write the take (everything that arrived, with its beats, up to where the performance got: after a
        stop, the run that was stopped); the beat it ends at."""
        if self.live is None:
            raise UsageError("this program binds no live names: there is no take to save")
        data = self.take()  # after a stop (back at the start): the take of the run that was played
        Path(path).write_text(json.dumps(data) + "\n", encoding="utf-8")
        return float(data["end_beats"] or 0.0)

    def _halt(self, heard: Fraction | None = None) -> None:
        if self.live is not None and self._live_reach is not None:  # the take ends where the music was heard
            at = self._heard_s() if heard is None else heard
            self._live_reach = min(self._live_reach, float(self.beats_at(at)))
        super()._halt(heard)

    def _relocate(self, seconds: Fraction) -> None:
        if self.live is not None and not self.live.fixed:  # the performance goes on from there
            beat = float(self.beats_at(seconds))
            if self._live_reach is not None:
                self._last_take = self.live.take(self._live_reach)
                self._live_reach = None
            self.live.relocated(beat)
            for leaf in self.root.leaves():
                leaf.seeker.forget_after(beat)
        super()._relocate(seconds)

    # --- offline -------------------------------------------------------------------------------------------
    def render(self, *, progress=None, title: str = "", interval_s: Number = RENDER_INTERVAL_S) -> Performance:
        """The whole piece (or the range) offline; ``progress(now_beats, end_beats)`` as it goes.

        One development from its start: the engine's one offline render,
        :func:`lsys_studio.interpret.select.perform` (what the studio and evolution render too). A tree of
        timed events, or a range, runs :meth:`perform` interval by interval with the free-run ticker."""
        with self._lock:
            if self._playing:
                raise UsageError("stop the transport before rendering")
            stop_s = self._stop_s()
            if stop_s is None:
                raise UsageError("this development grows for ever: say how long to play it (--beats)")
            if self.root is self.main and self._range[:2] == (0, None) and self.main.offset_s == 0:
                seeker = self.main.seeker
                performance = perform(self.main.development, title=title, progress=progress,
                                      chunk_beats=RENDER_CHUNK_BEATS, reset=seeker.now != 0)
                # the development stays at its end (as after the interval path); the seeker knows it is
                # there, so a later locate develops again from the start
                seeker.now = as_fraction(self.main.development.now_beats)
                self._pos_s = stop_s
                return performance
            end_beats = float(self.beats_at(stop_s))
            self._relocate(self._start_s())
            self._chase = []
            ticker = FreeRunTicker(self._pos_s, interval_s)
            items: list[Timed] = []
            while True:
                tick = ticker.next_tick()
                end = min(tick.end_s, stop_s) if self._range[1] is not None else tick.end_s
                items.extend(self.perform(tick.start_s, end - tick.start_s, send=False).items)
                self._pos_s = end
                if progress is not None:
                    progress(min(float(self.beats_at(end)), end_beats), end_beats)
                if self.root.finished() or (self._range[1] is not None and end >= stop_s):
                    break
            self._events_out = []
            self.root.drain()
            self.voicing.reset()
            return performance_of(self.root, items, title)

    # --- notifications ----------------------------------------------------------------------------------
    def _set_state(self, state: str) -> None:
        if state != self._state:
            self._state = state
            self._notify("state", state)

    def _report(self, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last_note < NOTIFY_EVERY_S:
            return
        self._last_note = now
        if self._events_out:
            events, self._events_out = self._events_out, []
            self._notify("events", events)
        seconds = self._heard_s()
        self._notify("position", (float(self.beats_at(seconds)), float(seconds)))
        self._notify("load", self._load)

    # --- one tick ------------------------------------------------------------------------------------------
    def _tick(self) -> None:
        ticker = self._ticker
        tick = ticker.next_tick()
        began = time.perf_counter()
        if tick.state == "stopped":
            if isinstance(ticker, RealTimeTicker):
                if self._commands.empty():
                    ticker.start()  # woken by a command already handled: carry on
                return
            if self._state not in ("stopped", "waiting"):  # the timecode stopped: silence, wait for it
                self._silence()
                self._set_state("stopped")
            self._pos_s = tick.start_s
            self._report()
            return
        with self._lock:
            if tick.relocated:
                self._silence()
                self._relocate(tick.start_s)
            self._set_state("locked" if tick.state == "playing" and self.sync_source in CHASING else tick.state)
            self._perform_tick(tick)
        self._adapt(tick, time.perf_counter() - began)
        self._report()

    def _perform_tick(self, tick) -> None:
        start, end = tick.start_s, tick.end_s
        stop_s = self._stop_s()
        if self._ended or (stop_s is not None and start >= stop_s and self.sync_source in CHASING):
            self._pos_s = end
            return
        loop = self._loop_s()
        at_ns = tick.deadline_ns
        speed = as_fraction(tick.speed) if tick.speed > 0 else None
        while loop is not None and start < loop[1] < end:  # the loop's end falls in this interval: wrap
            buffer = self._perform_part(start, loop[1], at_ns, speed)
            at_ns = buffer.deadline_ns(loop[1])
            self._wrap(loop, buffer)
            start, end = loop[0], loop[0] + (end - loop[1])
        last = stop_s is not None and end >= stop_s
        if last:
            end = max(stop_s, start)
        buffer = self._perform_part(start, end, at_ns, speed)
        self._pos_s = end
        if loop is not None and end == loop[1]:
            self._wrap(loop, buffer)
        elif last or self.root.finished():
            self._finish(buffer)

    def _perform_part(self, start: Fraction, end: Fraction, at_ns: int | None, speed: Fraction | None) -> Buffer:
        real = None if at_ns is None or speed is None else (end - start) / speed
        buffer = self.perform(start, end - start, real, at_ns)
        if real is not None:
            self._heard = buffer
            self._recent = [*self._recent[-7:], buffer]
        return buffer

    def _wrap(self, loop: tuple[Fraction, Fraction], before: Buffer) -> None:
        """At the loop's end: every held key ends there, the development goes back to the loop's start (its
        controller state chased), and the ticker's time line carries on from there without a gap."""
        released = self.voicing.release(loop[1], before)
        if self.scheduler is not None and released:
            self.scheduler.schedule_many([(0 if d is None else d, m) for _, d, m in released])
        self._chase = self.root.locate(loop[0])
        for leaf in self.root.leaves():  # the next wraps restore the development here at once
            leaf.seeker.keep_here()
        self._ended = False
        wrap = getattr(self._ticker, "wrap", None)
        if wrap is not None:
            wrap(loop[1], loop[0])
        self._pos_s = self._run_s = loop[0]
        self.loops += 1
        self._notify("looped", float(self.beats_at(loop[0])))

    def _finish(self, buffer: Buffer) -> None:
        """The piece (or range) has ended: the last note-offs at their times, then rest (or keep chasing)."""
        self._schedule(self.root.drain(), buffer)
        self._ended = True
        self._report(force=True)
        self._notify("end", float(self.beats_at(self._pos_s)))
        if self.sync_source not in CHASING:
            self._playing = False
            self.links.stop(self._pos_s, self.clock.now_ns())
            self._set_state("stopped")

    def _schedule(self, items: list[Timed], like: Buffer) -> None:
        """Send ``items`` with the time mapping of ``like`` (a note end after the last interval)."""
        extra = Buffer(like.start_s, like.end_s, like.real_s, like.at_ns, items)
        extra.messages = self.voicing.messages(extra)
        if self.scheduler is not None and extra.messages:
            self.scheduler.schedule_many([(0 if d is None else d, m) for _, d, m in extra.messages])

    def _adapt(self, tick, compute_s: float) -> None:
        """9.6.1.7: widen the interval when computing outruns it; say so when real time cannot be held."""
        if tick.deadline_ns is None:  # free run: no real time to keep
            self._load = 0.0
            return
        real = float(tick.end_s - tick.start_s) / (tick.speed or 1.0)
        self._load = compute_s / real if real > 0 else 0.0
        before = self.adaptive.current
        now = self.adaptive.update(compute_s)
        if now != before:
            self._ticker.interval_s = now
            self._notify("interval", float(now))
        # Late is what a listener hears: a message handed to the scheduler after its deadline. A wake-up
        # later than the lookahead is not late music by itself (an interval whose first note is further in
        # is still on time); the old check warned on it alone, so one stall of the thread at 1 % load gave
        # "an interval started 104 ms late" with every note on time.
        late_ns, self.late_ns = self.late_ns, 0
        late = late_ns > seconds_to_ns(LATE_TOLERANCE_S)
        if self.adaptive.saturated or late:
            self.realtime_lost += 1
            if not self._warned:
                self._warned = True
                if self.adaptive.saturated:
                    why = (f"computing {1000 * compute_s:.0f} ms of work per {1000 * float(now):.0f} ms interval "
                           "(the maximum)")
                elif compute_s * 1e9 >= late_ns:
                    why = f"notes went out {late_ns / 1e6:.0f} ms late (computing one interval took {1000 * compute_s:.0f} ms)"
                else:
                    why = (f"notes went out {late_ns / 1e6:.0f} ms late: the engine's thread was held up "
                           f"{tick.late_ns / 1e6:.0f} ms before it could compute (the machine is busy)")
                self._notify("warning", f"cannot keep real time: {why}; the music is late")
        elif self._warned and now <= self.adaptive.target:
            self._warned = False
