"""The one door between the GUI and the engine: engine notifications become Qt signals.

The engine runs off the GUI thread: building a development, rendering the piece for the piano roll,
computing turtle geometry, listing and opening ports happen in one worker thread (``engine``); playback
runs in the Conductor's own thread. Every public method here only posts work and returns at once, so
the GUI never waits on development or I/O. Results and notifications arrive as signals (queued onto the
GUI thread). Position reports are what the thesis's GUI ticker (GUIAppRTTicker) gave the display.
"""

from __future__ import annotations

from dataclasses import dataclass

from PySide6.QtCore import QObject, QTimer, Signal, Slot

from lsys_studio.devices.link_session import open_link
from lsys_studio.devices.midi_ports import MidiInput, MidiPortError
from lsys_studio.errors import Diagnostic, LSysError, SourceError
from lsys_studio.export.atomic import check_paths
from lsys_studio.interpret.form_track import FormRecorder, GeometryTrack
from lsys_studio.interpret.select import development_for, perform
from lsys_studio.lang.program import Program
from lsys_studio.music.events import Marker, Performance
from lsys_studio.music.live import LiveInputs
from lsys_studio.playback.mixer import ChannelMix, Mixer
from lsys_studio.playback.transport import SYNC_SOURCES
from lsys_studio.timing.tempo import TempoMap

from .worker import Worker

__all__ = ["EngineBridge", "Mixer", "ChannelMix", "GeometryTrack", "conductor_class", "section_spans",
           "audition_conductor", "SYNC_SOURCES"]

DEFAULT_INTERVAL_S = 0.04
SYNTH_OUTPUT = "synth"  # set_output's name for the built-in synthesiser
OPEN_ENDED_BEATS = 64.0  # how much of a piece that grows for ever is rendered for the piano roll
DISPLAY_MS = 33  # the display's ticker: positions reach the GUI at most ~30 times a second


def conductor_class():
    """The engine's Conductor (imported when first needed)."""
    from lsys_studio.playback.conductor import Conductor

    return Conductor


def audition_conductor(performances: list, solo: int | None, port=None, port_name: str | None = ""):
    """(engine thread) The evolution window's audition: a mix of the children's performances (only ``solo``
    heard, or all silent until the pointer weighs them) playing into ``port`` (opened from ``port_name``
    when None: "" is LSys Studio's own virtual output, "synth" a built-in synth of its own). Returns (mix,
    conductor, port)."""
    from lsys_studio.devices.midi_ports import MidiOutput
    from lsys_studio.evolve import AuditionMix
    from lsys_studio.timing.tickers import RealTimeTicker

    if port is None and port_name == SYNTH_OUTPUT:  # the studio's built-in synthesiser
        from lsys_studio.devices.synth import BuiltinSynth

        port = BuiltinSynth(client_name="LSys Studio audition")  # beside the studio's own synth
    if port is None:
        port = MidiOutput(port_name) if port_name else MidiOutput(virtual=True)
    mix = AuditionMix([p for p in performances if p is not None])
    if solo is not None:
        mix.solo(solo)
    else:
        mix.set_weights([0.0] * len(mix.performances))  # silent until the pointer is over the grid
    conductor = conductor_class()(mix, ticker=RealTimeTicker(0, 0.04), output=port,
                                  tempo_map=performances[0].tempo_map())
    conductor.play()
    return mix, conductor, port


def section_spans(performance: Performance) -> list[tuple[float, float, str]]:
    """(start, end, label) of the piece's main sections. Section markers may nest (``sonata``,
    ``sonata::exposition``, ``sonata::exposition::bridge``): the shallowest level with more than one
    section is shown, each labelled by its last name."""
    markers = [e for e in performance.events if isinstance(e, Marker) and e.kind == "section"]
    if not markers:
        return []
    by_depth: dict[int, list[Marker]] = {}
    for m in markers:
        by_depth.setdefault(m.text.count("::"), []).append(m)
    level = next((d for d in sorted(by_depth) if len({m.text for m in by_depth[d]}) > 1), min(by_depth))
    chosen = sorted(by_depth[level], key=lambda m: m.start_beats)
    end = max(performance.end_beats, 1.0)
    spans = []
    for i, m in enumerate(chosen):
        stop = chosen[i + 1].start_beats if i + 1 < len(chosen) else end
        if stop > m.start_beats:
            spans.append((m.start_beats, stop, m.text.rsplit("::", 1)[-1]))
    return spans


