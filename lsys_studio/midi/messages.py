"""The one table of MIDI byte layouts used here: channel voice, system common/real-time, MTC and clock.

Encoders (MTC and clock generators) and decoders (the chaser, the clock follower, the byte splitter)
all read these tables, so each layout is written down exactly once.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

from lsys_studio.timing.smpte import FrameRate, Timecode
from lsys_studio.timing.tempo import TimingError

__all__ = [
    "ALL_NOTES_OFF",
    "ALL_SOUND_OFF",
    "CHANNEL_MESSAGES",
    "CLOCK",
    "CONTINUE",
    "MAX_SYSEX",
    "MTC_RATE_CODES",
    "QUARTER_FRAME",
    "QUARTER_FRAME_PIECES",
    "SONG_POSITION",
    "START",
    "STOP",
    "SYSEX",
    "SYSEX_END",
    "SYSTEM_MESSAGES",
    "MessageLayout",
    "QuarterFramePiece",
    "assemble_quarter_frames",
    "decode_full_frame",
    "decode_song_position",
    "encode_full_frame",
    "encode_quarter_frame",
    "encode_song_position",
    "mtc_rate_code",
    "split_messages",
]


@dataclass(frozen=True, slots=True)
class MessageLayout:
    """A message kind: its status byte (high nibble for channel messages) and total length (None: SysEx)."""

    name: str
    status: int
    length: int | None
    what: str


SYSTEM_MESSAGES: dict[int, MessageLayout] = {
    row.status: row
    for row in (
        MessageLayout("sysex", 0xF0, None, "F0 <id> ... F7; MTC full frame is F0 7F dev 01 01 hh mm ss ff F7"),
        MessageLayout("quarter_frame", 0xF1, 2, "MTC quarter frame: F1 0nnn dddd (piece n, nibble d)"),
        MessageLayout("song_position", 0xF2, 3, "song position pointer in 16ths: F2 lsb7 msb7"),
        MessageLayout("song_select", 0xF3, 2, "F3 song"),
        MessageLayout("tune_request", 0xF6, 1, "F6"),
        MessageLayout("end_of_exclusive", 0xF7, 1, "F7 ends a SysEx"),
        MessageLayout("clock", 0xF8, 1, "timing clock, 24 per quarter note"),
        MessageLayout("start", 0xFA, 1, "start from song position 0"),
        MessageLayout("continue", 0xFB, 1, "continue from the current song position"),
        MessageLayout("stop", 0xFC, 1, "stop"),
        MessageLayout("active_sensing", 0xFE, 1, "keep-alive"),
        MessageLayout("reset", 0xFF, 1, "system reset"),
    )
}

CHANNEL_MESSAGES: dict[int, MessageLayout] = {
    row.status: row
    for row in (
        MessageLayout("note_off", 0x80, 3, "8c key velocity"),
        MessageLayout("note_on", 0x90, 3, "9c key velocity (velocity 0 is a note-off)"),
        MessageLayout("polytouch", 0xA0, 3, "Ac key pressure"),
        MessageLayout("control_change", 0xB0, 3, "Bc controller value"),
        MessageLayout("program_change", 0xC0, 2, "Cc program"),
        MessageLayout("aftertouch", 0xD0, 2, "Dc pressure"),
        MessageLayout("pitchwheel", 0xE0, 3, "Ec lsb7 msb7"),
    )
}

SYSEX, QUARTER_FRAME, SONG_POSITION, SYSEX_END = 0xF0, 0xF1, 0xF2, 0xF7
CLOCK, START, CONTINUE, STOP = 0xF8, 0xFA, 0xFB, 0xFC
ALL_SOUND_OFF, ALL_NOTES_OFF = 120, 123  # control numbers of the channel-mode messages
MAX_SYSEX = 4096  # longer SysEx is dropped by split_messages (its F7 was lost)

# --- MIDI Time Code ------------------------------------------------------------------------------------

MTC_RATE_CODES: dict[int, FrameRate] = {
    0: FrameRate.FPS_24,
    1: FrameRate.FPS_25,
    2: FrameRate.FPS_2997_DF,
    3: FrameRate.FPS_30,
}


def mtc_rate_code(rate: FrameRate) -> int:
    """The two rate bits for ``rate``; 29.97 non-drop has none of its own and is sent as 30 (code 3)."""
    if rate is FrameRate.FPS_2997_NDF:
        return 3
    return next(code for code, r in MTC_RATE_CODES.items() if r is rate)


@dataclass(frozen=True, slots=True)
class QuarterFramePiece:
    """Quarter-frame piece ``index`` carries ``(field >> shift) & mask`` in its low nibble."""

    index: int
    field: str  # "frames" | "seconds" | "minutes" | "hours" | "rate"
    shift: int
    mask: int


QUARTER_FRAME_PIECES: tuple[QuarterFramePiece, ...] = (
    QuarterFramePiece(0, "frames", 0, 0x0F),
    QuarterFramePiece(1, "frames", 4, 0x01),
    QuarterFramePiece(2, "seconds", 0, 0x0F),
    QuarterFramePiece(3, "seconds", 4, 0x03),
    QuarterFramePiece(4, "minutes", 0, 0x0F),
    QuarterFramePiece(5, "minutes", 4, 0x03),
    QuarterFramePiece(6, "hours", 0, 0x0F),
    QuarterFramePiece(7, "hours", 4, 0x01),  # bits 1-2 of piece 7 are the rate code (below)
)
_RATE_SHIFT_IN_PIECE_7 = 1


def _fields(tc: Timecode) -> dict[str, int]:
    return {"frames": tc.frames, "seconds": tc.seconds, "minutes": tc.minutes, "hours": tc.hours}


def encode_quarter_frame(piece: int, tc: Timecode) -> bytes:
    """``F1 0nnn dddd`` for piece ``piece`` (0-7) of timecode ``tc``."""
    row = QUARTER_FRAME_PIECES[piece]
    nibble = (_fields(tc)[row.field] >> row.shift) & row.mask
    if piece == 7:
        nibble |= mtc_rate_code(tc.rate) << _RATE_SHIFT_IN_PIECE_7
    return bytes((QUARTER_FRAME, (piece << 4) | nibble))


def assemble_quarter_frames(nibbles: list[int] | tuple[int, ...]) -> tuple[int, int, int, int, int]:
    """``(hours, minutes, seconds, frames, rate_code)`` from the eight nibbles of pieces 0-7."""
    values = {"frames": 0, "seconds": 0, "minutes": 0, "hours": 0}
    for row in QUARTER_FRAME_PIECES:
        values[row.field] |= (nibbles[row.index] & row.mask) << row.shift
    rate_code = (nibbles[7] >> _RATE_SHIFT_IN_PIECE_7) & 0x03
    return values["hours"], values["minutes"], values["seconds"], values["frames"], rate_code


_FULL_FRAME_HEAD = bytes((SYSEX, 0x7F))  # universal real-time; then device id, then 01 01
_FULL_FRAME_IDS = bytes((0x01, 0x01))  # sub-id 1: MIDI Time Code, sub-id 2: full message


def encode_full_frame(tc: Timecode, device: int = 0x7F) -> bytes:
    """``F0 7F dev 01 01 hh mm ss ff F7`` with the rate code in bits 5-6 of ``hh`` (device 7F: all)."""
    hh = (mtc_rate_code(tc.rate) << 5) | tc.hours
    return _FULL_FRAME_HEAD + bytes((device,)) + _FULL_FRAME_IDS + bytes(
        (hh, tc.minutes, tc.seconds, tc.frames, SYSEX_END))


def decode_full_frame(data: bytes) -> tuple[int, int, int, int, int] | None:
    """``(hours, minutes, seconds, frames, rate_code)`` of a full-frame SysEx, or None if it is not one."""
    if (len(data) != 10 or data[:2] != _FULL_FRAME_HEAD or data[3:5] != _FULL_FRAME_IDS
            or data[9] != SYSEX_END or any(b > 0x7F for b in data[5:9])):
        return None
    hh, mm, ss, ff = data[5:9]
    return hh & 0x1F, mm, ss, ff, (hh >> 5) & 0x03


def encode_song_position(sixteenths: int) -> bytes:
    """``F2 lsb msb``: song position in MIDI beats (sixteenth notes), 0-16383."""
    if not 0 <= sixteenths < 1 << 14:
        raise TimingError(f"song position {sixteenths} is outside 0-16383 sixteenths")
    return bytes((SONG_POSITION, sixteenths & 0x7F, sixteenths >> 7))


def decode_song_position(data: bytes) -> int | None:
    """Sixteenths of a song-position message, or None if it is not one."""
    if len(data) != 3 or data[0] != SONG_POSITION or data[1] > 0x7F or data[2] > 0x7F:
        return None
    return data[1] | (data[2] << 7)


def split_messages(data: bytes | bytearray | list[int]) -> Iterator[bytes]:
    """Whole messages in a byte stream, by the tables: real-time bytes may interrupt others; junk is skipped.

    A message cut short by a new status byte is dropped, as a MIDI receiver does; running status is
    honoured for channel messages. Never raises on bad input.
    """
    current: bytearray | None = None
    want: int | None = 0
    running: int | None = None
    for raw in data:
        byte = int(raw) & 0xFF
        if byte >= 0xF8:  # real-time: complete in itself, may sit inside any message
            if byte in SYSTEM_MESSAGES:
                yield bytes((byte,))
            continue
        if byte & 0x80:
            if byte == SYSEX_END and current is not None and current[0] == SYSEX:
                current.append(byte)
                yield bytes(current)
                current = None
                continue
            running = None
            layout = SYSTEM_MESSAGES.get(byte) or CHANNEL_MESSAGES.get(byte & 0xF0 if byte < 0xF0 else -1)
            if layout is None or byte == SYSEX_END:
                current = None
                continue
            current, want = bytearray((byte,)), layout.length
            if byte < 0xF0:
                running = byte
        elif current is None:
            if running is None:
                continue
            current, want = bytearray((running,)), CHANNEL_MESSAGES[running & 0xF0].length
            current.append(byte)
        else:
            current.append(byte)
            if current[0] == SYSEX and len(current) > MAX_SYSEX:
                current = None  # runaway SysEx (lost F7): forget it
                continue
        if current is not None and want is not None and len(current) == want:
            yield bytes(current)
            current = None
