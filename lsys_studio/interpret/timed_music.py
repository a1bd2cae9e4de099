"""A timed L-system played: every module's life is a note's life (thesis 11.7.2), as a Development.

The system develops in musical time (beats) by :class:`~lsys_studio.develop.timed_state.TimedState`.
Each module acts when it is born, in word order among those born at the same instant: a module that
sounds (an upper-case note name, or a symbol made ``equiv`` to one such as a drum ``equiv C2 K;``) is a
note from its birth to its death (note-on at birth, note-off at death); ``.`` sounds the player's current
pitch for its life; other modules are player commands (``vol``, ``chan``, lower-case notes, ``[`` ``]``
...) run at their birth, with the parameters their development function gives at that age (8.2.1).
A module that never dies sounds until the end of the piece (``set beats = 16;`` or ``beats=``).
Bound ``live`` names (``live=``, a :class:`~lsys_studio.music.live.LiveInputs`) are read where the
development is: a module rewritten at beat b reads what arrived before b, in conditions, parameters and
birth ages (offline: the defaults).
Each ``player`` statement is a voice (``player drums: kit, channel 10;``): it plays its timed L-system (an
``lsystem`` block, or the file's main one) with its own state, track and part; all develop in one time.
"""

from __future__ import annotations

import math

from lsys_studio.develop.context import sound_token
from lsys_studio.develop.timed import TimedSystem
from lsys_studio.errors import UsageError
from lsys_studio.interpret.lsystem_music import setting_error
from lsys_studio.interpret.player import Player
from lsys_studio.lang.expr import evaluate
from lsys_studio.lang.lsystem_model import LSystem, PlayerSpec
from lsys_studio.music.events import DRUM_CHANNEL, Event, Note, PlayerInfo, Tempo, meter_events
from lsys_studio.music.live import LiveInputs
from lsys_studio.timing.tempo import DEFAULT_BPM

__all__ = ["TimedDevelopment", "LENGTH_SETTING"]

LENGTH_SETTING = "beats"


class _Voice:
    """One player and the timed system it plays (its own development state)."""

    def __init__(self, model: LSystem, spec: PlayerSpec, channel: int, size_limit: int | None,
                 live: LiveInputs | None):
        self.spec = spec
        self.system = TimedSystem(model, size_limit, live=live)
        self.player = Player(spec.name, channel=channel, program=spec.program or 0, transpose=spec.transpose,
                             velocity=spec.velocity, aliases=model.equivalents, file=model.name,
                             bpm=float(model.settings_dict.get("bpm", DEFAULT_BPM)))
        names = self.system.alphabet.names
        eq = model.equivalents
        self.sounds = [sound_token(n, eq) for n in names]
        self.base = [eq.get(n, n) for n in names]
        self.state = None


