"""The studio's monitor mix: mute, solo and a volume factor per player, between the Conductor and the port.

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
    """A player's monitor settings: mute, solo and a volume factor 0..1 applied to controller 7."""

    mute: bool = False
    solo: bool = False
    volume: float = 1.0


class Mixer:
    """A Sender between the Conductor and the port: mutes/solos players and scales their volume.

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

    def _update(self) -> None:
        solo = {p for p, m in self.mix.items() if m.solo}
        silent = set()
        for player, channel in self.channels.items():
            m = self.mix.get(player, ChannelMix())
            if m.mute or (solo and player not in solo):
                silent.add(channel - 1)
        self._silent = frozenset(silent)
        self._factor = {ch - 1: self.mix.get(p, ChannelMix()).volume for p, ch in self.channels.items()}

    def send(self, message) -> object:
        target = self.target
        if target is None:
            return False
        if message.type == "note_on" and message.velocity > 0 and message.channel in self._silent:
            return False
        if message.type == "control_change" and message.control == 7:
            self._cc7[message.channel] = message.value
            factor = self._factor.get(message.channel, 1.0)
            if factor != 1.0:
                message = message.copy(value=max(0, min(127, round(message.value * factor))))
        with self._lock:
            return target.send(message)
