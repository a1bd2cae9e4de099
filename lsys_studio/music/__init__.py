"""Music: the event model every player produces and every sink consumes, plus the theory they share
(note names, durations, keys) and the General-MIDI program table."""

from lsys_studio.music.events import (
    CONDUCTOR_TYPES,
    DRUM_CHANNEL,
    ChannelEvent,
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
from lsys_studio.music.gm import GM_PROGRAMS, music21_instrument, program_name, program_number
from lsys_studio.music.theory import (
    DURATION_TABLE,
    DURATIONS,
    EN,
    HN,
    MAJOR,
    MINOR,
    QN,
    SN,
    TN,
    WN,
    XN,
    Key,
    NoteName,
    dotted,
    midi_to_name,
    note_to_midi,
    parse_note_name,
    triplet,
    tuplet,
)

__all__ = [
    "CONDUCTOR_TYPES", "DRUM_CHANNEL",
    "Event", "ChannelEvent", "Note", "ControlChange", "ProgramChange", "PitchBend", "ChannelPressure",
    "PolyPressure", "SysEx", "Tempo", "TimeSignature", "KeySignature", "Marker", "PlayerInfo", "Performance",
    "GM_PROGRAMS", "music21_instrument", "program_name", "program_number",
    "WN", "HN", "QN", "EN", "SN", "TN", "XN", "DURATIONS", "DURATION_TABLE", "dotted", "triplet", "tuplet",
    "MAJOR", "MINOR", "Key", "NoteName", "parse_note_name", "note_to_midi", "midi_to_name",
]
