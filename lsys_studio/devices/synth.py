"""The built-in General-MIDI synthesiser: FluidSynth (libfluidsynth through pyfluidsynth) with a SoundFont,
playing to JACK when a server runs and otherwise to the desktop's audio system (PulseAudio -- which
PipeWire serves too -- or ALSA).

It is a device sink like a MIDI port: give it to the Conductor as ``output=``. Messages are rendered at
their deadlines, not when they arrive: the scheduler hands them over ``lead_ns`` early (:meth:`send_at`)
and FluidSynth's own sequencer, advanced by the synthesiser's sample clock inside the audio thread,
starts each one in the 64-frame block where its time falls. A running map from the monotonic clock to
that sample clock (the smallest offset seen, like :class:`~lsys_studio.devices.midi_ports.MidiInput`'s
stamps) turns deadlines into sequencer ticks. :meth:`cancel` (stop, locate) drops what is queued and
cuts every voice, so nothing keeps sounding.

Choices: ``audio=`` or ``$LSYS_AUDIO`` (``auto`` | ``jack`` | ``pulseaudio`` | ``alsa``; ``pipewire`` means
``pulseaudio``), the SoundFont by ``soundfont=``, ``$LSYS_SOUNDFONT`` or :func:`find_soundfont`'s places.
"""

from __future__ import annotations

import bisect
import ctypes
import ctypes.util
import os
import threading
import time
from collections.abc import Callable, Iterable
from ctypes import c_int, c_short, c_uint, c_void_p
from pathlib import Path

import numpy as np

from lsys_studio.devices.midi_ports import _held_stderr
from lsys_studio.errors import SynthError

try:  # pyfluidsynth loads libfluidsynth when imported
    import fluidsynth as _fs
except (ImportError, OSError) as _err:  # no libfluidsynth on this machine
    _fs = None
    _IMPORT_PROBLEM = str(_err)
else:
    _IMPORT_PROBLEM = ""

__all__ = [
    "AUDIO_CHOICES",
    "BuiltinSynth",
    "SOUNDFONT_PLACES",
    "SynthError",
    "audio_choice",
    "find_soundfont",
    "jack_running",
]

NAME = "Built-in synth"
CLIENT_NAME = "LSys Studio synth"
AUDIO_CHOICES = ("auto", "jack", "pulseaudio", "alsa")
_ALIASES = {"pipewire": "pulseaudio", "pulse": "pulseaudio"}
INSTALL_HINT = ("install a General-MIDI soundfont (Debian/Ubuntu: sudo apt install fluid-soundfont-gm), "
                "put a .sf2 file in ~/.local/share/sounds/sf2/, or choose one with --soundfont FILE, "
                "$LSYS_SOUNDFONT or the studio's Settings > Soundfont")
LIB_HINT = "install FluidSynth (Debian/Ubuntu: sudo apt install libfluidsynth3 fluid-soundfont-gm)"
SOUNDFONT_PLACES = (
    "~/.local/share/sounds/sf2", "~/.local/share/soundfonts", "~/.sounds/sf2", "~/.fluidsynth",
    "/usr/share/sounds/sf2", "/usr/share/soundfonts", "/usr/local/share/sounds/sf2", "/usr/share/sounds/sf3",
)
_PREFERRED = ("FluidR3_GM.sf2", "default-GM.sf2", "GeneralUser GS.sf2", "TimGM6mb.sf2", "MuseScore_General.sf3")
LEAD_NS = 150_000_000  # messages reach FluidSynth's sequencer this long before they sound
CLOCK_SLEW = 100e-6  # how fast (s/s) the sample clock may run ahead of the monotonic clock (a sound card's drift)
_LIBJACK_NOISE = ("Cannot connect to server", "JackShmReadWritePtr", "jack server is not running",
                  "Cannot open", "connect(2) call to", "attempt to connect to server failed",
                  "fluidsynth: error:", "fluidsynth: warning:", "ALSA lib", "pa_context", "PulseAudio")


def audio_choice(audio: str | None = None) -> str:
    """The audio system asked for: ``audio``, else ``$LSYS_AUDIO``, else ``auto`` (checked, lower case)."""
    wanted = (audio or os.environ.get("LSYS_AUDIO", "") or "auto").strip().lower()
    wanted = _ALIASES.get(wanted, wanted)
    if wanted not in AUDIO_CHOICES:
        raise SynthError(f"audio system {wanted!r}: choose one of {', '.join(AUDIO_CHOICES)} (or pipewire)")
    return wanted


