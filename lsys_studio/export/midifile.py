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
from typing import Any

import mido

from lsys_studio.export.atomic import atomic_write
from lsys_studio.music import gm
from lsys_studio.music.events import (
    ChannelPressure,
    ControlChange,
    Event,
    InstantRank,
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
from lsys_studio.timing.tempo import DEFAULT_BPM

__all__ = ["DEFAULT_PPQ", "to_midifile", "write_midi", "key_name", "resolve_overlaps"]

DEFAULT_PPQ = 480

# Order of messages that share a tick (the same as in live playback).
_OFF, _META, _SYSEX, _PROGRAM, _CONTROL, _BEND, _ON, _TOUCH = (
    InstantRank.NOTE_OFF, InstantRank.META, InstantRank.SYSEX, InstantRank.PROGRAM, InstantRank.CONTROL,
    InstantRank.BEND, InstantRank.NOTE_ON, InstantRank.TOUCH)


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


_META_TYPES = frozenset({"set_tempo", "time_signature", "key_signature", "marker"})


class _Rows:
    """Messages of one track as (tick, order, sequence, type, fields), built into mido messages only
    once sorted. The events were range-checked when made, so mido's own checks are skipped (they were
    most of the export time)."""

    def __init__(self) -> None:
        self.rows: list[tuple] = []

    def add(self, tick: int, order: int, type_: str, **fields: Any) -> None:
        self.rows.append((tick, order, len(self.rows), type_, fields))

    def track(self, name: str, end_tick: int, extra_meta: Iterable[mido.MetaMessage] = ()) -> mido.MidiTrack:
        track = mido.MidiTrack()
        track.append(mido.MetaMessage("track_name", name=_text(name), time=0))
        track.extend(extra_meta)
        self.rows.sort(key=lambda r: (r[0], r[1], r[2]))
        now = 0
        for tick, _order, _seq, type_, fields in self.rows:
            cls = mido.MetaMessage if type_ in _META_TYPES else mido.Message
            track.append(cls(type_, skip_checks=True, time=tick - now, **fields))
            now = tick
        track.append(mido.MetaMessage("end_of_track", time=max(0, end_tick - now)))
        return track

    @property
    def last_tick(self) -> int:
        return max((r[0] for r in self.rows), default=0)


def _player_rows(info: PlayerInfo, events: Iterable[Event], ppq: int) -> _Rows:
    """One player's track: its channel events, sysex, own key signatures and notes."""
    rows = _Rows()
    add = rows.add
    notes = []
    has_program_at_0 = False
    for e in events:
        tick = round(e.start_beats * ppq)
        if isinstance(e, Note):
            notes.append(e)
        elif isinstance(e, ControlChange):
            add(tick, _CONTROL, "control_change", channel=e.channel - 1, control=e.controller, value=e.value)
        elif isinstance(e, ProgramChange):
            has_program_at_0 |= tick == 0
            add(tick, _PROGRAM, "program_change", channel=e.channel - 1, program=e.program)
        elif isinstance(e, PitchBend):
            add(tick, _BEND, "pitchwheel", channel=e.channel - 1, pitch=e.value)
        elif isinstance(e, ChannelPressure):
            add(tick, _TOUCH, "aftertouch", channel=e.channel - 1, value=e.value)
        elif isinstance(e, PolyPressure):
            add(tick, _TOUCH, "polytouch", channel=e.channel - 1, note=e.pitch, value=e.value)
        elif isinstance(e, SysEx):
            add(tick, _SYSEX, "sysex", data=e.data)
        elif isinstance(e, KeySignature):
            add(tick, _META, "key_signature", key=key_name(e))
    if not has_program_at_0 and not info.is_drums:
        add(0, _PROGRAM, "program_change", channel=info.channel - 1, program=info.program)
    for on, off, n in resolve_overlaps(notes, ppq):
        ch = n.channel - 1
        add(on, _ON, "note_on", channel=ch, note=n.pitch, velocity=n.velocity)
        add(off, _OFF, "note_off", channel=ch, note=n.pitch, velocity=n.release_velocity)
    return rows


def _conductor_rows(performance: Performance, ppq: int) -> _Rows:
    """Track 0: tempo (120 bpm and 4/4 unless given at beat 0), time and key signatures, markers."""
    rows = _Rows()
    events = performance.conductor_events()
    if not any(isinstance(e, Tempo) and round(e.start_beats * ppq) == 0 for e in events):
        rows.add(0, 0, "set_tempo", tempo=round(60_000_000 / DEFAULT_BPM))
    if not any(isinstance(e, TimeSignature) and round(e.start_beats * ppq) == 0 for e in events):
        rows.add(0, 1, "time_signature", numerator=4, denominator=4)
    for e in events:
        tick = round(e.start_beats * ppq)
        if isinstance(e, Tempo):
            rows.add(tick, 0, "set_tempo", tempo=round(60_000_000 / e.bpm))
        elif isinstance(e, TimeSignature):
            rows.add(tick, 1, "time_signature", numerator=e.numerator, denominator=e.denominator)
        elif isinstance(e, KeySignature):
            rows.add(tick, 2, "key_signature", key=key_name(e))
        elif isinstance(e, Marker):
            rows.add(tick, 3, "marker", text=_text(e.text))
    return rows


def to_midifile(performance: Performance, ppq: int = DEFAULT_PPQ) -> mido.MidiFile:
    """A ``mido.MidiFile`` (type 1) of ``performance``; all tracks end at the composition's end."""
    by_player = performance.by_player()
    players = [(name, performance.player_info(name)) for name in performance.player_names()]
    player_rows = [_player_rows(info, by_player.get(name, ()), ppq) for name, info in players]
    conductor = _conductor_rows(performance, ppq)
    end_tick = max([round(performance.end_beats * ppq), conductor.last_tick]
                   + [rows.last_tick for rows in player_rows])
    mid = mido.MidiFile(type=1, ticks_per_beat=ppq)
    mid.tracks.append(conductor.track(performance.title, end_tick))
    for (name, info), rows in zip(players, player_rows, strict=True):
        label = "Drums" if info.is_drums else gm.program_name(info.program)
        inst = mido.MetaMessage("instrument_name", name=_text(label), time=0)
        mid.tracks.append(rows.track(name, end_tick, (inst,)))
    return mid


def write_midi(performance: Performance, path: str | os.PathLike, ppq: int = DEFAULT_PPQ) -> str:
    """Write ``performance`` as a Standard MIDI File (replaced only once fully written)."""
    mid = to_midifile(performance, ppq)
    with atomic_write(path, "wb") as f:
        mid.save(file=f)
    return os.fspath(path)
