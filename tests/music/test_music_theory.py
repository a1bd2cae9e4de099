"""Theory: thesis note names (11.6.2), Appendix B duration constants, keys and key-relative steps."""

from __future__ import annotations

import pytest

from lsys_studio.music.theory import (
    DURATION_TABLE,
    DURATIONS,
    EN,
    HN,
    QN,
    SN,
    TN,
    WN,
    XN,
    Key,
    dotted,
    midi_to_name,
    note_to_midi,
    parse_note_name,
    triplet,
    tuplet,
)


@pytest.mark.parametrize(
    ("name", "midi"),
    [("C4", 60), ("C", 60), ("c", 60), ("C#4", 61), ("e&", 63), ("B@3", 59), ("A", 69), ("G9", 127),
     ("C0", 12), ("B&&", 69), ("F##", 67), ("c#5", 73)],
)
def test_note_names_give_midi_pitches_with_c4_60(name, midi):
    assert note_to_midi(name) == midi


def test_register_default_applies_only_without_digit():
    assert note_to_midi("E", register=2) == 40
    assert note_to_midi("E5", register=2) == 76


def test_parsed_name_keeps_case_accidental_and_register():
    n = parse_note_name("e&3")
    assert (n.letter, n.accidental, n.register, n.upper, n.alter) == ("E", "&", 3, False, -1)
    assert str(n) == "e&3"
    assert parse_note_name("B@").accidental == "@"


@pytest.mark.parametrize("bad", ["H", "C-", "C#10", "", "Cb", "c 4", "#C"])
def test_bad_note_names_raise(bad):
    with pytest.raises(ValueError):
        parse_note_name(bad)


def test_out_of_midi_range_raises():
    with pytest.raises(ValueError):
        note_to_midi("A9")


def test_key_signature_applies_to_plain_letters_natural_cancels():
    g = Key(1)
    assert note_to_midi("F", key=g) == 66
    assert note_to_midi("F@", key=g) == 65
    assert note_to_midi("B", key=Key(-2)) == 70
    assert note_to_midi("E", key=Key(-2)) == 63


def test_duration_constants_of_appendix_b():
    assert (WN, HN, QN, EN, SN, TN, XN) == (4.0, 2.0, 1.0, 0.5, 0.25, 0.125, 0.0625)
    assert list(DURATIONS) == ["WN", "HN", "QN", "EN", "SN", "TN", "XN"]
    assert DURATION_TABLE[0] == WN and DURATION_TABLE[6] == XN


def test_dotted_triplet_and_tuplet_durations():
    assert dotted(QN) == 1.5
    assert dotted(QN, 2) == 1.75
    assert triplet(EN) == pytest.approx(1 / 3)
    assert tuplet(QN, 5, 4) == pytest.approx(0.8)
    with pytest.raises(ValueError):
        dotted(QN, -1)


@pytest.mark.parametrize(
    ("sharps", "mode", "tonic"),
    [(0, "major", "C"), (1, "major", "G"), (-3, "major", "E&"), (7, "major", "C#"), (0, "minor", "A"),
     (-1, "minor", "D"), (3, "minor", "F#"), (-7, "minor", "A&")],
)
def test_keys_by_sharps_name_their_tonic(sharps, mode, tonic):
    k = Key(sharps, mode)
    assert k.tonic_name == tonic
    assert Key.from_tonic(tonic, mode) == k


def test_scales_and_degrees():
    assert Key(0).scale == (0, 2, 4, 5, 7, 9, 11)
    assert Key(0, "minor").scale == (9, 11, 0, 2, 4, 5, 7)
    assert Key(1).degree_pitch(1) == 67  # G4
    assert Key(1).degree_pitch(8) == 79
    assert Key(0).degree_pitch(0) == 59  # the B below C4


def test_key_relative_steps_like_incN_x_n():
    c = Key(0)
    assert c.transpose(60, 3) == 64  # up a third: E
    assert c.transpose(60, 3, -1) == 63  # diminished by a semitone
    assert c.transpose(64, 3) == 67  # E -> G, a minor third in the key
    assert c.transpose(60, -2) == 59  # down a second
    assert c.transpose(60, 8) == 72  # an octave
    assert c.transpose(61, 2) == 63  # C# keeps its offset from C: D#
    assert c.transpose(60, 1) == 60 and c.transpose(60, 0) == 60
    assert Key(0, "minor").transpose(57, 3) == 60  # A minor: A -> C


def test_invalid_keys_raise():
    with pytest.raises(ValueError):
        Key(8)
    with pytest.raises(ValueError):
        Key(0, "lydian")
    with pytest.raises(ValueError):
        Key.from_tonic("D#", "major")


def test_midi_to_name_round_trip():
    for p in range(12, 128):  # register digits are 0-9: C0 = 12 is the lowest name
        assert note_to_midi(midi_to_name(p)) == p
        assert note_to_midi(midi_to_name(p, prefer_flats=True)) == p
    assert midi_to_name(61, prefer_flats=True) == "D&4"
