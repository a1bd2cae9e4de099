"""A timed L-system played: every module's life is a note's life (thesis 11.7.2), as a Development.

The system develops in musical time (beats) by :class:`~lsys_studio.develop.timed_state.TimedState`.
Each module acts when it is born, in word order among those born at the same instant: a module that
sounds (an upper-case note name, or a symbol made ``equiv`` to one such as a drum ``equiv C2 K;``) is a
note from its birth to its death (note-on at birth, note-off at death); ``.`` sounds the player's current
pitch for its life; other modules are player commands (``vol``, ``chan``, lower-case notes, ``[`` ``]``
...) run at their birth, with the parameters their development function gives at that age (8.2.1).
A module that never dies sounds until the end of the piece (``set beats = 16;`` or ``beats=``).
The first ``player`` statement of the file voices it (``player drums, channel 10;``).
"""

from __future__ import annotations

import math

from lsys_studio.develop.timed import TimedSystem
from lsys_studio.lang.lsystem_model import LSystem, PlayerSpec
from lsys_studio.music.events import DEFAULT_BPM, Event, Note, PlayerInfo, Tempo, TimeSignature

__all__ = ["TimedDevelopment", "LENGTH_SETTING"]

LENGTH_SETTING = "beats"


class TimedDevelopment:
    """:class:`~lsys_studio.develop.protocol.Development` of a timed L-system (see the module docstring)."""

    def __init__(self, model: LSystem, *, beats: float | None = None, seed: int | None = None,
                 size_limit: int | None = None, **_options):
        from lsys_studio.develop.context import sound_token
        from lsys_studio.interpret.player import Player

        self.model = model
        self.title = model.title
        self.system = TimedSystem(model, size_limit)
        self.seed = seed
        settings = model.settings_dict
        length = beats if beats is not None else settings.get(LENGTH_SETTING)
        self._end = float(length) if length is not None else None
        self.bpm = float(settings.get("bpm", DEFAULT_BPM))
        self.meter = model.meter or (4, 4)
        spec = model.players[0] if model.players else PlayerSpec("player")
        self.player = Player(spec.name, channel=spec.channel or 1, program=spec.program or 0,
                             transpose=spec.transpose, velocity=spec.velocity, aliases=model.equivalents,
                             file=model.name)
        self.spec = spec
        names = self.system.alphabet.names
        eq = model.equivalents
        self._sounds = [sound_token(n, eq) for n in names]
        self._base = [eq.get(n, n) for n in names]
        self.reset()

    # ---- the Development protocol
    def reset(self) -> None:
        self.state = self.system.state(self.seed)
        self.player.reset()
        self._now = 0.0
        self._pending: list[Event] = [Tempo(0.0, self.bpm), TimeSignature(0.0, *self.meter)]
        self._pending += self.player.initial_events(volume=self.spec.volume, pan=self.spec.pan,
                                                    program=self.spec.program is not None)

    def advance(self, t_beats: float) -> list[Event]:
        """Develop to ``t_beats``; the events that start before it (notes last their modules' lives)."""
        if self._end is not None:
            t_beats = min(t_beats, self._end + self.system.epsilon * 2)
        out = self._pending
        self._pending = []
        for b in self.state.advance(max(t_beats, self._now)):
            out.extend(self._interpret(b))
        self._now = max(self._now, t_beats)
        out.sort(key=lambda e: e.start_beats)
        return out

    def _interpret(self, b) -> list[Event]:
        code = self.system.code[b.name]
        tok = self._sounds[code]
        p = self.player
        if tok is not None and tok[0] == "rest":
            return []
        if tok is None and b.name not in ("(", ")"):
            params = b.params
            g = self.system.development.get(code)
            if g is not None and params:
                params = self._developed(g, code, params, b.age0)
            return p.command(b.name, params or (), at_beats=b.time)
        if tok is None:
            return []
        if tok[1] is not None:  # a named note: set the pitch the way the player reads it, then hold it
            p.command(self._base[code].lower(), (), at_beats=b.time)
        end = b.death if math.isfinite(b.death) else self._end
        if end is None or end <= b.time:
            return []
        if self._end is not None:
            end = min(end, self._end)
        held = p.note_on(b.time)
        return [e for e in p.note_off(held, end) if isinstance(e, Note)]

    def _developed(self, g, code: int, params: tuple, age: float) -> tuple:
        from lsys_studio.lang.expr import evaluate

        arity = len(g.params)
        bindings = dict(self.system.settings)
        bindings.update(zip(g.params, params, strict=False))
        bindings[g.age] = age
        bindings[g.terminal] = self.system.terminal_age(code, arity)
        scale = float(evaluate(g.expr, bindings, self.system.env))
        return tuple(v * scale for v in params)

    @property
    def now_beats(self) -> float:
        return self._now

    @property
    def end_beats(self) -> float | None:
        return self._end

    @property
    def warnings(self) -> list:
        """The program's warnings, then the player's (a ``Diagnostic`` list)."""
        return [*self.model.warnings, *self.player.warnings]

    def players(self) -> tuple[PlayerInfo, ...]:
        return (self.player.info,)

    def snapshot(self):
        return self.state.snapshot(), self.player.snapshot(), self._now, list(self._pending)

    def restore(self, snap) -> None:
        state, player, self._now, pending = snap
        self.state.restore(state)
        self.player.restore(player)
        self._pending = list(pending)