@dataclass(frozen=True)
class _StandIn:
    """(engine thread -> GUI) the built-in synth opened in place of the MIDI output asked for."""

    name: str


@dataclass(frozen=True)
class _NoSynth:
    """(engine thread -> GUI) the built-in synthesiser cannot play; ``reason`` says how to fix it."""

    reason: str


@dataclass(frozen=True)
class _NoMidi:
    """(engine thread -> GUI) the MIDI system cannot be reached; ``reason`` is the engine's message."""

    reason: str


class _Observer:
    """What the Conductor calls from its thread; forwards to a queued Qt signal."""

    def __init__(self, bridge: EngineBridge, generation: int) -> None:
        self.bridge, self.generation = bridge, generation

    def notify(self, kind: str, payload) -> None:
        self.bridge._engine_note.emit(self.generation, kind, payload)


class EngineBridge(QObject):
    """Qt face of the engine: transport, sync, ports, model changes; signals carry what happened."""

    stateChanged = Signal(str)  # stopped | playing | locked | freewheeling
    positionChanged = Signal(float, float)  # beats, seconds
    loadChanged = Signal(float)
    eventsPlayed = Signal(list)
    performanceReady = Signal(object)  # Performance of the whole piece (piano roll, players)
    geometryReady = Signal(object)  # GeometryTrack
    playersChanged = Signal(list)  # PlayerInfo list
    portsListed = Signal(list, list)  # outputs, inputs
    outputChanged = Signal(str)  # name of the port now played into
    midiUnavailable = Signal(str)  # no MIDI system to play into (the engine's reason); said once
    message = Signal(str, str, object)  # severity, text, Diagnostic or None
    busyChanged = Signal(bool)
    ended = Signal(float)
    looped = Signal(float)  # beats of the loop's start, at each wrap
    countIn = Signal(float)  # seconds of the metronome's count-in that Play just began
    liveBindings = Signal(list)  # LiveBinding list of the program's live names (the studio's strip of controls)
    liveMoved = Signal(dict)  # {name: value} of live names a controller just moved

    _engine_note = Signal(int, str, object)

    def __init__(self, parent: QObject | None = None, *, interval_s: float = DEFAULT_INTERVAL_S) -> None:
        super().__init__(parent)
        self.engine = Worker("engine", self)  # develops, lists and opens ports, exports
        self.mixer = Mixer()
        self.output = None  # the open MidiOutput
        self.output_name = ""
        self.conductor = None
        self.development = None
        self.model: Program | None = None
        self.performance: Performance | None = None
        self.geometry = GeometryTrack()
        self.state, self.position_beats, self.position_seconds, self.load = "stopped", 0.0, 0.0, 0.0
        self.sync_source, self.sync_port = "internal", None
        self.link = None  # the Ableton Link session (opened with the first Conductor)
        self.interval_s = interval_s
        self.range_beats: tuple[float, float | None] = (0.0, None)
        self.loop_beats: tuple[float, float] | None = None  # the loop range (kept while looping is off)
        self.looping = False
        self.metronome: tuple[bool, int, object] = (False, 0, None)  # on, count-in bars, Meter
        self.tempo_bpm: float | None = None
        self.rolling = False
        self.options: dict = {}
        self._generation = 0
        self._closed = False
        self.midi_problem: str | None = None  # why there is no MIDI system, while there is none
        self._wanted_output: str | None = None
        self.soundfont = ""  # the built-in synth's SoundFont ("" = the first found)
        self._stand_in = False  # the built-in synth plays because the chosen MIDI output cannot
        self.synth_problem: str | None = None
        self._engine_note.connect(self._on_engine_note)
        self.engine.done.connect(self._on_job_done)
        self._shown_position: tuple[float, float] | None = None
        self.live_values: dict[str, float] = {}  # what the strip's sliders (or controllers) set, kept across edits
        self.live_port: str | None = None  # the live input to open (None: a virtual input)
        self._display = QTimer(self, interval=DISPLAY_MS)  # the GUI ticker (thesis: GUIAppRTTicker)
        self._display.timeout.connect(self._show_position)
        self._display.start()

    # ---- jobs in the engine thread
    def _submit(self, name: str, fn, *args) -> None:
        if self._closed:
            return
        self.engine.submit(name, fn, *args)
        self.busyChanged.emit(True)

    @Slot(str, object)
    def _on_job_done(self, name: str, result) -> None:
        if self.engine.jobs == 0:
            self.busyChanged.emit(False)
        if isinstance(result, BaseException):
            if isinstance(result, SourceError):
                for d in result.diagnostics:
                    self.message.emit(d.severity, d.message, d)
            else:
                self.message.emit("error", f"{name}: {result}", None)
            return
        getattr(self, f"_done_{name}")(result)

    def busy(self) -> bool:
        return self.engine.jobs > 0

    # ---- the piece
    def set_model(self, model, **options) -> None:
        """Develop ``model`` (off the GUI thread); playback continues from the same place with the new
        music. ``options`` go to the development (steps, beats, seed)."""
        self.options = dict(options)
        self._generation += 1
        self._submit("model", self._build, model, self._generation, dict(options))

    def _build(self, model: Program, generation: int, options: dict):
        self.model = model
        shown = development_for(model, **options)
        form = FormRecorder(model, shown, **options)  # the 3D view draws the words this development plays
        warnings = []
        beats = None
        if shown.end_beats is None:  # grows for ever: show (and play) a first stretch of it
            beats = options.get("beats") or OPEN_ENDED_BEATS
            warnings.append(Diagnostic(f"this piece grows for ever: the piano roll shows its first {beats:g} beats "
                                       "(set 'beats' in the program for another length)",
                                       model.name, severity="warning"))
        performance = perform(shown, beats=beats, reset=False)  # fresh: what told its length is not developed again
        live = LiveInputs(model.live) if getattr(model, "live", ()) else None  # the piano roll plays the defaults
        playing = development_for(model, live=live, **options)
        warnings[:0] = list(shown.warnings)
        try:
            geometry = form.track(performance)
        except LSysError as exc:
            warnings.append(Diagnostic(f"3D view: {exc}", model.name, severity="warning"))
            geometry = GeometryTrack()
        conductor = self._swap_conductor(playing, performance.tempo_map(), generation, live)
        if live is not None:
            warnings.extend(self._open_live(conductor, model))
        return generation, performance, playing, conductor, geometry, warnings

    def _open_live(self, conductor, model: Program) -> list[Diagnostic]:
        """(engine thread) The live input the program's names listen to; the strip's values carried over."""
        for name, value in self.live_values.items():
            if name in conductor.live.names:
                conductor.live_set(name, value)
        try:
            conductor.open_live(self.live_port)
        except LSysError as exc:
            return [Diagnostic(f"live input: {exc}; the strip's sliders still move the live names", model.name,
                               severity="warning")]
        return []

    def _swap_conductor(self, development, tempo: TempoMap, generation: int, live: LiveInputs | None = None):
        """(engine thread) Replace the Conductor, keeping position, transport state, sync and range."""
        old = self.conductor
        was_playing = self.rolling
        position = self.position_beats
        if old is not None:
            old.close()
        Conductor = conductor_class()
        from lsys_studio.timing.tickers import RealTimeTicker

        tempo = TempoMap([(0, self.tempo_bpm)]) if self.tempo_bpm else tempo
        conductor = Conductor(development, ticker=RealTimeTicker(0, self.interval_s), output=self.mixer,
                              tempo_map=tempo, midi_input=MidiInput, link=self._link_session(), live=live)
        conductor.add_observer(_Observer(self, generation))
        self._call(conductor, "set_interval", self.interval_s)
        self._call(conductor, "set_range", *self.range_beats)
        if self.looping and self.loop_beats is not None:
            conductor.set_loop(*self.loop_beats)
        conductor.set_metronome(*self.metronome)
        conductor.set_sync(self.sync_source, self.sync_port)
        if position:
            conductor.locate(position)
        if was_playing:
            conductor.play()
        self.conductor = conductor
        return conductor

    def _link_session(self):
        """(engine thread) The Ableton Link session the Conductor follows with Sync "Ableton Link" (opened once,
        on the network only while that sync is chosen); None without the binding."""
        if self.link is None:
            try:
                self.link = open_link(enabled=self.sync_source == "link")
            except MidiPortError:
                return None
        return self.link

    def _done_model(self, result) -> None:
        generation, performance, development, _conductor, geometry, warnings = result
        if generation != self._generation:
            return
        self.development, self.performance, self.geometry = development, performance, geometry
        self.mixer.set_players({p.name: p.channel for p in performance.players})
        for w in warnings:
            self.message.emit(w.severity, w.message, w)
        self.performanceReady.emit(performance)
        self.playersChanged.emit(list(performance.players))
        live = getattr(development, "live", None)
        self.liveBindings.emit(list(live.bindings.values()) if live is not None else [])
        self.geometryReady.emit(geometry)

    # ---- live inputs (thesis 11.8)
    def set_live(self, name: str, value: float) -> None:
        """Move a live name (the strip's slider): the playing development reads it from its next step."""
        self.live_values[name] = float(value)
        conductor = self.conductor
        if conductor is not None and conductor.live is not None and name in conductor.live.names:
            conductor.live_set(name, value)  # a queue: never waits

    def save_take(self, path) -> None:
        """Write the take of the performance (what arrived on the live names, with its beats)."""
        self._submit("take", self._save_take, str(path))

    def _save_take(self, path: str) -> str:
        if self.conductor is None or self.conductor.live is None:
            raise LSysError("this program binds no live names: there is no take to save")
        self.conductor.save_take(path)
        return path

    def _done_take(self, path: str) -> None:
        self.message.emit("info", f"wrote the take {path}", None)

    # ---- transport
    def _call(self, target, name: str, *args) -> bool:
        if target is None:  # no piece yet
            return False
        getattr(target, name)(*args)
        return True

    def play(self) -> None:
        self.rolling = True  # the transport is on, even while waiting for timecode
        self._call(self.conductor, "play")

    def pause(self) -> None:
        self.rolling = False
        self._call(self.conductor, "pause")

    def stop(self) -> None:
        self.rolling = False
        self._call(self.conductor, "stop")

    def rewind(self) -> None:
        self._call(self.conductor, "rewind")

    def step(self) -> None:
        self._call(self.conductor, "step")

    def locate(self, beats: float) -> None:
        """Go to ``beats`` (kept within the piece once its length is known)."""
        beats = max(0.0, float(beats))
        if self.performance is not None and self.performance.end_beats > 0:
            beats = min(beats, self.performance.end_beats)
        self.position_beats = beats
        self._call(self.conductor, "locate", beats)

    def toggle(self) -> None:
        """Space bar: play when stopped, pause when playing (or waiting for sync)."""
        if self.rolling:
            self.pause()
        else:
            self.play()

    def set_sync(self, source: str, port: str | None = None) -> None:
        self.sync_source, self.sync_port = source, port or None
        if self.link is not None:  # on the network only while followed
            self.link.enabled = source == "link"
        self._call(self.conductor, "set_sync", source, port or None)

    def new_piece(self) -> None:
        """Another program is opened (or a new one made): the transport stops at the start and the old
        piece's range is forgotten; what the old piece's Conductor still reports is ignored."""
        self.rolling = False
        self._generation += 1
        self._call(self.conductor, "stop")
        self.range_beats = (0.0, None)
        self._call(self.conductor, "set_range", 0.0, None)
        self.loop_beats, self.looping = None, False
        self._call(self.conductor, "set_loop", None)
        self._call(self.conductor, "locate", 0.0)
        self.position_beats = self.position_seconds = 0.0
        self.state = "stopped"
        self.stateChanged.emit("stopped")
        self._show_position()

    def set_range(self, start_beats: float, end_beats: float | None) -> None:
        self.range_beats = (float(start_beats), end_beats)
        self._call(self.conductor, "set_range", float(start_beats), end_beats)

    def set_loop(self, start_beats: float, end_beats: float, on: bool = True) -> None:
        """Loop ``[start, end)`` beats while playing (``on``), or keep the range with looping off."""
        self.loop_beats, self.looping = (float(start_beats), float(end_beats)), on
        if on:
            self._call(self.conductor, "set_loop", float(start_beats), float(end_beats))
        else:
            self._call(self.conductor, "set_loop", None)

    def set_metronome(self, on: bool, count_in_bars: int = 0, meter=None) -> None:
        """Clicks on the beats while playing; ``count_in_bars`` bars of them before Play starts the music."""
        self.metronome = (bool(on), int(count_in_bars), meter)
        self._call(self.conductor, "set_metronome", *self.metronome)

    def set_interval(self, seconds: float) -> None:
        self.interval_s = float(seconds)
        self._call(self.conductor, "set_interval", float(seconds))

    def set_tempo(self, bpm: float | None) -> None:
        self.tempo_bpm = bpm
        if bpm:
            self._call(self.conductor, "set_tempo", float(bpm))

    def set_mix(self, player: str, mix: ChannelMix) -> None:
        self.mixer.set_mix(player, mix)

    # ---- ports
    def refresh_ports(self) -> None:
        self._submit("ports", self._list_ports)

    @staticmethod
    def _list_ports():
        from lsys_studio.devices.midi_ports import MidiPortError, list_ports

        try:
            return list_ports("output"), list_ports("input")
        except MidiPortError as exc:  # no MIDI system at all (no JACK server, no ALSA sequencer)
            return _NoMidi(str(exc))

    def _done_ports(self, result) -> None:
        if isinstance(result, _NoMidi):
            self._no_midi(result.reason)
            return
        outputs, inputs = result
        was_missing = self.midi_problem is not None
        self.midi_problem = None
        self.portsListed.emit([p for p in outputs if not p.startswith("LSys Studio")], inputs)
        stand_in = self._stand_in and self._wanted_output not in (None, SYNTH_OUTPUT)
        if was_missing and (self.output is None or stand_in) and self._wanted_output is not None:
            self.set_output(self._wanted_output)  # the MIDI system is back: open what was asked for

    def _no_midi(self, reason: str) -> None:
        """Say once (per distinct reason) that there is no MIDI system, and what to do about it."""
        if reason == self.midi_problem:
            return
        self.midi_problem = reason
        if self._wanted_output == SYNTH_OUTPUT:  # the built-in synth plays: no MIDI system is needed
            self.midiUnavailable.emit(reason)
            return
        advice = ("" if "LSYS_MIDI_API" in reason else
                  " Start the JACK server (jackd, QjackCtl) or a synthesiser that offers MIDI ports, or use the "
                  "ALSA sequencer (start LSys Studio with LSYS_MIDI_API=alsa).")
        self.message.emit("warning", f"no MIDI output — {reason.rstrip('.')}.{advice} Then press the refresh "
                          "button beside Output. Editing, the piano roll and exports work meanwhile.", None)
        self.midiUnavailable.emit(reason)

    def set_output(self, name: str) -> None:
        """Play into port ``name`` ("" = LSys Studio's own virtual output, for a DAW to connect to)."""
        self._wanted_output = name
        self._submit("output", self._open_output, name)

    def _open_output(self, name: str):
        from lsys_studio.devices.jack_output import open_midi_output
        from lsys_studio.devices.midi_ports import MidiPortError, list_ports

        if name == SYNTH_OUTPUT:
            return self._open_synth()
        try:
            new = open_midi_output(name) if name else open_midi_output(virtual=True)  # frame-accurate on JACK
        except MidiPortError as exc:
            try:
                list_ports("output")
            except MidiPortError:  # not this port: the whole MIDI system is missing
                return _NoMidi(str(exc))
            raise
        self._switch_output(new)
        return new.name

    def _open_stand_in(self):
        """The built-in synth in place of a MIDI output that cannot be opened (not remembered as chosen)."""
        result = self._open_synth()
        return _StandIn(result) if isinstance(result, str) else result

    def _open_synth(self):
        """The built-in synthesiser with the soundfont of the settings (or the first found); its problem,
        said with the fix, leaves the studio working (silent)."""
        from lsys_studio.devices.synth import BuiltinSynth, SynthError

        try:
            new = BuiltinSynth(self.soundfont or None)
        except SynthError as exc:
            return _NoSynth(str(exc))
        self._switch_output(new)
        return f"{new.name}"

    def _switch_output(self, new) -> None:
        old = self.output
        scheduler = self.conductor.scheduler if self.conductor is not None else None
        if scheduler is not None:
            scheduler.flush()  # silence the old output before leaving it
        self.mixer.target = new
        self.output = new
        if old is not None:
            old.close()

    def _done_output(self, name) -> None:
        stand_in = isinstance(name, (_StandIn, _NoSynth)) and self._wanted_output != SYNTH_OUTPUT
        if isinstance(name, _StandIn):
            name = name.name
        if isinstance(name, _NoSynth) and stand_in:  # no MIDI and no audio either: said once, quietly
            self.synth_problem = name.reason
            self.message.emit("info", f"the built-in synth cannot stand in: {name.reason}", None)
            return
        if isinstance(name, _NoSynth):
            self.synth_problem = name.reason
            self.message.emit("warning", f"built-in synth: {name.reason}. Until then nothing is heard; editing, "
                              "the piano roll and exports work, and a MIDI output can be chosen.", None)
            return
        if isinstance(name, _NoMidi):
            self._no_midi(name.reason)
            if self.output is None:  # nothing plays: the built-in synth does until the MIDI system is back
                self._submit("output", self._open_stand_in)
            return
        self.synth_problem = None
        self._stand_in = stand_in
        self.output_name = name
        self.outputChanged.emit(name)
        if getattr(self.output, "backend", None):
            what = f"Output: built-in synth ({self.output.backend}, {self.output.soundfont.name})"
            if stand_in:
                what += " while there is no MIDI output"
        else:
            what = f"MIDI output: {name}"
        self.message.emit("info", what, None)

    def set_soundfont(self, path: str) -> None:
        """Use the SoundFont ``path`` ("" = the first found); reopens the built-in synth if it is playing."""
        self.soundfont = path
        if self._wanted_output == SYNTH_OUTPUT:
            self.set_output(SYNTH_OUTPUT)

    # ---- export
    def export(self, kind: str, path, inputs=()) -> None:
        """Write the piece as ``mid``, ``musicxml`` or ``wav`` (the performance the piano roll shows);
        a path that is one of ``inputs`` (the program's own file) is refused, as on the command line."""
        self._submit("export", self._export, kind, str(path), tuple(str(p) for p in inputs if p))

    def _export(self, kind: str, path: str, inputs: tuple[str, ...] = ()) -> str:
        if self.performance is None:
            raise LSysError("nothing to export yet: the program has not developed")
        check_paths(inputs, [(path, f"{kind} export")])
        if kind == "mid":
            from lsys_studio.export.midifile import write_midi as write
        elif kind == "musicxml":
            from lsys_studio.export.musicxml import write_musicxml as write
        elif kind == "wav":
            from lsys_studio.export.audio import render_wav as write
        else:
            raise LSysError(f"unknown export format {kind!r}")
        write(self._heard_performance(), path)
        return path

    def _heard_performance(self) -> Performance:
        """(engine thread) What was heard: with live names, the piece rendered again with the take of the
        performance (the piano roll shows the defaults); otherwise the performance shown."""
        conductor, model = self.conductor, self.model
        if conductor is None or conductor.live is None or model is None:
            return self.performance
        data = conductor.take()
        if not data["end_beats"]:
            return self.performance
        heard = LiveInputs(conductor.live.bindings.values(), fixed=True)
        heard.load_take(data)
        options = {**self.options, "beats": data["end_beats"]}
        return perform(development_for(model, live=heard, **options))

    def _done_export(self, path: str) -> None:
        self.message.emit("info", f"wrote {path}", None)

    # ---- notifications from the Conductor's thread
    @Slot(int, str, object)
    def _on_engine_note(self, generation: int, kind: str, payload) -> None:
        if generation != self._generation and kind != "error":
            return
        if kind == "position":  # shown by the display ticker, coalesced
            self.position_beats, self.position_seconds = payload
        elif kind == "state":
            self.state = payload
            self.stateChanged.emit(payload)
        elif kind == "load":
            self.load = payload
            self.loadChanged.emit(payload)
        elif kind == "events":
            self.eventsPlayed.emit(list(payload))
        elif kind == "end":  # where the piece (or range) ended: the playhead goes there
            beats = float(payload)
            seconds = float(self.performance.tempo_map().seconds_at(beats)) if self.performance else 0.0
            self.position_beats, self.position_seconds = beats, seconds
            self.rolling = False
            self._show_position()
            self.ended.emit(beats)
        elif kind == "looped":
            self.looped.emit(float(payload))
        elif kind == "count_in":
            self.countIn.emit(float(payload))
        elif kind == "live":
            self.live_values.update(payload)
            self.liveMoved.emit(dict(payload))
        elif kind in ("warning", "error"):
            self.message.emit(kind, str(payload), payload if isinstance(payload, Diagnostic) else None)

    def _show_position(self) -> None:
        position = (self.position_beats, self.position_seconds)
        if position != self._shown_position:
            self._shown_position = position
            self.positionChanged.emit(*position)

    # ---- shutdown
    def close(self) -> None:
        """Silence and close everything (waits for the engine thread: call at exit only)."""
        if self._closed:
            return
        self._closed = True
        self._display.stop()
        self.engine.shutdown(wait=True)
        if self.conductor is not None:
            self.conductor.close()
        if self.output is not None:
            self.output.close()
