"""Event model: units and ranges are checked on construction, the Performance container's helpers."""

from __future__ import annotations

import dataclasses

import pytest

from lsys_studio.music.events import (
    ChannelPressure,
    ControlChange,
    KeySignature,
    Marker,
    Note,
    Performance,
    PitchBend,
    PlayerInfo,
    PolyPressure,
    ProgramChange,
    SysEx,
    Tempo,
    TimeSignature,
)


def test_note_defaults_are_velocity_100_release_64_channel_1():
    n = Note(0.0, 1.0, 60)
    assert (n.velocity, n.release_velocity, n.channel, n.player, n.source) == (100, 64, 1, "", None)
    assert n.end_beats == 1.0


def test_events_are_frozen_and_slotted():
    n = Note(0.0, 1.0, 60)
    with pytest.raises(dataclasses.FrozenInstanceError):
        n.pitch = 61  # type: ignore[misc]
    assert not hasattr(n, "__dict__")
    assert not hasattr(Tempo(0, 120), "__dict__")


@pytest.mark.parametrize(
    "make",
    [
        lambda: Note(-0.5, 1, 60),
        lambda: Note(0, 0, 60),
        lambda: Note(0, float("nan"), 60),
        lambda: Note(0, 1, 128),
        lambda: Note(0, 1, 60, velocity=0),
        lambda: Note(0, 1, 60, velocity=128),
        lambda: Note(0, 1, 60, release_velocity=-1),
        lambda: Note(0, 1, 60, channel=0),
        lambda: Note(0, 1, 60, channel=17),
        lambda: Note(0, 1, 60.5),
        lambda: ControlChange(0, 128, 0),
        lambda: ControlChange(0, 7, 128),
        lambda: ProgramChange(0, 128),
        lambda: PitchBend(0, 8192),
        lambda: PitchBend(0, -8193),
        lambda: ChannelPressure(0, 200),
        lambda: PolyPressure(0, 60, 128),
        lambda: SysEx(0, (0x7E, 0x80)),
        lambda: SysEx(0, [1, 2]),
        lambda: Tempo(0, 0),
        lambda: Tempo(0, 2000),
        lambda: TimeSignature(0, 3, 3),
        lambda: TimeSignature(0, 0, 4),
        lambda: KeySignature(0, 8),
        lambda: KeySignature(0, 0, "dorian"),
        lambda: Marker(0, "x", "chapter"),
        lambda: PlayerInfo("p", 1, 128),
    ],
)
def test_out_of_range_values_raise_value_error(make):
    with pytest.raises(ValueError):
        make()


def test_range_limits_are_accepted():
    Note(0, 0.001, 0, velocity=1, release_velocity=0, channel=16)
    Note(0, 1, 127, velocity=127, release_velocity=127)
    PitchBend(0, -8192)
    PitchBend(0, 8191)
    SysEx(0, (0x7E, 0x7F, 0x09, 0x01))
    KeySignature(0, -7, "minor")
    TimeSignature(0, 7, 8)


def test_key_signature_names_its_tonic():
    ks = KeySignature(0, -3, "major")
    assert (ks.tonic_name, ks.tonic_pc) == ("E&", 3)
    assert KeySignature(0, 1, "minor").tonic_name == "E"


def test_time_signature_measure_length_in_beats():
    assert TimeSignature(0, 6, 8).measure_beats == 3.0
    assert TimeSignature(0, 3, 4).measure_beats == 3.0
    assert TimeSignature(0, 2, 2).measure_beats == 4.0


def _performance() -> Performance:
    return Performance(
        (
            Note(2, 1, 64, player="bass", channel=2),
            Note(0, 1, 60, player="lead"),
            ControlChange(0.5, 7, 100, player="lead"),
            Tempo(0, 60),
            Tempo(2, 120),
            KeySignature(0, 2),
            KeySignature(1, 1, player="bass"),
            Marker(1, "B", "section"),
        ),
        title="T",
        players=(PlayerInfo("lead", 1, 73),),
    )


def test_performance_sorts_events_by_start():
    starts = [e.start_beats for e in _performance().events]
    assert starts == sorted(starts)


def test_performance_notes_players_and_end():
    p = _performance()
    assert [n.pitch for n in p.notes()] == [60, 64]
    assert p.player_names() == ("lead", "bass")
    assert p.end_beats == 3.0
    assert len(p) == 8


def test_by_player_holds_channel_events_and_own_key_signatures():
    groups = _performance().by_player()
    assert [type(e).__name__ for e in groups["lead"]] == ["Note", "ControlChange"]
    assert [type(e).__name__ for e in groups["bass"]] == ["KeySignature", "Note"]


def test_conductor_events_are_tempo_time_global_keys_and_markers():
    names = sorted(type(e).__name__ for e in _performance().conductor_events())
    assert names == ["KeySignature", "Marker", "Tempo", "Tempo"]


def test_undeclared_player_gets_channel_from_its_events():
    info = _performance().player_info("bass")
    assert (info.name, info.channel, info.program) == ("bass", 2, 0)
    assert _performance().player_info("lead").program == 73


def test_seconds_follow_the_tempo_changes():
    p = _performance()
    assert p.seconds_at(2) == pytest.approx(2.0)  # two beats at 60 bpm
    assert p.end_seconds == pytest.approx(2.5)  # then one beat at 120 bpm
    assert Performance((Note(0, 4, 60),)).end_seconds == pytest.approx(2.0)  # 120 bpm by default


def test_between_selects_events_starting_in_a_half_open_range():
    starts = [e.start_beats for e in _performance().between(0.5, 2)]
    assert starts == [0.5, 1, 1]


def test_duplicate_player_names_are_rejected():
    with pytest.raises(ValueError):
        Performance((), players=(PlayerInfo("a"), PlayerInfo("a", 2)))
