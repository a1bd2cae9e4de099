"""The cell world as a Development (lsys_studio.develop.protocol): ``advance(t)`` hands out the
interpreters' events, whatever the steps taken; snapshots for seeking. A part of
:class:`~.world.CellWorld`."""

from __future__ import annotations

import copy
import math

__all__ = ["Playback"]

_LOOKAHEAD = 256.0  # a note still sounding this far past the time asked for is cut there
_PROBE = 1024.0  # how far end_beats looks for the moment a piece stops changing
_PROBE_UPDATES = 20_000  # ... and how many cell updates it may spend looking


class Playback:
    """advance / now_beats / end_beats / players / snapshot / restore; mixed into the world."""

    def advance(self, t_beats: float) -> list:
        """Develop up to ``t_beats``; the interpreters' events starting in [previous, t_beats). A note
        that started before ``t_beats`` is handed out whole, so development may run ahead of it to its
        cell's death (at most to the end of the piece, or ``_LOOKAHEAD`` beats)."""
        end = self.limit_beats
        cap = end if end is not None else math.inf
        target = min(t_beats, cap)
        self.develop(target)
        if t_beats >= cap and not self._finished:
            for it in self.interpreters:
                it.finish(cap)
            self._finished = True
        ahead = max(target, self.now)
        while not self._finished and any(it.has_open(target) for it in self.interpreters):
            if ahead >= cap:
                for it in self.interpreters:
                    it.finish(cap)
                self._finished = True
                break
            if ahead - target >= _LOOKAHEAD or self._inert:
                cut = min(max(ahead, target + _LOOKAHEAD), cap)
                for it in self.interpreters:
                    it.split(cut)
                break
            ahead = min(ahead + 4.0, cap)
            self.develop(ahead)
        self._asked = max(self._asked, t_beats)
        out = []
        for it in self.interpreters:
            out.extend(it.take(target))
        out.sort(key=lambda e: e.start_beats)
        return out

    @property
    def now_beats(self) -> float:
        return self._asked

    @property
    def title(self) -> str:
        """The piece's title: the program's (:attr:`~lsys_studio.lang.program.Program.title`)."""
        return self.program.title

    @property
    def end_beats(self) -> float | None:
        if self.limit_beats is not None:
            return self.limit_beats
        if self.live is not None and not self.live.fixed:
            return None  # live inputs still arriving: where the piece stops changing is not known yet
        if self._probe is False:
            self._probe = self._probe_end()
        return self._probe

    def _probe_end(self) -> float | None:
        """Develop ahead (on a copy of the state, without interpreters) to the time the piece stops
        changing, if it does so within ``_PROBE`` beats and ``_PROBE_UPDATES`` cell updates; rate
        equations still running after 64 beats count as never stopping."""
        snap = self.snapshot()
        interpreters, self.interpreters = self.interpreters, []
        t, start, last = self.now, self.updates, None
        try:
            while t < _PROBE and self.updates - start < _PROBE_UPDATES:
                t += 16.0
                self.develop(t)
                if self._inert:
                    last = self.now
                    break
                if t >= 64.0 and self._ode is not None and (self._ode[1] or self._ode[3]):
                    break
        finally:
            self.interpreters = interpreters
            self.restore(snap)
        if last is None:
            return None
        return max(last, 1e-9)

    def players(self):
        out = []
        for it in self.interpreters:
            out.extend(getattr(it, "players", lambda: ())())
        return tuple(out)

    _STATE = ("root", "now", "_asked", "_tick", "_uid", "_heap", "_seq", "_versions", "_ticking", "_due",
              "_ncells", "warnings", "_warned", "_h", "_inert", "_finished", "updates", "_vectors", "_census")

    def snapshot(self):
        state = {k: getattr(self, k) for k in self._STATE}
        snap = copy.deepcopy(state)
        snap["rng"] = self.env.rng.getstate()
        snap["interpreters"] = [it.snapshot() for it in self.interpreters]
        return snap

    def restore(self, snap) -> None:
        state = copy.deepcopy({k: snap[k] for k in self._STATE})
        for k, v in state.items():
            setattr(self, k, v)
        self.env.rng.setstate(snap["rng"])
        for it, s in zip(self.interpreters, snap["interpreters"], strict=True):
            it.restore(s)
        self._ode_dirty = True
        self._ode = None
        self._segment = None
