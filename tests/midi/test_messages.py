"""The MIDI/MTC layout table: quarter-frame pieces, full frames, song position, the byte splitter."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from lsys_studio.midi.messages import (
    MTC_RATE_CODES,
    QUARTER_FRAME_PIECES,
    assemble_quarter_frames,
    decode_full_frame,
    decode_song_position,
    encode_full_frame,
    encode_quarter_frame,
    encode_song_position,
    mtc_rate_code,
    split_messages,
)
from lsys_studio.timing.smpte import FrameRate, Timecode, parse_timecode


def test_quarter_frame_pieces_of_a_known_timecode():
    tc = Timecode(1, 2, 3, 20, rate=FrameRate.FPS_25)  # frames 20 = 0x14, rate code 1
    pieces = [encode_quarter_frame(i, tc) for i in range(8)]
    assert [p[0] for p in pieces] == [0xF1] * 8
    assert [p[1] for p in pieces] == [0x04, 0x11, 0x23, 0x30, 0x42, 0x50, 0x61, 0x72]


@pytest.mark.parametrize("rate", list(MTC_RATE_CODES.values()))
@given(count=st.integers(0, 24 * 3600 * 24 - 1))
def test_quarter_frames_round_trip(rate, count):
    tc = Timecode.from_frames(count, rate)
    nibbles = [encode_quarter_frame(i, tc)[1] & 0x0F for i in range(8)]
    assert assemble_quarter_frames(nibbles) == (tc.hours, tc.minutes, tc.seconds, tc.frames, mtc_rate_code(rate))


def test_full_frame_layout_has_rate_bits_in_hours():
    msg = encode_full_frame(parse_timecode("01:00:00;00"))
    assert msg.hex(" ") == "f0 7f 7f 01 01 41 00 00 00 f7"
    assert decode_full_frame(msg) == (1, 0, 0, 0, 2)


@pytest.mark.parametrize("bad", [b"", bytes.fromhex("f07e7f0101410000 00f7"), bytes.fromhex("f07f7f0102410000 00f7"),
                                 bytes.fromhex("f07f7f01014100 00f7")])
def test_not_a_full_frame(bad):
    assert decode_full_frame(bad) is None


def test_rate_codes_and_2997_non_drop_sent_as_30():
    assert [mtc_rate_code(r) for r in MTC_RATE_CODES.values()] == [0, 1, 2, 3]
    assert mtc_rate_code(FrameRate.FPS_2997_NDF) == 3


def test_pieces_cover_every_field_bit():
    widths = {}
    for row in QUARTER_FRAME_PIECES:
        widths[row.field] = widths.get(row.field, 0) | (row.mask << row.shift)
    assert widths == {"frames": 0x1F, "seconds": 0x3F, "minutes": 0x3F, "hours": 0x1F}


def test_song_position_round_trip_and_range():
    assert encode_song_position(300) == bytes((0xF2, 300 & 0x7F, 300 >> 7))
    assert decode_song_position(encode_song_position(16383)) == 16383
    with pytest.raises(ValueError):
        encode_song_position(1 << 14)


def test_splitter_handles_running_status_real_time_and_sysex():
    stream = bytes.fromhex("90 3c 40 3e 40 f8 40 f1 21 f0 7f 7f f8 01 f7 fa 80 3c")
    # the running-status "40" is cut short by F1; F8 inside the SysEx comes out first; "80 3c" is unfinished
    assert [m.hex(" ") for m in split_messages(stream)] == [
        "90 3c 40", "90 3e 40", "f8", "f1 21", "f8", "f0 7f 7f 01 f7", "fa"]


def test_splitter_drops_interrupted_and_orphan_bytes():
    assert list(split_messages(bytes.fromhex("3c 40 f1 f2 01 02 f7 f5 f4 f9"))) == [bytes.fromhex("f2 01 02")]


@given(st.binary(max_size=300))
def test_splitter_never_raises_and_yields_well_formed_messages(data):
    for m in split_messages(data):
        assert m[0] & 0x80
        assert all(b < 0x80 for b in m[1:-1])