def find_soundfont(explicit: str | os.PathLike | None = None) -> Path:
    """The SoundFont to load: ``explicit``, ``$LSYS_SOUNDFONT``, else the first GM soundfont in the user's
    folders and then the system's (:data:`SOUNDFONT_PLACES`); :class:`SynthError` saying how to get one."""
    for given, what in ((explicit, "soundfont"), (os.environ.get("LSYS_SOUNDFONT") or None, "LSYS_SOUNDFONT")):
        if given:
            path = Path(given).expanduser()
            if not path.is_file():
                raise SynthError(f"{what} {str(path)!r} is not a file: {INSTALL_HINT}")
            return path
    for place in SOUNDFONT_PLACES:
        folder = Path(place).expanduser()
        if not folder.is_dir():
            continue
        for name in _PREFERRED:
            if (folder / name).is_file():
                return folder / name
        found = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".sf2", ".sf3") and p.is_file())
        if found:
            return found[0]
    raise SynthError(f"no SoundFont found (looked in {', '.join(SOUNDFONT_PLACES)}): {INSTALL_HINT}")


def jack_running() -> bool:
    """Whether a JACK server answers (asked without starting one)."""
    try:
        lib = ctypes.CDLL(ctypes.util.find_library("jack") or "libjack.so.0")
    except OSError:
        return False
    lib.jack_client_open.restype = c_void_p
    lib.jack_client_close.argtypes = [c_void_p]
    status = c_int(0)
    with _stderr_lock, _held_stderr() as held:
        held.drop(_LIBJACK_NOISE)
        client = lib.jack_client_open(b"lsys-probe", 0x01, ctypes.byref(status))  # JackNoStartServer
        if client:
            lib.jack_client_close(client)
    return bool(client)


_stderr_lock = threading.Lock()


def _bind(name: str, *args: tuple) -> Callable | None:
    return None if _fs is None else _fs.cfunc(name, None, *args)


if _fs is not None:
    _E = ("evt", c_void_p, 1)
    _CH = ("channel", c_int, 1)
    _event_cc = _bind("fluid_event_control_change", _E, _CH, ("control", c_short, 1), ("val", c_int, 1))
    _event_program = _bind("fluid_event_program_change", _E, _CH, ("val", c_int, 1))
    _event_bend = _bind("fluid_event_pitch_bend", _E, _CH, ("val", c_int, 1))
    _event_pressure = _bind("fluid_event_channel_pressure", _E, _CH, ("val", c_int, 1))
    _event_key_pressure = _bind("fluid_event_key_pressure", _E, _CH, ("key", c_short, 1), ("val", c_int, 1))
    _event_sounds_off = _bind("fluid_event_all_sounds_off", _E, _CH)
    _remove_events = _bind("fluid_sequencer_remove_events", ("seq", c_void_p, 1), ("source", c_short, 1),
                           ("dest", c_short, 1), ("type", c_int, 1))
    _synth_pressure = _fs.cfunc("fluid_synth_channel_pressure", c_int, ("synth", c_void_p, 1), _CH,
                                ("val", c_int, 1))
    _synth_key_pressure = _fs.cfunc("fluid_synth_key_pressure", c_int, ("synth", c_void_p, 1), _CH,
                                    ("key", c_int, 1), ("val", c_int, 1))
    _get_tick = _fs.cfunc("fluid_sequencer_get_tick", c_uint, ("seq", c_void_p, 1))


