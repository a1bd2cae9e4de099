"""Geometric sonification (11.4.2): the Hilbert curve of Figure 11-2 heard, and Soddell's angle mapping."""

import pytest

import lsys_studio
from lsys_studio.develop.engines import derive
from lsys_studio.errors import UsageError
from lsys_studio.interpret.sonify import parse_key, parse_range, scale_pitches, sonify, sonify_performance
from lsys_studio.interpret.turtle import Turtle, TurtleSettings
from lsys_studio.music.events import KeySignature, Tempo, TimeSignature
from lsys_studio.music.theory import Key


def hilbert(grammars, order):
    model = lsys_studio.load(grammars / "hilbert_11_2.lsys")
    return Turtle.for_model(model).interpret(derive(model, order), links=True)


def notes(geometry, **options):
    return [(n.start_beats, n.pitch, n.duration_beats) for n in sonify(geometry, **options)]


def test_hilbert_order_1_by_hand(grammars):
    # right along y = 0 (a note), up (no note), left along y = 1 (a note): C3 then D3, a beat each
    assert notes(hilbert(grammars, 1)) == [(0, 48, 1), (1, 50, 1)]


def test_hilbert_order_2_by_hand(grammars):
    # The order-2 curve visits (0,0) (0,1) (1,1) (1,0) (2,0) (3,0) (3,1) (2,1) (2,2) (3,2) (3,3) (2,3)
    # (1,3) (1,2) (0,2) (0,3). Its horizontal lines, in order: y=1 length 1; y=0 length 2 (two moves with
    # only turns between); y=1 length 1; y=2 length 1; y=3 length 2; y=2 length 1. Heights 0..3 are
    # C3 D3 E3 F3 in C major.
    assert notes(hilbert(grammars, 2)) == [(0, 50, 1), (1, 48, 2), (3, 50, 1), (4, 52, 1), (5, 53, 2),
                                           (7, 52, 1)]


def test_height_steps_follow_the_key_and_the_beats_per_step(grammars):
    got = notes(hilbert(grammars, 2), key=Key.from_tonic("G"), pitch_range=(55, 79), beats_per_step=0.5)
    assert got == [(0, 57, 0.5), (0.5, 55, 1), (1.5, 57, 0.5), (2, 59, 0.5), (2.5, 60, 1), (3.5, 59, 0.5)]


def test_a_curve_taller_than_the_range_is_scaled_to_fit(make_word):
    # a staircase 14 steps high in a range of 8 scale notes (C4..C5): two steps of height per scale step
    mods = []
    for _ in range(14):
        mods += ["-", "F", "+", "F"]  # right (a note), up
    g = Turtle().interpret(make_word(*mods, "-", "F"), links=True)  # 15 notes at heights 0..14
    pitches = [p for _t, p, _d in notes(g, pitch_range=(60, 72))]
    assert pitches == [60, 62, 62, 64, 64, 65, 65, 67, 67, 69, 69, 71, 71, 72, 72]


def test_pen_up_moves_are_rests_and_a_jump_back_splits_a_line(make_word):
    g = Turtle().interpret(make_word("-", "F", "f", "F", "[", "F", "]", "F"), links=True)
    # F at y=0 (1 beat), f rest, F: a new note after the rest; [F] one beat; after ']' the turtle jumps back
    assert notes(g) == [(0, 48, 1), (2, 48, 2), (4, 48, 1)]


def test_the_angles_mapping_by_hand(make_word):
    # up; turn left, two moves; turn right; a branch turning left; back on the stem, up again.
    # Strokes: up (C5), left (+1 step: D5, length 2), up (-1: C5), branch left (+1 from C5: D5),
    # after the branch: same heading but a branch point lies between: a new stroke, C5.
    g = Turtle().interpret(make_word("F", "+", "F", "F", "-", "F", "[", "+", "F", "]", "F"), links=True)
    assert notes(g, mapping="angles", pitch_range=(60, 84)) == [(0, 72, 1), (1, 74, 2), (3, 72, 1), (4, 74, 1),
                                                                (5, 72, 1)]


def test_angles_count_scale_steps_per_delta_and_pitch_counts_like_turning(make_word):
    g = Turtle(TurtleSettings(angle=30)).interpret(make_word("F", ("+", (60,)), "F", ("&", (30,)), "F",
                                                             ("^", (60,)), "F"), links=True)
    # up: C5; +60 = two steps up: E5; pitch down 30: one step down: D5; pitch up 60: two up: F5
    assert [p for _t, p, _d in notes(g, mapping="angles", pitch_range=(60, 84))] == [72, 76, 74, 77]


def test_scale_pitches_and_parsing():
    assert scale_pitches(Key.from_tonic("D"), 60, 72) == [61, 62, 64, 66, 67, 69, 71]
    assert parse_range("C3:C6") == (48, 84)
    assert parse_key("Am") == Key.from_tonic("A", "minor")
    assert parse_key("Eb") == parse_key("E&") == Key.from_tonic("E&")
    assert parse_key("f# minor") == Key.from_tonic("F#", "minor")
    with pytest.raises(UsageError, match=r"not a key: 'H'"):
        parse_key("H")
    with pytest.raises(UsageError, match=r"the low note must be below the high note"):
        parse_range("C6:C3")
    with pytest.raises(UsageError, match=r"write LOW:HIGH"):
        parse_range("C3")


def test_a_performance_has_tempo_metre_key_and_one_player(grammars):
    perf = sonify_performance(hilbert(grammars, 2), title="hilbert", bpm=90, key=Key.from_tonic("D"),
                              program=73)
    assert [type(e) for e in perf.events[:3]] == [Tempo, TimeSignature, KeySignature]
    assert perf.of_type(KeySignature)[0].sharps == 2
    assert perf.players[0].program == 73 and perf.players[0].name == "turtle"
    # D major's lowest note from C3 is C#3: heights 1 0 1 2 3 2 are D3 C#3 D3 E3 F#3 E3
    assert [n.pitch for n in perf.notes()] == [50, 49, 50, 52, 54, 52]


def test_an_unknown_mapping_is_refused(grammars):
    with pytest.raises(UsageError, match="unknown mapping 'colour'; choose one of height, angles"):
        sonify(hilbert(grammars, 1), mapping="colour")
