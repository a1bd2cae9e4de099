"""The studio's monitor mix (``playback.mixer``): mute and solo drop only note-ons of silenced players' channels
(a note muted while sounding still ends); a player's volume factor scales the controller 7 the music sends and
its pan shift moves controller 10."""

from __future__ import annotations

import mido

from lsys_studio.playback.mixer import ChannelMix, Mixer


class Sink:
    """What a port receives (the Mixer's target is any object with ``send``)."""

    def __init__(self) -> None:
        self.got: list[mido.Message] = []

    def send(self, message: mido.Message) -> bool:
        self.got.append(message)
        return True


def _on(channel: int, note: int = 60) -> mido.Message:
    return mido.Message("note_on", channel=channel - 1, note=note, velocity=90)


def _off(channel: int, note: int = 60) -> mido.Message:
    return mido.Message("note_off", channel=channel - 1, note=note)


def test_mute_and_solo_silence_note_ons_but_let_note_offs_through():
    sink = Sink()
    mixer = Mixer(sink)
    mixer.set_players({"lead": 1, "bass": 2, "drums": 10})
    mixer.set_mix("bass", ChannelMix(mute=True))
    sink.got.clear()  # set_mix re-sends the channel's volume
    for m in (_on(1), _on(2), _off(2), _on(10)):
        mixer.send(m)
    assert [(m.type, m.channel) for m in sink.got] == [("note_on", 0), ("note_off", 1), ("note_on", 9)]
    mixer.set_mix("drums", ChannelMix(solo=True))
    sink.got.clear()
    for m in (_on(1), _on(2), _on(10), _off(1)):
        mixer.send(m)
    assert [(m.type, m.channel) for m in sink.got] == [("note_on", 9), ("note_off", 0)]


def test_a_volume_factor_and_a_pan_shift_change_the_musics_controllers_7_and_10_at_once():
    sink = Sink()
    mixer = Mixer(sink)
    mixer.set_players({"lead": 3})
    mixer.send(mido.Message("control_change", channel=2, control=7, value=100))
    mixer.send(mido.Message("control_change", channel=2, control=10, value=64))
    mixer.set_mix("lead", ChannelMix(volume=0.5, pan=-0.5))  # re-sends the music's last volume and pan, mixed
    mixer.send(mido.Message("control_change", channel=2, control=7, value=80))
    mixer.send(mido.Message("control_change", channel=2, control=10, value=10))
    assert [m.value for m in sink.got if m.type == "control_change" and m.control == 7] == [100, 50, 40]
    assert [m.value for m in sink.got if m.type == "control_change" and m.control == 10] == [64, 32, 0]
    assert Mixer().send(_on(1)) is False  # no port yet: nothing is sent
