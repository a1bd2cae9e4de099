"""Relocation: re-develop a Development to any position from snapshots kept every few bars.

A seek (an MTC jump, a click on the time bar) must give exactly the music that playing through gives
(DESIGN: determinism). Developing from the axiom each time is exact but slow for a long piece, so a
:class:`Seeker` keeps a snapshot of the development at every multiple of ``every_beats`` it passes, and a
seek restores the last snapshot at or before the target and develops the rest of the way. Together with
each snapshot it keeps the :class:`ChannelState` (the program, controllers and pitch bend of each channel,
and the tempo changes so far), so that after a jump a synthesiser can be put in the state that playing
through would have left it in ("controller chase", as DAWs do).
"""

from __future__ import annotations

import bisect
import time
from collections.abc import Callable
from fractions import Fraction

from lsys_studio.music.events import (
    ChannelPressure,
    ControlChange,
    Event,
    PitchBend,
    ProgramChange,
    Tempo,
)
from lsys_studio.timing.tempo import Number, TimingError, as_fraction

__all__ = ["SNAPSHOT_BEATS", "ChannelState", "Seeker"]

SNAPSHOT_BEATS = 16  # four bars of 4/4 between snapshots
_CHANNEL_MODES = 120  # controllers 120-127 are channel-mode messages (all notes off, ...): never chased


class ChannelState:
    """What a receiver remembers of the events before a point, and the tempo changes so far."""

    __slots__ = ("bends", "controls", "pressures", "programs", "tempos")

    def __init__(self) -> None:
        self.programs: dict[int, ProgramChange] = {}
        self.controls: dict[tuple[int, int], ControlChange] = {}
        self.bends: dict[int, PitchBend] = {}
        self.pressures: dict[int, ChannelPressure] = {}
        self.tempos: list[Tempo] = []

    def copy(self) -> ChannelState:
        other = ChannelState()
        other.programs, other.controls = dict(self.programs), dict(self.controls)
        other.bends, other.pressures, other.tempos = dict(self.bends), dict(self.pressures), list(self.tempos)
        return other

    def update(self, events: list[Event]) -> None:
        """Take in events in the order they happen."""
        for e in events:
            kind = type(e)
            if kind is ControlChange:
                if e.controller < _CHANNEL_MODES:
                    self.controls[(e.channel, e.controller)] = e
            elif kind is ProgramChange:
                self.programs[e.channel] = e
            elif kind is PitchBend:
                self.bends[e.channel] = e
            elif kind is ChannelPressure:
                self.pressures[e.channel] = e
            elif kind is Tempo:
                self.tempos.append(e)

    def chase(self, at_beats: float) -> list[Event]:
        """The events that restore this state, all at ``at_beats``: programs, controllers, bends, pressures."""
        out: list[Event] = [ProgramChange(at_beats, e.program, e.channel, e.player) for e in self.programs.values()]
        out += [ControlChange(at_beats, e.controller, e.value, e.channel, e.player) for e in self.controls.values()]
        out += [PitchBend(at_beats, e.value, e.channel, e.player) for e in self.bends.values() if e.value]
        out += [ChannelPressure(at_beats, e.value, e.channel, e.player) for e in self.pressures.values()]
        return out


class Seeker:
    """A Development that can be moved anywhere: :meth:`advance` goes forward (keeping snapshots on the
    way), :meth:`seek` jumps, :meth:`prepare` indexes ahead so later seeks are quick.

    Positions are exact beats (``Fraction``). ``keep=False`` takes no snapshots (an offline render that
    never seeks); ``every_beats`` is the snapshot spacing; ``listener(events)`` sees every event developed
    (by advancing, seeking or indexing), so tempo changes can be learnt once and for all.
    """

    def __init__(self, development, every_beats: Number = SNAPSHOT_BEATS, keep: bool = True,
                 listener: Callable[[list[Event]], None] | None = None) -> None:
        self.development = development
        self.listener = listener
        self.every = as_fraction(every_beats)
        if self.every <= 0:
            raise TimingError(f"snapshot spacing must be positive, not {every_beats!r} beats")
        self.keep = keep
        self._marks: list[Fraction] = []  # beats of the snapshots, ascending
        self._snaps: list[tuple[object, ChannelState]] = []
        self.reset()

    @property
    def marks(self) -> tuple[Fraction, ...]:
        """Beats at which snapshots are held."""
        return tuple(self._marks)

    def reset(self) -> None:
        """Back to beat 0 (the development's own reset)."""
        self.development.reset()
        self.state = ChannelState()
        self.now = Fraction(0)
        self._keep()

    def _keep(self) -> None:
        if self.keep and (not self._marks or self.now > self._marks[-1]):
            self._marks.append(self.now)
            self._snaps.append((self.development.snapshot(), self.state.copy()))

    def keep_here(self) -> None:
        """Keep a snapshot where the development is now, off the grid too (a loop's start: each wrap then
        restores it instead of developing from the snapshot before it)."""
        if not self.keep or self.now in self._marks:
            return
        i = bisect.bisect_left(self._marks, self.now)
        self._marks.insert(i, self.now)
        self._snaps.insert(i, (self.development.snapshot(), self.state.copy()))

    def advance(self, t_beats: Number) -> list[Event]:
        """Develop forward to ``t_beats``: the events starting in [now, t_beats)."""
        t = as_fraction(t_beats)
        out: list[Event] = []
        while self.now < t:
            grid = (self.now // self.every + 1) * self.every
            step = min(t, grid)
            events = self.development.advance(float(step))
            self.state.update(events)
            if self.listener is not None and events:
                self.listener(events)
            out.extend(events)
            self.now = step
            if step == grid:
                self._keep()
        return out

    def forget_after(self, t_beats: Number) -> None:
        """Drop the snapshots after ``t_beats`` (live inputs there have changed: they no longer hold)."""
        t = as_fraction(t_beats)
        i = bisect.bisect_right(self._marks, t)
        del self._marks[i:], self._snaps[i:]

    def seek(self, t_beats: Number) -> ChannelState:
        """Re-develop to ``t_beats`` (from the nearest snapshot before it); the state there."""
        t = max(as_fraction(t_beats), Fraction(0))
        i = bisect.bisect_right(self._marks, t) - 1
        mark = self._marks[i] if i >= 0 else None
        if not (self.now <= t and (mark is None or self.now >= mark)):  # else just carry on from here
            if mark is None:
                self.reset()
            else:
                snap, state = self._snaps[i]
                self.development.restore(snap)
                self.state, self.now = state.copy(), mark
        self.advance(t)
        return self.state

    def prepare(self, until_beats: Number, budget_s: float | None = None) -> bool:
        """Keep snapshots up to ``until_beats`` (developing ahead, then coming back); True when done.

        With ``budget_s`` it stops after about that much work, so an idle thread can index in pieces.
        """
        if not self.keep:
            return True
        until = as_fraction(until_beats)
        if self._marks[-1] + self.every > until:
            return True
        here = self.now
        began = time.perf_counter()
        self.seek(self._marks[-1])
        while self.now + self.every <= until:
            self.advance(self.now + self.every)
            if budget_s is not None and time.perf_counter() - began > budget_s:
                break
        self.seek(here)
        return self._marks[-1] + self.every > until
