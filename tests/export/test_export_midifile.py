"""Standard MIDI File export, read back with mido: conductor track, one track per player, matched
note-offs, the retrigger policy for overlapping notes, and the bytes of every message type."""

from __future__ import annotations

import mido
import pytest

from lsys_studio.export.midifile import to_midifile, write_midi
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

PPQ = 480


def absolute(track) -> list[tuple[int, mido.Message]]:
    out, now = [], 0
    for msg in track:
        now += msg.time
        out.append((now, msg))
    return out


def notes_of(track) -> list[tuple[int, int, int, int]]:
    """(on tick, off tick, channel, pitch) by pairing each note-on with the next note-off of its key."""
    sounding: dict[tuple[int, int], int] = {}
    out = []
    for tick, msg in absolute(track):
        key = (getattr(msg, "channel", -1), getattr(msg, "note", -1))
        if msg.type == "note_on" and msg.velocity > 0:
            assert key not in sounding, f"note-on {key} at {tick} while the key still sounds"
            sounding[key] = tick
        elif msg.type == "note_off" or (msg.type == "note_on" and msg.velocity == 0):
            assert key in sounding, f"note-off {key} at {tick} without a note-on"
            out.append((sounding.pop(key), tick, key[0], key[1]))
    assert not sounding, f"notes never switched off: {sounding}"
    return sorted(out)


def read_back(tmp_path, perf: Performance) -> mido.MidiFile:
    path = tmp_path / "out.mid"
    assert write_midi(perf, path) == str(path)
    return mido.MidiFile(path)


def melody() -> Performance:
    pitches = [60, 64, 60, 67, 60, 64, 64, 60, 67, 60, 60, 67, 60, 64, 64, 64, 64]  # the (11.2) melody
    return Performance(tuple(Note(float(i), 1.0, p, player="melody") for i, p in enumerate(pitches)),
                       title="Melody 11.2", players=(PlayerInfo("melody", 1, 0),))


def test_type_1_with_conductor_track_and_one_track_per_player(tmp_path):
    perf = Performance((Note(0, 1, 60, player="a"), Note(0, 1, 40, player="b", channel=2)), title="Duo")
    mid = read_back(tmp_path, perf)
    assert mid.type == 1 and mid.ticks_per_beat == PPQ
    assert [t.name for t in mid.tracks] == ["Duo", "a", "b"]
    assert not any(m.type in ("note_on", "note_off") for m in mid.tracks[0])


def test_melody_pitches_onsets_and_durations_in_ticks(tmp_path):
    mid = read_back(tmp_path, melody())
    got = notes_of(mid.tracks[1])
    assert [p for _on, _off, _ch, p in got] == [60, 64, 60, 67, 60, 64, 64, 60, 67, 60, 60, 67, 60, 64, 64, 64, 64]
    assert [on for on, *_ in got] == [i * PPQ for i in range(17)]
    assert all(off - on == PPQ for on, off, *_ in got)


def test_conductor_track_holds_defaults_when_the_performance_has_none(tmp_path):
    mid = read_back(tmp_path, melody())
    metas = [(t, m.type) for t, m in absolute(mid.tracks[0])]
    assert (0, "set_tempo") in metas and (0, "time_signature") in metas
    tempo = next(m for m in mid.tracks[0] if m.type == "set_tempo")
    assert tempo.tempo == 500_000  # 120 bpm
    assert mid.length == pytest.approx(8.5)  # 17 beats at 120 bpm


