"""The studio's monitor mix: mute, solo, a volume factor and a pan shift per player, between the Conductor and the output.

Plain mido logic (no GUI): the studio's player panel sets it through the engine bridge, and any Conductor
can play through it because it works on messages by channel.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import mido

__all__ = ["ChannelMix", "Mixer"]


@dataclass(frozen=True)
class ChannelMix:
    """A player's monitor settings: mute, solo, a volume factor 0..1 applied to controller 7 and a pan
    shift -1..1 added to controller 10 (0: the music's own pan)."""

    mute: bool = False
    solo: bool = False
    volume: float = 1.0
    pan: float = 0.0


class Mixer:
    """A Sender between the Conductor and the output: mutes/solos players, scales their volume and shifts
    their pan (a timed output such as the built-in synth gets its ``send_at``/``cancel``/``pending`` too).

    Works on messages by channel, so any Conductor can play through it. Note-offs always pass (a note
    muted while sounding still ends); only note-ons of silenced channels are dropped.
    """

    def __init__(self, target=None) -> None:
        self.target = target
        self.channels: dict[str, int] = {}  # player -> channel 1-16
        self.mix: dict[str, ChannelMix] = {}
        self._silent: frozenset[int] = frozenset()
        self._factor: dict[int, float] = {}
        self._cc7: dict[int, int] = {}  # last volume the music asked for, per channel (0-15)
        self._pan: dict[int, float] = {}
        self._cc10: dict[int, int] = {}  # last pan the music asked for, per channel (0-15)
        self._lock = threading.Lock()

    def set_players(self, channels: dict[str, int]) -> None:
        self.channels = dict(channels)
        self._update()

    def set_mix(self, player: str, mix: ChannelMix) -> None:
        self.mix[player] = mix
        self._update()
        channel = self.channels.get(player)
        if channel is not None:
            ch = channel - 1
            self.send(mido.Message("control_change", channel=ch, control=7, value=self._cc7.get(ch, 100)))
            self.send(mido.Message("control_change", channel=ch, control=10, value=self._cc10.get(ch, 64)))

    def _update(self) -> None:
        solo = {p for p, m in self.mix.items() if m.solo}
        silent = set()
        for player, channel in self.channels.items():
            m = self.mix.get(player, ChannelMix())
            if m.mute or (solo and player not in solo):
                silent.add(channel - 1)
        self._silent = frozenset(silent)
        self._factor = {ch - 1: self.mix.get(p, ChannelMix()).volume for p, ch in self.channels.items()}
        self._pan = {ch - 1: self.mix.get(p, ChannelMix()).pan for p, ch in self.channels.items()}

    def _mixed(self, message):
        """``message`` as the mix wants it (volume scaled), or None when a muted player's note-on."""
        if message.type == "note_on" and message.velocity > 0 and message.channel in self._silent:
            return None
        if message.type == "control_change" and message.control == 7:
            self._cc7[message.channel] = message.value
            factor = self._factor.get(message.channel, 1.0)
            if factor != 1.0:
                message = message.copy(value=max(0, min(127, round(message.value * factor))))
        elif message.type == "control_change" and message.control == 10:
            self._cc10[message.channel] = message.value
            shift = self._pan.get(message.channel, 0.0)
            if shift:
                message = message.copy(value=max(0, min(127, round(message.value + shift * 64))))
        return message

    def send(self, message) -> object:
        target = self.target
        message = None if target is None else self._mixed(message)
        if message is None:
            return False
        with self._lock:
            return target.send(message)

    # a target that plays messages at their own times (the built-in synthesiser) is handed them early
    @property
    def lead_ns(self) -> int:
        return int(getattr(self.target, "lead_ns", 0) or 0)

    def send_at(self, deadline_ns, message) -> object:
        target = self.target
        message = self._mixed(message)
        if target is None or message is None:
            return False
        return target.send_at(deadline_ns, message) if hasattr(target, "send_at") else target.send(message)

    def cancel(self) -> None:
        cancel = getattr(self.target, "cancel", None)
        if cancel is not None:
            cancel()

    def pending(self) -> int:
        pending = getattr(self.target, "pending", None)
        return pending() if pending is not None else 0
