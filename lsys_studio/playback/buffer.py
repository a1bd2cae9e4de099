"""The Conductor's output buffer (thesis Figure 9-21): one interval's events as time-stamped MIDI messages.

:class:`Buffer` is allocated in the pre-processing stage, filled with :class:`~lsys_studio.playback.tevents.Timed`
items in the inner stage, and turned into :class:`Stamped` messages -- performance seconds and, in real
time, the monotonic nanosecond deadline -- in the post stage, which hands them to the scheduler.

:class:`LiveVoicing` turns items into messages the way the MIDI file export does, so a receiver hears what
the file holds: overlapping notes of one key *retrigger* (the sounding one ends where the new one starts
and the key sounds until the later end), identical notes at one instant merge, and at one instant note-offs
come first, then sysex, programs, controllers, pitch bend, note-ons, aftertouch.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import NamedTuple

import mido

from lsys_studio.music.events import (
    ChannelPressure,
    ControlChange,
    Event,
    InstantRank,
    Note,
    PitchBend,
    PolyPressure,
    ProgramChange,
    SysEx,
    instant_rank,
)
from lsys_studio.playback.tevents import END, START, Timed
from lsys_studio.timing.tempo import seconds_to_ns

__all__ = ["Buffer", "LiveVoicing", "Stamped", "event_message"]

_OFF, _ON = InstantRank.NOTE_OFF, InstantRank.NOTE_ON


class Stamped(NamedTuple):
    """A MIDI message and when it sounds: performance ``seconds``; ``deadline_ns`` None when offline."""

    seconds: float
    deadline_ns: int | None
    message: mido.Message


@dataclass
class Buffer:
    """One interval ``[start_s, end_s)`` of performance time: what was developed and what is to be sent.

    ``real_s`` is how long the interval lasts in real time and ``at_ns`` when ``start_s`` sounds (both None
    when the interval is not performed in real time: an offline render, the free-run ticker).
    """

    start_s: Fraction
    end_s: Fraction
    real_s: Fraction | None = None
    at_ns: int | None = None
    items: list[Timed] = field(default_factory=list)
    messages: list[Stamped] = field(default_factory=list)

    def deadline_ns(self, t_s: Fraction | float) -> int | None:
        """Monotonic ns at which performance time ``t_s`` sounds (None when offline)."""
        if self.at_ns is None or self.real_s is None:
            return None
        span = self.end_s - self.start_s
        scale = self.real_s / span if span else Fraction(1)
        if isinstance(t_s, float):  # an event's stamp: float arithmetic, exact to well below a ns
            return self.at_ns + round((t_s - float(self.start_s)) * float(scale) * 1e9)
        return self.at_ns + seconds_to_ns((t_s - self.start_s) * scale)

    def events(self) -> list[Event]:
        """The developed events that start in this interval, in order (no note ends, no chase events)."""
        return [item.event for item in self.items if item.kind == START]


def event_message(event: Event) -> mido.Message | None:
    """The message that plays a non-note channel event (or a note's note-on); None for conductor events."""
    if isinstance(event, Note):
        return mido.Message("note_on", channel=event.channel - 1, note=event.pitch, velocity=event.velocity)
    if isinstance(event, ControlChange):
        return mido.Message("control_change", channel=event.channel - 1, control=event.controller,
                            value=event.value)
    if isinstance(event, ProgramChange):
        return mido.Message("program_change", channel=event.channel - 1, program=event.program)
    if isinstance(event, PitchBend):
        return mido.Message("pitchwheel", channel=event.channel - 1, pitch=event.value)
    if isinstance(event, ChannelPressure):
        return mido.Message("aftertouch", channel=event.channel - 1, value=event.value)
    if isinstance(event, PolyPressure):
        return mido.Message("polytouch", channel=event.channel - 1, note=event.pitch, value=event.value)
    if isinstance(event, SysEx):
        return mido.Message("sysex", data=event.data)
    return None


class LiveVoicing:
    """Items to messages with the retrigger policy; tracks, per (channel, key), the notes not yet ended."""

    def __init__(self) -> None:
        self._open: dict[tuple[int, int], list] = {}  # key -> [notes started and not ended, last on seconds]

    def reset(self) -> None:
        """Forget every sounding note (after the scheduler has silenced them)."""
        self._open.clear()

    def sounding(self) -> set[tuple[int, int]]:
        """``(channel 1-16, pitch)`` of the keys held."""
        return set(self._open)

    def release(self, at_s: Fraction, like: Buffer) -> list[Stamped]:
        """Note-offs for every key held, at ``at_s`` (a loop's end: nothing sounds on past it); forgets them."""
        deadline = like.deadline_ns(at_s)
        out = [Stamped(float(at_s), deadline, mido.Message("note_off", channel=channel - 1, note=pitch, velocity=0))
               for channel, pitch in sorted(self._open)]
        self._open.clear()
        return out

    def messages(self, buffer: Buffer) -> list[Stamped]:
        """The messages of ``buffer.items`` (sorted by time), ordered within each instant."""
        rows: list[tuple[float, int, int, mido.Message]] = []
        for item in buffer.items:
            event = item.event
            if isinstance(event, Note):
                self._note(item, event, rows)
                continue
            message = event_message(event)
            if message is not None:
                rows.append((item.seconds, instant_rank(event), len(rows), message))
        rows.sort(key=lambda r: r[:3])
        return [Stamped(t, buffer.deadline_ns(t), m) for t, _, _, m in rows]

    def _note(self, item: Timed, note: Note, rows: list) -> None:
        key = (note.channel, note.pitch)
        held = self._open.get(key)
        t = item.seconds
        off = (t, _OFF, len(rows), mido.Message("note_off", channel=note.channel - 1, note=note.pitch,
                                                 velocity=note.release_velocity))
        if item.kind == END:
            if held is None:
                return  # started before a relocation: nothing of it sounds
            held[0] -= 1
            if held[0] == 0:
                del self._open[key]
                rows.append(off)
            return
        if held is not None:
            held[0] += 1
            if held[1] == t:
                return  # the same key at the same instant: one note, sounding until the later end
            rows.append(off)  # retrigger
            held[1] = t
        else:
            self._open[key] = [1, t]
        rows.append((t, _ON, len(rows), event_message(note)))