def test_conductor_track_tempo_time_key_and_markers(tmp_path):
    perf = Performance((
        Note(0, 8, 60, player="p"),
        Tempo(0, 90), Tempo(4, 150.5), TimeSignature(0, 3, 4), TimeSignature(3, 7, 8),
        KeySignature(0, -2), KeySignature(3, 3, "minor"), Marker(6, "Development", "section"),
    ), title="Conductor")
    track = read_back(tmp_path, perf).tracks[0]
    rows = [(t, m) for t, m in absolute(track) if m.type != "end_of_track"]
    assert [(t, m.type) for t, m in rows] == [
        (0, "track_name"), (0, "set_tempo"), (0, "time_signature"), (0, "key_signature"),
        (1440, "time_signature"), (1440, "key_signature"), (1920, "set_tempo"), (2880, "marker")]
    tempos = [m.tempo for _t, m in rows if m.type == "set_tempo"]
    assert tempos == [round(60e6 / 90), round(60e6 / 150.5)]
    sigs = [(m.numerator, m.denominator) for _t, m in rows if m.type == "time_signature"]
    assert sigs == [(3, 4), (7, 8)]
    assert [m.key for _t, m in rows if m.type == "key_signature"] == ["Bb", "F#m"]
    assert rows[-1][1].text == "Development"
    assert track[-1].type == "end_of_track"


def test_player_track_names_instrument_and_program(tmp_path):
    perf = Performance((Note(0, 1, 60, player="flute", channel=3),),
                       players=(PlayerInfo("flute", 3, 73),))
    track = read_back(tmp_path, perf).tracks[1]
    assert track.name == "flute"
    assert any(m.type == "instrument_name" and m.name == "Flute" for m in track)
    pc = next(m for m in track if m.type == "program_change")
    assert pc.bytes() == [0xC2, 73]


def test_explicit_program_change_at_zero_replaces_the_default(tmp_path):
    perf = Performance((ProgramChange(0, 19, player="p"), Note(0, 1, 60, player="p")),
                       players=(PlayerInfo("p", 1, 0),))
    programs = [m.program for m in read_back(tmp_path, perf).tracks[1] if m.type == "program_change"]
    assert programs == [19]


def test_drum_track_gets_no_program_change(tmp_path):
    perf = Performance((Note(0, 0.5, 36, player="kit", channel=10),), players=(PlayerInfo("kit", 10),))
    track = read_back(tmp_path, perf).tracks[1]
    assert not any(m.type == "program_change" for m in track)
    assert notes_of(track) == [(0, 240, 9, 36)]


def test_message_bytes_of_every_channel_event(tmp_path):
    perf = Performance((
        Note(0, 1, 60, velocity=90, release_velocity=33, channel=2, player="p"),
        ControlChange(0.5, 7, 100, channel=2, player="p"),
        ControlChange(0.5, 10, 0, channel=2, player="p"),
        ProgramChange(0.75, 41, channel=2, player="p"),
        PitchBend(1, 0, channel=2, player="p"),
        PitchBend(1.25, 8191, channel=2, player="p"),
        PitchBend(1.5, -8192, channel=2, player="p"),
        ChannelPressure(1.75, 64, channel=2, player="p"),
        PolyPressure(2, 60, 5, channel=2, player="p"),
        SysEx(2.5, (0x7E, 0x7F, 0x09, 0x01), player="p"),
    ), players=(PlayerInfo("p", 2, 0),))
    rows = [(t, m.bytes()) for t, m in absolute(read_back(tmp_path, perf).tracks[1]) if not m.is_meta]
    assert rows == [
        (0, [0xC1, 0]),  # the player's program
        (0, [0x91, 60, 90]),
        (240, [0xB1, 7, 100]),
        (240, [0xB1, 10, 0]),
        (360, [0xC1, 41]),
        (480, [0x81, 60, 33]),  # note-off with the release velocity, before events at the same tick
        (480, [0xE1, 0x00, 0x40]),
        (600, [0xE1, 0x7F, 0x7F]),
        (720, [0xE1, 0x00, 0x00]),
        (840, [0xD1, 64]),
        (960, [0xA1, 60, 5]),
        (1200, [0xF0, 0x7E, 0x7F, 0x09, 0x01, 0xF7]),
    ]


def test_tempo_meta_bytes(tmp_path):
    mid = read_back(tmp_path, Performance((Tempo(0, 120), Note(0, 1, 60))))
    tempo = next(m for m in mid.tracks[0] if m.type == "set_tempo")
    assert tempo.bytes() == [0xFF, 0x51, 0x03, 0x07, 0xA1, 0x20]


