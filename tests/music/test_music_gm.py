"""General MIDI table: names <-> program bytes, and a notation instrument for every program."""

from __future__ import annotations

import pytest

from lsys_studio.music.gm import (
    GM_DRUMS,
    GM_PROGRAMS,
    drum_display,
    drum_instrument,
    music21_instrument,
    program_name,
    program_number,
)


def test_table_has_128_programs_with_unique_names():
    assert len(GM_PROGRAMS) == 128
    assert len({name for name, _ in GM_PROGRAMS}) == 128


@pytest.mark.parametrize(
    ("program", "name"),
    [(0, "Acoustic Grand Piano"), (19, "Church Organ"), (40, "Violin"), (56, "Trumpet"), (73, "Flute"),
     (80, "Lead 1 (square)"), (127, "Gunshot")],
)
def test_program_names(program, name):
    assert program_name(program) == name
    assert program_number(name) == program


def test_name_lookup_ignores_case_and_punctuation():
    assert program_number("alto sax") == 65
    assert program_number("ELECTRIC_GUITAR_JAZZ") == 26
    with pytest.raises(ValueError):
        program_number("kazoo")
    with pytest.raises(ValueError):
        program_name(128)


def test_every_program_has_a_music21_instrument_at_concert_pitch():
    for program in range(128):
        inst = music21_instrument(program, channel=3, name="p")
        assert inst.midiProgram == program
        assert inst.midiChannel == 2
        assert inst.partName == "p"
        assert inst.transposition is None


def test_drums_are_a_percussion_instrument_on_channel_10():
    inst = drum_instrument()
    assert inst.midiChannel == 9
    assert "Percussion" in inst.classes


def test_drum_map_covers_the_gm_percussion_keys():
    assert sorted(GM_DRUMS) == list(range(35, 82))
    assert GM_DRUMS[36][0] == "Bass Drum 1" and GM_DRUMS[81][0] == "Open Triangle"
    assert drum_display(36) == ("F4", "normal")
    assert drum_display(42) == ("G5", "x")
    assert drum_display(20) == ("B4", "normal")  # outside the map: middle of the staff
