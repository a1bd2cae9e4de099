"""The virtual player (thesis 11.6.2, 9.4, Appendix B): a state machine that turns modules into events.

State: pitch and register, key, duration, note-on and release velocities, channel, program and
controllers, plus a save/restore stack (``[`` ``]``). Commands come from :mod:`.commands`; symbols the
player has no meaning for are ignored, as a turtle ignores them. Out-of-range values are clamped with a
warning (a :class:`~lsys_studio.errors.Diagnostic` of severity "warning") naming the place.

API (also used by the cell engine, which runs a cell's command list at its birth and while it lives)::

    p = Player("lead", channel=1, program=0, transpose=0)
    p.command(name, args=(), at_beats=None, where=None) -> list[Event]   # one module; moves p.now_beats
    p.play_word(word, start_beats=None, step=None) -> (events, end_beats)  # a whole L-system word
    h = p.note_on(at_beats, pitch=None, velocity=None)   # a note held from cell birth ...
    p.note_off(h, at_beats) -> list[Event]                # ... to cell death
    p.flush() -> list[Event]        # end of input: close an open chord, emit a pending tie
    p.snapshot() / p.restore(s); p.reset(); p.warnings; p.info (a PlayerInfo)

``where`` is a Diagnostic whose file/line/column locate the command in the program (its message is
replaced); without it, warnings name the module and derivation step.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace

from lsys_studio.develop.word import Word
from lsys_studio.errors import Diagnostic
from lsys_studio.music.commands import (
    ACCENT_VELOCITY,
    BY_NAME,
    DURATION_COMMANDS,
    NOTE_ROW,
    STACCATO_GATE,
    Command,
)
from lsys_studio.music.events import (
    DEFAULT_BPM,
    ControlChange,
    Event,
    KeySignature,
    Note,
    PitchBend,
    PlayerInfo,
    PolyPressure,
    ProgramChange,
    SysEx,
    Tempo,
)
from lsys_studio.music.theory import (
    DEFAULT_REGISTER,
    DURATION_TABLE,
    MIDDLE_C,
    QN,
    Key,
    NoteName,
    parse_note_name,
)
from lsys_studio.timing.tempo import ramp_steps

__all__ = ["Player", "PlayerState", "HeldNote", "DEFAULT_VELOCITY", "DEFAULT_RELEASE_VELOCITY"]

DEFAULT_VELOCITY = 100
DEFAULT_RELEASE_VELOCITY = 64
_MAJOR_STEPS = (0, 2, 4, 5, 7, 9, 11)
_CC_VOLUME, _CC_PAN, _CC_EXPRESSION = 7, 10, 11
_MAX_WARNINGS = 100
#: Time moves on a grid of 1/3840 beat (a multiple of every dotted and triplet table duration), so a
#: run of triplets ends exactly on the beat.
TIME_GRID = 3840


@dataclass(slots=True)
class PlayerState:
    """Everything ``[`` saves and ``]`` restores (time is not part of it)."""

    pitch: int = MIDDLE_C
    register: int = DEFAULT_REGISTER
    key: Key = field(default_factory=Key)
    duration_beats: float = QN
    velocity: int = DEFAULT_VELOCITY
    release_velocity: int = DEFAULT_RELEASE_VELOCITY
    channel: int = 1
    program: int = 0
    bend: int = 0
    controllers: dict[int, int] = field(default_factory=dict)
    gate: float = 1.0  # fraction of a note's written value that sounds (``gate``)

    def copy(self) -> PlayerState:
        return replace(self, controllers=dict(self.controllers))


@dataclass(frozen=True, slots=True)
class HeldNote:
    """A note started by :meth:`Player.note_on`, waiting for :meth:`Player.note_off`."""

    start_beats: float
    pitch: int
    velocity: int
    release_velocity: int
    channel: int
    source: str | None = None
    gate: float = 1.0
    articulation: str = ""


def _norm_to_midi(x: float, low: int = 0) -> int:
    return max(low, min(127, int(x * 127 + 0.5)))


class Player:
    """A virtual player; see the module docstring for the API."""

    def __init__(self, name: str = "player", *, channel: int = 1, program: int = 0, transpose: int = 0,
                 velocity: float | None = None, aliases: dict[str, str] | None = None, file: str = "<string>",
                 locate: Callable[[str], tuple[int, int, str, int] | None] | None = None,
                 max_warnings: int = _MAX_WARNINGS, turtle: bool = False, bpm: float = DEFAULT_BPM):
        self.name = name
        self.initial_bpm = bpm
        self.channel = channel
        self.program = program
        self.transpose = int(transpose)
        self.initial_velocity = _norm_to_midi(velocity, 1) if velocity is not None else DEFAULT_VELOCITY
        self.aliases = dict(aliases or {})
        self.file = file
        self.locate = locate
        self.max_warnings = max_warnings
        self.warnings: list[Diagnostic] = []
        self.suppressed_warnings = 0
        self._seen_warnings: set[str] = set()
        self._note_cache: dict[str, tuple | None] = {}  # name -> _note_info(name)
        self._handlers: dict[str, tuple[Callable, Command, tuple]] = {
            name: (getattr(self, f"_c_{_METHOD[name]}"), cmd,
                   tuple(p.default for p in cmd.params if not p.optional) if not cmd.variadic else ())
            for name, cmd in BY_NAME.items()}
        self.source: str | None = None  # provenance put on each note (e.g. "step 3")
        if turtle:  # a turtle program: F and f are the turtle's moves, not the note F
            self._note_cache["F"] = self._note_cache["f"] = None
        self.reset()

    # ------------------------------------------------------------------ public API
    @property
    def info(self) -> PlayerInfo:
        return PlayerInfo(self.name, self.channel, self.program)

    def reset(self) -> None:
        """Back to the initial state at time 0 (warnings are kept)."""
        self.state = PlayerState(velocity=self.initial_velocity, channel=self.channel, program=self.program)
        self.stack: list[PlayerState] = []
        self.now_beats = 0.0
        self._chord: list | None = None  # sounds of the open chord
        self._chord_start = 0.0
        self._chord_length = 0.0
        self._chord_timed = False
        self._chord_depth = 0
        self._dots = self._trips = self._ties = 0
        self._tied: list | None = None  # pending tied sounds: [start, duration, pitch, vel, rel, chan, source]
        self._tied_art: tuple = (1.0, 0, "")
        self._stac = self._ten = self._acc = self._slur = self._slur_length = 0
        self.tempo_bpm = float(self.initial_bpm)  # the tempo a ``bpmTo`` ramp starts from
        self._out: list[Event] = []
        self._where: Diagnostic | None = None
        self._context: tuple | None = None

    def command(self, name: str, args: Iterable[float] = (), at_beats: float | None = None,
                where: Diagnostic | None = None) -> list[Event]:
        """Interpret one module at ``at_beats`` (default: where the player is); notes and rests move
        :attr:`now_beats` on by their duration. Returns the events it produced."""
        if at_beats is not None:
            self.now_beats = float(at_beats)
        self._where, self._context = where, None
        self._out = []
        self._dispatch(name, tuple(args) if args is not None else None)
        out, self._out = self._out, []
        return out

    def play_word(self, word, start_beats: float | None = None, *, step: int | None = None,
                  sources=None) -> tuple[list[Event], float]:
        """Interpret every module of ``word`` (a Word or any iterable of (name, params)) from
        ``start_beats``; returns the events and where the word ends. A chord or tie left open at the
        end of the word is closed (so each word's music is complete). ``sources`` (one text per module)
        is put on the notes each module plays, instead of :attr:`source`."""
        if start_beats is not None:
            self.now_beats = float(start_beats)
        self._where = None
        self._out = []
        dispatch = self._dispatch
        if isinstance(word, Word):
            names, params = word.names(), word.params
        else:
            modules = list(word)
            names, params = [m[0] for m in modules], [m[1] for m in modules]
        self._context = [step, 0, names, params]  # where we are, for warnings (read only when warning)
        ctx = self._context
        if sources is not None:
            fallback = self.source
            for index, name in enumerate(names):
                ctx[1] = index
                self.source = sources[index]
                dispatch(name, None if params is None else params[index])
        elif params is None:
            for index, name in enumerate(names):
                ctx[1] = index
                dispatch(name, None)
        else:
            for index, name in enumerate(names):
                ctx[1] = index
                dispatch(name, params[index])
        self._context = None
        self._flush()
        if sources is not None:
            self.source = fallback
        out, self._out = self._out, []
        return out, self.now_beats

    def flush(self) -> list[Event]:
        """Close an open chord and emit a pending tie (the end of the input)."""
        self._out = []
        self._flush()
        out, self._out = self._out, []
        return out

    def note_on(self, at_beats: float, *, pitch: int | None = None, velocity: float | None = None,
                where: Diagnostic | None = None) -> HeldNote:
        """Start a note of the current (or given MIDI) pitch, to be ended by :meth:`note_off`."""
        self._where, self._context = where, None
        st = self.state
        vel = st.velocity if velocity is None else self._norm_vel(velocity, "note_on velocity")
        p = st.pitch if pitch is None else self._clamp_pitch(int(pitch), "note_on pitch")
        gate, extra, marks = self._articulation() if self._shaping() else (1.0, 0, "")
        return HeldNote(float(at_beats), self._out_pitch(p), min(127, vel + extra), st.release_velocity,
                        st.channel, self.source, gate, marks)

    def note_off(self, held: HeldNote, at_beats: float, release_velocity: float | None = None) -> list[Event]:
        """End a held note at ``at_beats``: the Note from its start to here (none if it lasted no time)."""
        length = float(at_beats) - held.start_beats
        if not length > 1e-9:
            return []
        rel = held.release_velocity if release_velocity is None else _norm_to_midi(release_velocity)
        written = None
        if held.gate < 1.0:
            written, length = length, length * held.gate
        return [Note(held.start_beats, length, held.pitch, held.velocity, rel, held.channel, self.name,
                     held.source, written, held.articulation)]

    def snapshot(self):
        """An opaque copy of the whole player (state, stack, time, open chord and tie)."""
        return copy.deepcopy({k: getattr(self, k) for k in _SNAPSHOT_FIELDS})

    def restore(self, snap) -> None:
        for k, v in copy.deepcopy(snap).items():
            setattr(self, k, v)

    def initial_events(self, *, volume: float | None = None, pan: float | None = None,
                       program: bool = False) -> list[Event]:
        """Voicing events at time 0: a program change (when asked) and volume and pan (when given)."""
        out: list[Event] = []
        st = self.state
        if program:
            out.append(ProgramChange(0.0, st.program, st.channel, self.name))
        for cc, value in ((_CC_VOLUME, volume), (_CC_PAN, pan)):
            if value is not None:
                v = _norm_to_midi(value)
                st.controllers[cc] = v
                out.append(ControlChange(0.0, cc, v, st.channel, self.name))
        return out

    # ------------------------------------------------------------------ dispatch
    def _dispatch(self, name: str, params) -> None:
        entry = self._handlers.get(name)
        if entry is not None:
            handler, cmd, defaults = entry
            if params:
                handler(*self._args(cmd, params))
            else:
                handler(*defaults)
            return
        note = self._note_cache.get(name, 0)
        if note == 0:
            note = self._note_cache[name] = _note_info(name)
        if note is not None:
            self._note(note, self._args(NOTE_ROW, params)[0] if params else None)
            return
        base = self.aliases.get(name)
        if base is not None and base != name:
            self._dispatch(base, params)
        # anything else has no meaning for a player: ignored, as a turtle ignores it

    def _args(self, cmd: Command, params) -> list:
        """Parameters filled with defaults and clamped to the table's ranges (with warnings)."""
        given = list(params or ())
        spec = cmd.params
        if cmd.variadic:
            spec = spec * max(1, len(given))
        elif len(given) > len(spec):
            self._warn(f"{cmd.signature} takes at most {len(spec)} parameter{'s' * (len(spec) != 1)}; "
                       f"the extra ones are ignored")
            given = given[:len(spec)]
        out = []
        for i, p in enumerate(spec):
            if i >= len(given):
                if not p.optional:
                    out.append(p.default)
                continue
            v = float(given[i])
            if not math.isfinite(v):
                self._warn(f"{cmd.signature}: {p.name} = {v} is not a finite number; using "
                           f"{'the current value' if p.default is None else format(p.default, 'g')}")
                out.append(p.default)
                continue
            if p.integer:
                v = float(round(v))
            if p.low is not None and v < p.low or p.high is not None and v > p.high:
                c = min(max(v, p.low), p.high)
                self._warn(f"{cmd.signature}: {p.name} = {given[i]:g} is outside {p.low:g}..{p.high:g}; "
                           f"clamped to {c:g}")
                v = c
            out.append(int(v) if p.integer else v)
        return out

    # ------------------------------------------------------------------ warnings
    def _warn(self, message: str) -> None:
        ctx = self._context
        module = None
        if ctx is not None:
            step, index, names, params = ctx
            module = (names[index], params[index] if params is not None else None)
            text = _module_text(module)
            where = f"module {index + 1}" + (f" of step {step}" if step is not None else "") + f" ({text})"
            message = f"{message} [{self.name}: {where}]"
        if message in self._seen_warnings:
            return
        self._seen_warnings.add(message)
        if len(self.warnings) >= self.max_warnings:
            self.suppressed_warnings += 1
            return
        if self._where is not None:
            d = replace(self._where, message=message, severity="warning")
        else:
            pos = self.locate(module[0]) if (module is not None and self.locate is not None) else None
            if pos is not None:
                line, col, src, length = pos
                d = Diagnostic(message, self.file, line, col, src, length, "warning")
            else:
                d = Diagnostic(message, self.file, severity="warning")
        self.warnings.append(d)

    # ------------------------------------------------------------------ values
    def _clamp_pitch(self, p: int, what) -> int:
        if 0 <= p <= 127:
            return p
        c = min(127, max(0, p))
        what = f"note {what}" if isinstance(what, NoteName) else what
        self._warn(f"{what}: pitch {p} is outside MIDI 0..127; clamped to {c}")
        return c

    def _out_pitch(self, p: int) -> int:
        q = p + self.transpose
        if 0 <= q <= 127:
            return q
        c = min(127, max(0, q))
        self._warn(f"pitch {p} transposed by {self.transpose:+d} is outside MIDI 0..127; clamped to {c}")
        return c

    def _norm_vel(self, x: float, what: str) -> int:
        if not 0 <= x <= 1:
            c = min(1.0, max(0.0, x))
            self._warn(f"{what} {x:g} is outside 0..1; clamped to {c:g}")
            x = c
        return _norm_to_midi(x, 1)

    def _set_pitch(self, p: int, what: str) -> None:
        self.state.pitch = p if 0 <= p <= 127 else self._clamp_pitch(p, what)

    # ------------------------------------------------------------------ time: notes, rests, chords
    def _length(self, index) -> float:
        d = self.state.duration_beats if index is None else DURATION_TABLE[index]
        if self._dots:
            d *= 1.5
        if self._trips:
            d *= 2.0 / 3.0
        return d

    def _timed(self, pitch: int | None, index, velocity: int | None = None, release: int | None = None) -> None:
        """A note (``pitch``) or a rest (None): alone it is an item; in a chord it joins the chord."""
        st = self.state
        if self._chord is None and not (self._ties or self._dots or self._trips or st.gate != 1.0
                                        or self._stac or self._ten or self._acc or self._slur):  # the common case
            d = st.duration_beats if index is None else DURATION_TABLE[index]
            start = self.now_beats
            if pitch is not None:
                q = pitch + self.transpose
                self._out.append(Note(start, d, q if 0 <= q <= 127 else self._out_pitch(pitch),
                                      st.velocity if velocity is None else velocity,
                                      st.release_velocity if release is None else release, st.channel, self.name,
                                      self.source))
            self.now_beats = round((start + d) * TIME_GRID) / TIME_GRID
            return
        d = self._length(index)
        sound = None
        if pitch is not None:
            sound = [d, self._out_pitch(pitch), st.velocity if velocity is None else velocity,
                     st.release_velocity if release is None else release, st.channel, self.source]
        if self._chord is not None:
            self._chord_timed = True
            self._chord_length = max(self._chord_length, d)
            if sound is not None:
                self._chord.append(sound)
            return
        self._item([sound] if sound is not None else [], self.now_beats, d)

    def _shaping(self) -> bool:
        """Whether a note played now is shaped by a gate or an articulation."""
        return bool(self.state.gate != 1.0 or self._stac or self._ten or self._acc or self._slur)

    def _articulation(self) -> tuple[float, int, str]:
        """(gate, extra velocity, marks) of the next note or chord; uses up one of each pending count."""
        gate, extra, marks = self.state.gate, 0, []
        if self._slur:
            if self._slur == self._slur_length:
                marks.append("slur-start")
            if self._slur == 1:
                marks.append("slur-stop")
            self._slur -= 1
            gate = 1.0
        if self._ten:
            self._ten -= 1
            marks.append("tenuto")
            gate = 1.0
        if self._stac:
            self._stac -= 1
            marks.append("staccato")
            gate = min(gate, STACCATO_GATE) if gate < 1.0 else STACCATO_GATE
        if self._acc:
            self._acc -= 1
            marks.append("accent")
            extra = ACCENT_VELOCITY
        return gate, extra, " ".join(marks)

    def _shaped(self, start: float, d: float, p: int, v: int, r: int, ch: int, source, art: tuple) -> Note:
        gate, extra, marks = art
        if gate < 1.0:
            return Note(start, d * gate, p, min(127, v + extra), r, ch, self.name, source, d, marks)
        return Note(start, d, p, min(127, v + extra), r, ch, self.name, source, None, marks)

    def _item(self, sounds: list, start: float, length: float) -> None:
        """Finish one timed item (note, rest or chord): emit it (or tie it) and move time on."""
        art = self._articulation() if sounds and self._shaping() else None
        if self._ties:
            if self._tied is None:
                self._tied = [[start, *s] for s in sounds]
                self._tied_art = art or (1.0, 0, "")
            else:
                for t in self._tied:
                    t[1] += length
            self._ties -= 1
            if not self._ties:
                self._emit_tied()
        elif art is not None:
            for d, p, v, r, ch, source in sounds:
                self._out.append(self._shaped(start, d, p, v, r, ch, source, art))
        else:
            for d, p, v, r, ch, source in sounds:
                self._out.append(Note(start, d, p, v, r, ch, self.name, source))
        if self._dots:
            self._dots -= 1
        if self._trips:
            self._trips -= 1
        self.now_beats = round((start + length) * TIME_GRID) / TIME_GRID  # no drift from repeated thirds

    def _emit_tied(self) -> None:
        art = self._tied_art
        for start, d, p, v, r, ch, source in self._tied or ():
            self._out.append(self._shaped(start, d, p, v, r, ch, source, art))
        self._tied = None
        self._tied_art = (1.0, 0, "")

    def _flush(self) -> None:
        while self._chord is not None:
            self._c_chord_close()
        if self._tied is not None:
            self._emit_tied()
            self._ties = 0

    def _note(self, note: tuple, index) -> None:
        """A note name (see :func:`_note_info`): set the pitch, and play it if upper case."""
        semitone, alter, letter, register, upper, parsed = note
        st = self.state
        if register is None:
            register = st.register
        else:
            st.register = register
        p = (register + 1) * 12 + semitone + (st.key.signature_alter(letter) if alter is None else alter)
        st.pitch = p if 0 <= p <= 127 else self._clamp_pitch(p, parsed)
        if upper:
            self._timed(st.pitch, index)

    # ------------------------------------------------------------------ command handlers (see commands.py)
    def _c_play(self, i=None) -> None:
        self._timed(self.state.pitch, i)

    def _c_rest(self, i=None) -> None:
        self._timed(None, i)

    def _c_up(self) -> None:
        self._set_pitch(self.state.pitch + 1, "+")

    def _c_down(self) -> None:
        self._set_pitch(self.state.pitch - 1, "-")

    def _c_push(self) -> None:
        self.stack.append(self.state.copy())

    def _c_pop(self) -> None:
        if not self.stack:
            self._warn("']' with no matching '[': ignored")
            return
        old, new = self.state, self.stack.pop()
        self.state = new
        t, ch = self.now_beats, new.channel
        if new.program != old.program:
            self._out.append(ProgramChange(t, new.program, ch, self.name))
        for cc, v in new.controllers.items():
            if old.controllers.get(cc) != v or old.channel != ch:
                self._out.append(ControlChange(t, cc, v, ch, self.name))
        if new.bend != old.bend:
            self._out.append(PitchBend(t, new.bend, ch, self.name))
        if new.key != old.key:
            self._out.append(KeySignature(t, new.key.sharps, new.key.mode, self.name))

    def _c_chord_open(self) -> None:
        if self._chord is None:
            self._chord, self._chord_start, self._chord_length, self._chord_timed = [], self.now_beats, 0.0, False
        self._chord_depth += 1

    def _c_chord_close(self) -> None:
        if self._chord is None:
            self._warn("')' with no matching '(': ignored")
            return
        self._chord_depth -= 1
        if self._chord_depth > 0:
            return
        sounds, start, length, timed = self._chord, self._chord_start, self._chord_length, self._chord_timed
        self._chord = None
        if timed:
            self._item(sounds, start, length)

    def _c_abs_n(self, x) -> None:
        self._set_pitch(x, "absN")
        self.state.register = self.state.pitch // 12 - 1

    def _c_inc_n(self, x, n=None) -> None:
        st = self.state
        if n is None:  # incN(x): semitones (a fractional x rounds to the nearest semitone)
            self._set_pitch(st.pitch + int(round(x)), "incN")
        else:  # incN(x, n): a diatonic interval in the current key
            self._set_pitch(st.key.transpose(st.pitch, int(round(x)), n), "incN")

    def _c_n(self, v=None, rv=None) -> None:
        st = self.state
        vel = st.velocity if v is None else _norm_to_midi(v, 1)
        rel = st.release_velocity if rv is None else _norm_to_midi(rv)
        self._timed(st.pitch, None, vel, rel)

    def _c_vel_n(self, x) -> None:
        self.state.velocity = _norm_to_midi(x, 1)

    def _c_vel_r(self, x) -> None:
        self.state.release_velocity = _norm_to_midi(x)

    def _c_r(self, x) -> None:
        st = self.state
        st.register = x
        self._set_pitch((x + 1) * 12 + st.pitch % 12, "R")

    def _c_inc_r(self, x) -> None:
        st = self.state
        reg = st.register + x
        if not 0 <= reg <= 9:
            c = min(9, max(0, reg))
            self._warn(f"incR({x}): register {reg} is outside 0..9; clamped to {c}")
            reg = c
        self._set_pitch(st.pitch + (reg - st.register) * 12, "incR")
        st.register = reg

    def _c_nr(self, x) -> None:
        self._set_pitch((self.state.register + 1) * 12 + x, "NR")

    def _set_key(self, sharps: int, what: str) -> None:
        if not -7 <= sharps <= 7:
            c = min(7, max(-7, sharps))
            self._warn(f"{what}: key signature {sharps} is outside -7..7; clamped to {c}")
            sharps = c
        st = self.state
        st.key = Key(sharps, st.key.mode)
        self._out.append(KeySignature(self.now_beats, sharps, st.key.mode, self.name))

    def _c_key(self, n) -> None:
        self._set_key(n, f"key({n})")

    def _c_key_r(self, n) -> None:
        self._set_key(self.state.key.sharps + n, f"keyR({n})")

    def _c_chan(self, n) -> None:
        self.state.channel = n

    def _cc(self, cc: int, x: float) -> None:
        st = self.state
        v = _norm_to_midi(x)
        st.controllers[cc] = v
        self._out.append(ControlChange(self.now_beats, cc, v, st.channel, self.name))

    def _c_vol(self, x) -> None:
        self._cc(_CC_VOLUME, x)

    def _c_pan(self, x) -> None:
        self._cc(_CC_PAN, x)

    def _c_expr(self, x) -> None:
        self._cc(_CC_EXPRESSION, x)

    def _c_cc(self, n, v) -> None:
        self._cc(n, v)

    def _c_pc(self, n) -> None:
        st = self.state
        st.program = n - 1
        self._out.append(ProgramChange(self.now_beats, st.program, st.channel, self.name))

    def _c_pb(self, n) -> None:
        st = self.state
        st.bend = max(-8192, min(8191, int(n * 16383 + 0.5) - 8192))
        self._out.append(PitchBend(self.now_beats, st.bend, st.channel, self.name))

    def _c_at(self, n) -> None:
        st = self.state
        self._out.append(PolyPressure(self.now_beats, self._out_pitch(st.pitch), _norm_to_midi(n), st.channel,
                                      self.name))

    def _c_bpm(self, x) -> None:
        self.tempo_bpm = x
        self._out.append(Tempo(self.now_beats, x))

    def _c_bpm_to(self, x, b) -> None:
        start, old = self.now_beats, self.tempo_bpm
        if x != old:
            kind = "accel" if x > old else "rit"
            for i, (beat, bpm) in enumerate(ramp_steps(start, b, old, x)):
                self._out.append(Tempo(beat, min(max(bpm, 3.6), 1000.0), kind if i == 0 else "ramp"))
        self.tempo_bpm = x
        self._out.append(Tempo(start + b, x))

    def _c_gate(self, x) -> None:
        self.state.gate = float(x)

    def _c_stac(self, n) -> None:
        self._stac = n

    def _c_ten(self, n) -> None:
        self._ten = n

    def _c_acc(self, n) -> None:
        self._acc = n

    def _c_slur(self, n) -> None:
        self._slur = self._slur_length = n

    def _c_sysex(self, *data) -> None:
        if not data or data[0] is None:
            self._warn("sysex needs at least one data byte; nothing sent")
            return
        self._out.append(SysEx(self.now_beats, tuple(int(b) for b in data), self.name))

    def _c_duration(self, name: str) -> None:
        self.state.duration_beats = DURATION_COMMANDS[name]

    def _c_dur(self, x) -> None:
        self.state.duration_beats = float(x)

    def _c_dur_i(self, i) -> None:
        self.state.duration_beats = DURATION_TABLE[i]

    def _c_dot(self, n) -> None:
        self._dots = n

    def _c_trip(self, n) -> None:
        self._trips = n

    def _c_tie(self, n) -> None:
        if self._tied is not None:
            self._emit_tied()
        self._ties = n


def _note_info(name: str) -> tuple | None:
    """(semitone above C, alteration or None = follow the key, letter, register or None, upper case, parsed
    name) of a note-name module, or None when ``name`` is not a note name."""
    try:
        n = parse_note_name(name)
    except ValueError:
        return None
    return _MAJOR_STEPS[n.step], n.alter if n.accidental else None, n.letter, n.register, n.upper, n


def _module_text(module) -> str:
    name, params = module[0], module[1]
    if params is None:
        return name
    return f"{name}({', '.join(format(float(p), 'g') for p in params)})"


_METHOD = {
    ".": "play", ",": "rest", "+": "up", "-": "down", "[": "push", "]": "pop", "(": "chord_open",
    ")": "chord_close", "absN": "abs_n", "incN": "inc_n", "N": "n", "velN": "vel_n", "velR": "vel_r",
    "R": "r", "incR": "inc_r", "NR": "nr", "key": "key", "keyR": "key_r", "chan": "chan", "vol": "vol",
    "pan": "pan", "expr": "expr", "cc": "cc", "pc": "pc", "pb": "pb", "at": "at", "bpm": "bpm",
    "sysex": "sysex", "dur": "dur", "durI": "dur_i", "dot": "dot", "trip": "trip", "tie": "tie",
    "bpmTo": "bpm_to", "gate": "gate", "stac": "stac", "ten": "ten", "acc": "acc", "slur": "slur",
}
for _name in DURATION_COMMANDS:
    _METHOD[_name] = f"duration_{_name}"
    setattr(Player, f"_c_duration_{_name}", lambda self, _n=_name: self._c_duration(_n))

_SNAPSHOT_FIELDS = ("state", "stack", "now_beats", "_chord", "_chord_start", "_chord_length", "_chord_timed",
                    "_chord_depth", "_dots", "_trips", "_ties", "_tied", "_tied_art", "_stac", "_ten", "_acc",
                    "_slur", "_slur_length", "tempo_bpm")
