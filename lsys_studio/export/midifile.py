"""Standard MIDI File export (type 1) with mido.

Track 0 is the conductor track (title, tempo, time and key signatures, markers); then one track per
player (name, program, notes, controllers, pitch bend, aftertouch, sysex). Beats become ticks at ``ppq``.

Overlapping notes of the same pitch on the same channel cannot be told apart by a receiver, so the policy
is *retrigger*: when a note starts while the same key is still sounding, the sounding note is ended at
that tick and the new one starts; the key then sounds until the later of the two ends. Every note-on thus
has exactly one note-off, and no note-off ever silences a note started after it. Identical notes at the
same tick are merged (loudest velocity). At one tick, note-offs come first, then sysex, program,
controller and pitch-bend messages, then note-ons, then aftertouch.
"""

from __future__ import annotations

import os
from collections.abc import Iterable

from lsys_studio.export.atomic import atomic_write
from lsys_studio.music import gm
from lsys_studio.music.events import (
    DEFAULT_BPM,
    ChannelPressure,
    ControlChange,
    Event,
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

__all__ = ["DEFAULT_PPQ", "to_midifile", "write_midi", "key_name", "resolve_overlaps"]

DEFAULT_PPQ = 480

# Order of messages that share a tick.
_OFF, _META, _SYSEX, _PROGRAM, _CONTROL, _BEND, _ON, _TOUCH = range(8)


def key_name(ks: KeySignature) -> str:
    """mido's key string for a key signature: 'C', 'Bb', 'F#m'."""
    return ks.tonic_name.replace("&", "b") + ("m" if ks.mode == "minor" else "")


def _text(text: str) -> str:
    """Meta-event text as SMF stores it (Latin-1); other characters become '?'."""
    return text.encode("latin-1", "replace").decode("latin-1")


def resolve_overlaps(notes: Iterable[Note], ppq: int = DEFAULT_PPQ) -> list[tuple[int, int, Note]]:
    """(on tick, off tick, note) after the retrigger policy above; each note lasts at least one tick."""
    by_key: dict[tuple[int, int], list[tuple[int, int, Note]]] = {}
    for n in notes:
        on = round(n.start_beats * ppq)
        off = max(on + 1, round(n.end_beats * ppq))
        by_key.setdefault((n.channel, n.pitch), []).append((on, off, n))
    out: list[tuple[int, int, Note]] = []
    for spans in by_key.values():
        spans.sort(key=lambda s: (s[0], -s[2].velocity))
        merged: list[list] = []
        for on, off, n in spans:
            if merged and merged[-1][0] == on:  # same key, same tick: one note, the longest
                merged[-1][1] = max(merged[-1][1], off)
                continue
            if merged and merged[-1][1] > on:  # still sounding: retrigger
                off = max(off, merged[-1][1])
                merged[-1][1] = on
            merged.append([on, off, n])
        out.extend((on, off, n) for on, off, n in merged)
    return out


def _player_messages(mido, info: PlayerInfo, events: Iterable[Event], ppq: int) -> list[tuple]:
    """(tick, order, sequence, message) for one player's track."""
    rows: list[tuple] = []
    seq = 0

    def add(tick: int, order: int, msg) -> None:
        nonlocal seq
        rows.append((tick, order, seq, msg))
        seq += 1

    notes = []
    has_program_at_0 = False
    for e in events:
        tick = round(e.start_beats * ppq)
        if isinstance(e, Note):
            notes.append(e)
        elif isinstance(e, ControlChange):
            add(tick, _CONTROL, mido.Message("control_change", channel=e.channel - 1, control=e.controller,
                                             value=e.value))
        elif isinstance(e, ProgramChange):
            has_program_at_0 |= tick == 0
            add(tick, _PROGRAM, mido.Message("program_change", channel=e.channel - 1, program=e.program))
        elif isinstance(e, PitchBend):
            add(tick, _BEND, mido.Message("pitchwheel", channel=e.channel - 1, pitch=e.value))
        elif isinstance(e, ChannelPressure):
            add(tick, _TOUCH, mido.Message("aftertouch", channel=e.channel - 1, value=e.value))
        elif isinstance(e, PolyPressure):
            add(tick, _TOUCH, mido.Message("polytouch", channel=e.channel - 1, note=e.pitch, value=e.value))
        elif isinstance(e, SysEx):
            add(tick, _SYSEX, mido.Message("sysex", data=e.data))
        elif isinstance(e, KeySignature):
            add(tick, _META, mido.MetaMessage("key_signature", key=key_name(e)))
    if not has_program_at_0 and not info.is_drums:
        add(0, _PROGRAM, mido.Message("program_change", channel=info.channel - 1, program=info.program))
    for on, off, n in resolve_overlaps(notes, ppq):
        ch = n.channel - 1
        add(on, _ON, mido.Message("note_on", channel=ch, note=n.pitch, velocity=n.velocity))
        add(off, _OFF, mido.Message("note_off", channel=ch, note=n.pitch, velocity=n.release_velocity))
    return rows


def _conductor_messages(mido, performance: Performance, ppq: int) -> list[tuple]:
    rows: list[tuple] = []
    events = performance.conductor_events()
    if not any(isinstance(e, Tempo) and round(e.start_beats * ppq) == 0 for e in events):
        rows.append((0, 0, len(rows), mido.MetaMessage("set_tempo", tempo=mido.bpm2tempo(DEFAULT_BPM))))
    if not any(isinstance(e, TimeSignature) and round(e.start_beats * ppq) == 0 for e in events):
        rows.append((0, 1, len(rows), mido.MetaMessage("time_signature", numerator=4, denominator=4)))
    for e in events:
        tick = round(e.start_beats * ppq)
        if isinstance(e, Tempo):
            msg = mido.MetaMessage("set_tempo", tempo=round(60_000_000 / e.bpm))
            rows.append((tick, 0, len(rows), msg))
        elif isinstance(e, TimeSignature):
            msg = mido.MetaMessage("time_signature", numerator=e.numerator, denominator=e.denominator)
            rows.append((tick, 1, len(rows), msg))
        elif isinstance(e, KeySignature):
            rows.append((tick, 2, len(rows), mido.MetaMessage("key_signature", key=key_name(e))))
        elif isinstance(e, Marker):
            rows.append((tick, 3, len(rows), mido.MetaMessage("marker", text=_text(e.text))))
    return rows


def _track(mido, name: str, rows: list[tuple], end_tick: int, extra_meta=()):
    track = mido.MidiTrack()
    track.append(mido.MetaMessage("track_name", name=_text(name), time=0))
    for meta in extra_meta:
        track.append(meta)
    rows.sort(key=lambda r: (r[0], r[1], r[2]))
    now = 0
    for tick, _order, _seq, msg in rows:
        track.append(msg.copy(time=tick - now))
        now = tick
    track.append(mido.MetaMessage("end_of_track", time=max(0, end_tick - now)))
    return track


def to_midifile(performance: Performance, ppq: int = DEFAULT_PPQ):
    """A ``mido.MidiFile`` (type 1) of ``performance``; all tracks end at the composition's end."""
    import mido

    by_player = performance.by_player()
    names = performance.player_names()
    player_rows = [(name, _player_messages(mido, performance.player_info(name), by_player.get(name, ()), ppq))
                   for name in names]
    conductor = _conductor_messages(mido, performance, ppq)
    end_tick = max([round(performance.end_beats * ppq)]
                   + [r[0] for _n, rows in player_rows for r in rows] + [r[0] for r in conductor])
    mid = mido.MidiFile(type=1, ticks_per_beat=ppq)
    mid.tracks.append(_track(mido, performance.title, conductor, end_tick))
    for name, rows in player_rows:
        info = performance.player_info(name)
        label = "Drums" if info.is_drums else gm.program_name(info.program)
        inst = mido.MetaMessage("instrument_name", name=label, time=0)
        mid.tracks.append(_track(mido, name, rows, end_tick, (inst,)))
    return mid


def write_midi(performance: Performance, path: str | os.PathLike, ppq: int = DEFAULT_PPQ) -> str:
    """Write ``performance`` as a Standard MIDI File (replaced only once fully written)."""
    mid = to_midifile(performance, ppq)
    with atomic_write(path, "wb") as f:
        mid.save(file=f)
    return os.fspath(path)