class TimedDevelopment:
    """:class:`~lsys_studio.develop.protocol.Development` of a timed L-system (see the module docstring)."""

    def __init__(self, model: LSystem, *, beats: float | None = None, seed: int | None = None,
                 size_limit: int | None = None, live: LiveInputs | None = None, **_options):
        self.model = model
        self.live = live if live is not None and live.bindings else None
        self.title = model.title
        self.seed = seed
        settings = model.settings_dict
        length = beats if beats is not None else settings.get(LENGTH_SETTING)
        self._end = float(length) if length is not None else None
        self.bpm = float(settings.get("bpm", DEFAULT_BPM))
        self.meter = model.meter or (4, 4)
        try:  # a pickup bar as in an untimed composition (lsystem_music)
            self.meter_events = meter_events(*self.meter, float(settings.get("pickup", 0.0)))
        except ValueError as exc:
            raise setting_error(model, "pickup", f"set pickup: {exc}") from None
        specs = model.players or (PlayerSpec("player"),)
        used = {s.channel for s in specs if s.channel is not None}
        free = (c for c in range(1, 17) if c != DRUM_CHANNEL and c not in used)
        self._voices: list[_Voice] = []
        for spec in specs:
            sub = model.system(spec.system)
            if not sub.is_timed:
                raise UsageError(f"player '{spec.name}' plays lsystem '{spec.system}', which is not timed: in a "
                                 f"timed composition every lsystem gives its modules ages, '(A, age)'")
            channel = spec.channel if spec.channel is not None else (1 if len(specs) == 1 else next(free, 1))
            self._voices.append(_Voice(sub, spec, channel, size_limit, self.live))
        first = self._voices[0]
        self.system, self.player, self.spec = first.system, first.player, first.spec
        self.reset()

    # ---- the Development protocol
    def reset(self) -> None:
        self._now = 0.0
        self._pending: list[Event] = [Tempo(0.0, self.bpm), *self.meter_events]
        for v in self._voices:
            v.state = v.system.state(self.seed)
            v.player.reset()
            self._pending += v.player.initial_events(volume=v.spec.volume, pan=v.spec.pan,
                                                     program=v.spec.program is not None)
        self.state = self._voices[0].state

    def advance(self, t_beats: float) -> list[Event]:
        """Develop to ``t_beats``; the events that start before it (notes last their modules' lives)."""
        if self._end is not None:
            t_beats = min(t_beats, self._end + self.system.epsilon * 2)
        out = self._pending
        self._pending = []
        for v in self._voices:
            for b in v.state.advance(max(t_beats, self._now)):
                out.extend(self._interpret(v, b))
        self._now = max(self._now, t_beats)
        out.sort(key=lambda e: e.start_beats)
        return out

    def _interpret(self, v: _Voice, b) -> list[Event]:
        system = v.system
        code = system.code[b.name]
        tok = v.sounds[code]
        p = v.player
        if tok is not None and tok[0] == "rest":
            return []
        if tok is None and b.name not in ("(", ")"):
            params = b.params
            g = system.development.get(code)
            if g is not None and params:
                params = self._developed(system, g, code, params, b.age0, b.time)
            return p.command(b.name, params or (), at_beats=b.time)
        if tok is None:
            return []
        if tok[1] is not None:  # a named note: set the pitch the way the player reads it, then hold it
            p.command(v.base[code].lower(), (), at_beats=b.time)
        end = b.death if math.isfinite(b.death) else self._end
        if end is None or end <= b.time:
            return []
        if self._end is not None:
            end = min(end, self._end)
        held = p.note_on(b.time)
        return [e for e in p.note_off(held, end) if isinstance(e, Note)]

    def _developed(self, system, g, code: int, params: tuple, age: float, at: float) -> tuple:
        arity = len(g.params)
        if system.env.live is not None:
            system.env.live.at(at)  # a command's parameters at its birth read what arrived before it
        bindings = dict(system.settings)
        bindings.update(zip(g.params, params, strict=False))
        bindings[g.age] = age
        bindings[g.terminal] = system.terminal_age(code, arity)
        scale = float(evaluate(g.expr, bindings, system.env))
        return tuple(v * scale for v in params)

    @property
    def now_beats(self) -> float:
        return self._now

    @property
    def end_beats(self) -> float | None:
        return self._end

    @property
    def warnings(self) -> list:
        """The program's warnings, then each player's (a ``Diagnostic`` list)."""
        return [*self.model.warnings, *(w for v in self._voices for w in v.player.warnings)]

    def players(self) -> tuple[PlayerInfo, ...]:
        return tuple(v.player.info for v in self._voices)

    def snapshot(self):
        return ([(v.state.snapshot(), v.player.snapshot()) for v in self._voices], self._now,
                list(self._pending))

    def restore(self, snap) -> None:
        voices, self._now, pending = snap
        for v, (state, player) in zip(self._voices, voices, strict=True):
            v.state.restore(state)
            v.player.restore(player)
        self._pending = list(pending)