class BuiltinSynth:
    """A FluidSynth synthesiser with a GM SoundFont, playing on an audio system (module docstring).

    ``send(message)`` plays a mido message now; ``send_at(deadline_ns, message)`` at a monotonic deadline
    (what the :class:`~lsys_studio.midi.scheduler.Scheduler` uses, ``lead_ns`` early); ``cancel()`` drops
    what is queued and cuts every voice. ``audio="none"`` opens no audio system: :meth:`render` then
    pulls samples (offline rendering and tests of the message handling).
    """

    name = NAME

    def __init__(self, soundfont: str | os.PathLike | None = None, *, audio: str | None = None,
                 client_name: str = CLIENT_NAME, sample_rate: int = 48000, gain: float = 0.5,
                 autoconnect: bool = True, reverb: bool = False, now_ns: Callable[[], int] = time.monotonic_ns,
                 lead_ns: int = LEAD_NS) -> None:
        if _fs is None:
            raise SynthError(f"the built-in synthesiser needs libfluidsynth ({_IMPORT_PROBLEM}): {LIB_HINT}")
        self.soundfont = find_soundfont(soundfont)
        wanted = "none" if audio == "none" else audio_choice(audio)
        self.now_ns = now_ns
        self.lead_ns = lead_ns
        self.client_name = client_name
        self._lock = threading.RLock()
        self._deadlines: list[int] = []  # deadlines handed to the sequencer and not yet due
        self._offset_ms: float | None = None  # sequencer ms - monotonic ms (smallest seen, slewed)
        self._offset_at = 0
        self.cancelled_ns = 0  # monotonic time of the last cancel
        self._closed = False
        self.used: set[int] = set()  # channels that carried anything since the last cancel
        effects = {"synth.reverb.active": int(reverb), "synth.chorus.active": int(reverb)}
        self._synth = _fs.Synth(gain=gain, samplerate=float(sample_rate), channels=16, **effects)
        self._synth.setting("audio.jack.id", client_name)
        self._synth.setting("audio.jack.autoconnect", 1 if autoconnect else 0)
        self._synth.setting("audio.pulseaudio.media-role", "music")
        self._synth.setting("audio.period-size", 256)
        self._synth.setting("audio.periods", 2)
        with _stderr_lock, _held_stderr() as held:  # a bad file makes libfluidsynth/libinstpatch print
            held.drop(_LIBJACK_NOISE + ("ipatch", "CRITICAL"))
            self._sfid = self._synth.sfload(str(self.soundfont))
        if self._sfid < 0:
            self._synth.delete()
            raise SynthError(f"cannot load SoundFont {str(self.soundfont)!r} (not a readable .sf2/.sf3 file): "
                             f"{INSTALL_HINT}")
        for channel in range(16):
            self._synth.program_select(channel, self._sfid, 128 if channel == 9 else 0, 0)
        self._seq = _fs.Sequencer(time_scale=1000, use_system_timer=False)
        self._dest = self._seq.register_fluidsynth(self._synth)
        self.backend = "none"
        self._driver = None
        if wanted != "none":
            self._open_audio(wanted)
        self._watch_stop = threading.Event()
        self._watcher = threading.Thread(target=self._follow_clock, name="synth-clock", daemon=True)
        self._watcher.start()

    # --- audio system -----------------------------------------------------------------------------------
    def _open_audio(self, wanted: str) -> None:
        order = (["jack"] if jack_running() else []) + ["pulseaudio", "alsa"] if wanted == "auto" else [wanted]
        tried = []
        for backend in order:
            self._synth.setting("audio.driver", backend)
            with _stderr_lock, _held_stderr() as held:
                held.drop(_LIBJACK_NOISE)
                driver = _fs.new_fluid_audio_driver(self._synth.settings, self._synth.synth)
            if driver:
                self._driver, self.backend = driver, backend
                self._synth.audio_driver = driver  # deleted with the synth
                return
            tried.append(backend)
        self._seq.delete()
        self._synth.delete()
        fix = {"jack": "start a JACK server (QjackCtl, or `jackd -d alsa`)",
               "pulseaudio": "start PipeWire or PulseAudio",
               "alsa": "check the sound card (aplay -l)"}
        hints = [fix[b] for b in (["jack"] if wanted == "auto" and "jack" not in tried else []) + tried]
        raise SynthError("the built-in synthesiser found no audio system to play on (tried "
                         f"{', '.join(tried)}): " + "; or ".join(hints)
                         + "; choose one with LSYS_AUDIO=jack|pulseaudio|alsa")

    @property
    def ports(self) -> list[str]:
        """The JACK ports the audio comes out of (empty on other audio systems)."""
        return [f"{self.client_name}:left", f"{self.client_name}:right"] if self.backend == "jack" else []

    # --- the clock map ----------------------------------------------------------------------------------
    def _tick_ms(self) -> int:
        return _get_tick(self._seq.sequencer)

    def _observe(self) -> float:
        """One reading of sequencer ms - monotonic ms; keeps the smallest, let grow by the slew only."""
        now = self.now_ns()
        seen = self._tick_ms() - now / 1e6
        with self._lock:
            if self._offset_ms is None:
                self._offset_ms = seen
            else:
                grown = self._offset_ms + (now - self._offset_at) / 1e6 * CLOCK_SLEW
                self._offset_ms = min(grown, seen)
            self._offset_at = now
            return self._offset_ms

    def _follow_clock(self) -> None:
        while not self._watch_stop.wait(0.003):
            if self._driver is not None:
                self._observe()

    def tick_at(self, deadline_ns: int) -> int:
        """The sequencer tick (ms of the sample clock) at which monotonic ``deadline_ns`` sounds."""
        offset = self._observe()
        return max(0, round(deadline_ns / 1e6 + offset))

    # --- sending ------------------------------------------------------------------------------------------
    def send(self, message) -> bool:
        """Play a mido message now."""
        return self._now(message)

    def send_at(self, deadline_ns: int | None, message) -> bool:
        """Play a mido message at monotonic ``deadline_ns`` (at once if None or passed)."""
        if self._closed:
            return False
        if deadline_ns is None or self._driver is None or deadline_ns <= self.now_ns():
            return self._now(message)
        event = self._event(message)
        if event is None:
            return False
        tick = self.tick_at(deadline_ns)
        with self._lock:
            self._seq._schedule_event(event, tick, True)
            bisect.insort(self._deadlines, deadline_ns)
        _fs.delete_fluid_event(event)
        return True

    def send_many(self, items: Iterable[tuple[int | None, object]]) -> None:
        for deadline, message in items:
            self.send_at(deadline, message)

    def _event(self, message):
        kind = message.type
        if not hasattr(message, "channel"):
            return None
        channel = message.channel
        event = self._seq._create_event(-1, self._dest)
        if kind == "note_on" and message.velocity > 0:
            _fs.fluid_event_noteon(event, channel, message.note, message.velocity)
        elif kind in ("note_on", "note_off"):
            _fs.fluid_event_noteoff(event, channel, message.note)
        elif kind == "control_change":
            _event_cc(event, channel, message.control, message.value)
        elif kind == "program_change":
            _event_program(event, channel, message.program)
        elif kind == "pitchwheel":
            _event_bend(event, channel, message.pitch + 8192)
        elif kind == "aftertouch":
            _event_pressure(event, channel, message.value)
        elif kind == "polytouch" and _event_key_pressure is not None:
            _event_key_pressure(event, channel, message.note, message.value)
        else:
            _fs.delete_fluid_event(event)
            return None
        self.used.add(channel)
        return event

    def _now(self, message) -> bool:
        if self._closed or not hasattr(message, "channel"):
            return False
        synth, channel, kind = self._synth, message.channel, message.type
        self.used.add(channel)
        if kind == "note_on" and message.velocity > 0:
            synth.noteon(channel, message.note, message.velocity)
        elif kind in ("note_on", "note_off"):
            synth.noteoff(channel, message.note)
        elif kind == "control_change":
            synth.cc(channel, message.control, message.value)
        elif kind == "program_change":
            synth.program_change(channel, message.program)
        elif kind == "pitchwheel":
            _fs.fluid_synth_pitch_bend(synth.synth, channel, message.pitch + 8192)
        elif kind == "aftertouch":
            _synth_pressure(synth.synth, channel, message.value)
        elif kind == "polytouch":
            _synth_key_pressure(synth.synth, channel, message.note, message.value)
        else:
            return False
        return True

    # --- silencing ----------------------------------------------------------------------------------------
    def pending(self) -> int:
        """Messages handed to the sequencer whose time has not come yet."""
        now = self.now_ns()
        with self._lock:
            del self._deadlines[:bisect.bisect_right(self._deadlines, now)]
            return len(self._deadlines)

    def cancel(self) -> None:
        """Drop every queued message and cut every voice now (stop, pause, locate): nothing keeps sounding.
        Controllers and programs stay as they are (the Conductor chases them after a locate).

        The cut is made twice: at once, and by all-sounds-off events queued at the sequencer's current
        tick, which the audio thread carries out after the note-ons it was dispatching as this ran (with
        the direct cut alone, such a note started after it: about one stop in five on JACK).
        """
        with self._lock:
            if self._closed:
                return
            _remove_events(self._seq.sequencer, -1, -1, -1)
            self._deadlines.clear()
            self._cut()
            now = self._tick_ms()
            for channel in range(16):  # and again in the audio thread, after what it was dispatching
                event = self._seq._create_event(-1, self._dest)
                _event_sounds_off(event, channel)
                self._seq._schedule_event(event, now, True)
                _fs.delete_fluid_event(event)
            self.used.clear()
            self.cancelled_ns = self.now_ns()

    def _cut(self) -> None:
        for channel in range(16):
            self._synth.all_sounds_off(channel)

    def voices(self) -> int:
        """Voices sounding now."""
        return self._synth.get_active_voice_count()

    def render(self, frames: int):
        """Pull ``frames`` stereo frames (an ``(n, 2)`` float array, -1..1) when no audio system is open."""
        if self._driver is not None:
            raise SynthError("render() is for a synthesiser opened with audio='none'")
        samples = self._synth.get_samples(frames)  # interleaved int16
        return (np.asarray(samples, dtype=np.float32).reshape(-1, 2) / 32768.0)

    def close(self) -> None:
        """Silence and close the audio system and the synthesiser (idempotent)."""
        with self._lock:
            if self._closed:
                return
            self.cancel()
            self._closed = True
        self._watch_stop.set()
        if self._watcher is not threading.current_thread():
            self._watcher.join(1)
        time.sleep(0.02)  # one or two periods: the cut voices reach the output before the ports go
        with _stderr_lock, _held_stderr() as held:
            held.drop(_LIBJACK_NOISE)
            self._seq.delete()
            self._synth.delete()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> BuiltinSynth:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<BuiltinSynth {self.soundfont.name} on {self.backend}>"