def test_note_off_precedes_note_on_at_the_same_tick(tmp_path):
    perf = Performance((Note(0, 1, 60), Note(1, 1, 60), Note(1, 1, 62), Note(0, 1, 62)))
    rows = [(t, m.type, m.note) for t, m in absolute(read_back(tmp_path, perf).tracks[1])
            if m.type in ("note_on", "note_off")]
    at_480 = [r for r in rows if r[0] == 480]
    assert [r[1] for r in at_480] == ["note_off", "note_off", "note_on", "note_on"]


def test_overlapping_same_pitch_notes_retrigger(tmp_path):
    # a long note, then the same key struck again while it sounds: the first is cut where the second
    # starts, and the key sounds until the later end; no note-off cuts the second note early
    perf = Performance((Note(0, 3, 60), Note(1, 1, 60), Note(0, 1, 64, channel=2), Note(0.5, 1, 64)))
    got = notes_of(read_back(tmp_path, perf).tracks[1])
    assert got == [(0, 480, 0, 60), (0, 480, 1, 64), (240, 720, 0, 64), (480, 1440, 0, 60)]


def test_identical_notes_at_one_tick_merge_into_the_loudest(tmp_path):
    perf = Performance((Note(0, 1, 60, velocity=50), Note(0, 2, 60, velocity=90)))
    track = read_back(tmp_path, perf).tracks[1]
    ons = [m for m in track if m.type == "note_on"]
    assert [(m.velocity) for m in ons] == [90]
    assert notes_of(track) == [(0, 960, 0, 60)]


def _union(spans):
    out = []
    for a, b in sorted(spans):
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return out


def test_dense_overlaps_keep_every_key_sounding_exactly_when_some_note_holds_it(tmp_path):
    import random

    rng = random.Random(7)
    notes = tuple(Note(rng.randrange(0, 64) / 4, rng.choice([0.1, 0.25, 1, 3]), rng.randrange(58, 64),
                       channel=rng.choice([1, 2]), player="p") for _ in range(400))
    got = notes_of(read_back(tmp_path, Performance(notes)).tracks[1])  # asserts on/off pairing
    for ch in (1, 2):
        for pitch in range(58, 64):
            want = [(round(n.start_beats * PPQ), round(n.end_beats * PPQ)) for n in notes
                    if n.channel == ch and n.pitch == pitch]
            have = [(on, off) for on, off, c, p in got if c == ch - 1 and p == pitch]
            assert _union(have) == _union(want)
            assert len({on for on, _ in have}) == len(have) == len({on for on, _ in want})


def test_tiny_notes_last_at_least_one_tick(tmp_path):
    got = notes_of(read_back(tmp_path, Performance((Note(0, 0.0001, 60),))).tracks[1])
    assert got == [(0, 1, 0, 60)]


def test_all_tracks_end_at_the_composition_end(tmp_path):
    perf = Performance((Note(0, 1, 60, player="a"), Note(0, 6, 40, player="b")))
    mid = read_back(tmp_path, perf)
    ends = [absolute(t)[-1] for t in mid.tracks]
    assert all(m.type == "end_of_track" for _t, m in ends)
    assert {t for t, _m in ends} == {6 * PPQ}


def test_non_latin_text_is_kept_readable(tmp_path):
    perf = Performance((Marker(0, "Thème — B"), Note(0, 1, 60, player="Ütz")), title="Sonate ♯1")
    mid = read_back(tmp_path, perf)
    assert mid.tracks[0].name == "Sonate ?1"
    assert mid.tracks[1].name == "Ütz"
    assert next(m for m in mid.tracks[0] if m.type == "marker").text == "Thème ? B"


def test_other_ppq(tmp_path):
    mid = to_midifile(Performance((Note(0.5, 1, 60),)), ppq=96)
    assert mid.ticks_per_beat == 96
    assert notes_of(mid.tracks[1]) == [(48, 144, 0, 60)]
