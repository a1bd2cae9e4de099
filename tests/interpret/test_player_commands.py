"""Each command of the player's table (Appendix B, 11.6.2, 11.7.1), rendered to a Standard MIDI File and read
back with mido: the exact bytes it produces, with and without its parameters (the Appendix B defaults)."""

from __future__ import annotations

import pytest

from lsys_studio.music.commands import BY_NAME, COMMANDS, reference_markdown

PC0 = (0, (0xC0, 0))  # the writer's program change at a track's start (after metas and sysex of tick 0)


def on(tick, pitch, vel=100, ch=0):
    return tick, (0x90 | ch, pitch, vel)


def off(tick, pitch, vel=64, ch=0):
    return tick, (0x80 | ch, pitch, vel)


def note(pitch, start=0, length=480, vel=100, rel=64, ch=0):
    return [on(start, pitch, vel, ch), off(start + length, pitch, rel, ch)]


def key_meta(tick, sharps, minor=0):
    return tick, (0xFF, 0x59, 0x02, sharps & 0xFF, minor)


def tempo_meta(tick, microseconds):
    return tick, (0xFF, 0x51, 0x03, microseconds >> 16, (microseconds >> 8) & 0xFF, microseconds & 0xFF)


# (command, program axiom, track, expected (tick, bytes) rows of that track)
CASES = [
    ("absN", "absN(62) N", 1, [PC0, *note(62)]),
    ("absN", "absN N", 1, [PC0, *note(1)]),
    ("incN", "incN(2) N", 1, [PC0, *note(62)]),
    ("incN", "incN(-3) N", 1, [PC0, *note(57)]),
    ("incN", "incN N", 1, [PC0, *note(61)]),
    ("incN", "incN(3, 0) N", 1, [PC0, *note(64)]),
    ("incN", "incN(3, -1) N", 1, [PC0, *note(63)]),
    ("incN", "incN(3, 1) N", 1, [PC0, *note(65)]),
    ("incN", "key(-3) incN(3, 0) N", 1, [key_meta(0, -3), PC0, *note(63)]),
    ("N", "N(0.5, 0.25)", 1, [PC0, *note(60, vel=64, rel=32)]),
    ("N", "N", 1, [PC0, *note(60)]),
    ("velN", "velN(0.5) N", 1, [PC0, *note(60, vel=64)]),
    ("velN", "velN N", 1, [PC0, *note(60, vel=127)]),
    ("velR", "velR(0.5) N", 1, [PC0, *note(60, rel=64)]),
    ("velR", "velR N", 1, [PC0, *note(60, rel=127)]),
    ("velR", "velR(0) N", 1, [PC0, *note(60, rel=0)]),
    ("R", "R(2) N", 1, [PC0, *note(36)]),
    ("R", "R N", 1, [PC0, *note(24)]),
    ("incR", "incR(-1) N", 1, [PC0, *note(48)]),
    ("incR", "incR N", 1, [PC0, *note(72)]),
    ("NR", "NR(7) N", 1, [PC0, *note(67)]),
    ("NR", "NR N", 1, [PC0, *note(61)]),
    ("key", "key(2) F", 1, [key_meta(0, 2), PC0, *note(66)]),
    ("key", "key(2) key F", 1, [key_meta(0, 2), key_meta(0, 0), PC0, *note(65)]),
    ("keyR", "key(2) keyR(-3) B", 1, [key_meta(0, 2), key_meta(0, -1), PC0, *note(70)]),
    ("keyR", "key(1) keyR F", 1, [key_meta(0, 1), key_meta(0, 1), PC0, *note(66)]),
    ("chan", "chan(3) C", 1, [PC0, *note(60, ch=2)]),
    ("chan", "chan(3) chan C", 1, [PC0, *note(60)]),
    ("vol", "vol(0.5)", 1, [PC0, (0, (0xB0, 7, 64))]),
    ("vol", "vol", 1, [PC0, (0, (0xB0, 7, 127))]),
    ("pan", "pan(0)", 1, [PC0, (0, (0xB0, 10, 0))]),
    ("pan", "pan", 1, [PC0, (0, (0xB0, 10, 64))]),
    ("expr", "expr(1)", 1, [PC0, (0, (0xB0, 11, 127))]),
    ("expr", "expr", 1, [PC0, (0, (0xB0, 11, 0))]),
    ("cc", "cc(74, 0.25)", 1, [PC0, (0, (0xB0, 74, 32))]),
    ("cc", "cc(7, 0.5)", 1, [PC0, (0, (0xB0, 7, 64))]),  # the same bytes as vol(0.5)
    ("cc", "cc(10, 0.5)", 1, [PC0, (0, (0xB0, 10, 64))]),  # the same bytes as pan(0.5)
    ("cc", "cc", 1, [PC0, (0, (0xB0, 1, 0))]),
    ("pc", "pc(41)", 1, [(0, (0xC0, 40))]),
    ("pc", "pc", 1, [(0, (0xC0, 0))]),
    ("pc", "C pc(74) C", 1, [PC0, on(0, 60), off(480, 60), (480, (0xC0, 73)), on(480, 60), off(960, 60)]),
    ("pb", "pb(1)", 1, [PC0, (0, (0xE0, 0x7F, 0x7F))]),
    ("pb", "pb(0)", 1, [PC0, (0, (0xE0, 0x00, 0x00))]),
    ("pb", "pb", 1, [PC0, (0, (0xE0, 0x00, 0x40))]),
    ("at", "at(0.5)", 1, [PC0, (0, (0xA0, 60, 64))]),
    ("at", "c + at", 1, [PC0, (0, (0xA0, 61, 0))]),
    ("bpm", "C bpm(90) C", 0, [tempo_meta(0, 500000), tempo_meta(480, 666667)]),
    ("bpm", "C bpm(60) bpm C", 0, [tempo_meta(0, 500000), tempo_meta(480, 1000000), tempo_meta(480, 500000)]),
    # a ramp of one step (1/16 beat = 30 ticks): the logarithmic mean of 120 and 60, 60 / ln 2 = 86.56 bpm
    ("bpmTo", "C bpmTo(60, 0.0625) C", 0, [tempo_meta(0, 500000), tempo_meta(480, 693147),
                                           tempo_meta(510, 1000000)]),
    ("gate", "gate(0.5) C D", 1, [PC0, *note(60, length=240), *note(62, 480, 240)]),
    ("stac", "stac C D", 1, [PC0, *note(60, length=240), *note(62, 480)]),
    ("ten", "gate(0.5) ten C D", 1, [PC0, *note(60), *note(62, 480, 240)]),
    ("acc", "velN(0.5) acc(2) C D E", 1, [PC0, *note(60, vel=84), *note(62, 480, vel=84), *note(64, 960, vel=64)]),
    ("slur", "gate(0.5) slur(2) C D E", 1, [PC0, *note(60), *note(62, 480), *note(64, 960, 240)]),
    ("sysex", "sysex(67, 16, 1)", 1, [(0, (0xF0, 67, 16, 1, 0xF7)), PC0]),
    ("sysex", "sysex(126, 127, 9, 1)", 1, [(0, (0xF0, 126, 127, 9, 1, 0xF7)), PC0]),
    ("WN", "WN C", 1, [PC0, *note(60, length=1920)]),
    ("HN", "HN C", 1, [PC0, *note(60, length=960)]),
    ("QN", "EN QN C", 1, [PC0, *note(60, length=480)]),
    ("EN", "EN C", 1, [PC0, *note(60, length=240)]),
    ("SN", "SN C", 1, [PC0, *note(60, length=120)]),
    ("TN", "TN C", 1, [PC0, *note(60, length=60)]),
    ("XN", "XN C", 1, [PC0, *note(60, length=30)]),
    ("dur", "dur(1.5) C", 1, [PC0, *note(60, length=720)]),
    ("dur", "EN dur C", 1, [PC0, *note(60, length=480)]),
    ("durI", "durI(3) C", 1, [PC0, *note(60, length=240)]),
    ("durI", "EN durI C", 1, [PC0, *note(60, length=480)]),
    ("dot", "dot C D", 1, [PC0, *note(60, length=720), *note(62, start=720)]),
    ("dot", "dot(2) C D E", 1, [PC0, *note(60, length=720), *note(62, 720, 720), *note(64, 1440)]),
    ("trip", "EN trip C D E F", 1, [PC0, *note(60, 0, 160), *note(62, 160, 160), *note(64, 320, 160),
                                    *note(65, 480, 240)]),
    ("trip", "trip(2) C D E", 1, [PC0, *note(60, 0, 320), *note(62, 320, 320), *note(64, 640)]),
    ("tie", "tie C D E", 1, [PC0, *note(60, 0, 960), *note(64, 960)]),
    ("tie", "tie(3) C , (D F) G", 1, [PC0, *note(60, 0, 1440), *note(67, 1440)]),
    (".", "d .", 1, [PC0, *note(62)]),
    (".", ".(1)", 1, [PC0, *note(60, length=960)]),
    (",", ", C", 1, [PC0, *note(60, start=480)]),
    (",", ",(0) C", 1, [PC0, *note(60, start=1920)]),
    ("+", "+ + .", 1, [PC0, *note(62)]),
    ("-", "- .", 1, [PC0, *note(59)]),
    ("[", "[ + vol(0.5) ] .", 1, [PC0, (0, (0xB0, 7, 64)), *note(60)]),
    ("]", "vol(1) [ vol(0) ] .", 1, [PC0, (0, (0xB0, 7, 127)), (0, (0xB0, 7, 0)), (0, (0xB0, 7, 127)),
                                     *note(60)]),
    ("(", "(C G) E", 1, [PC0, on(0, 60), on(0, 67), off(480, 60), off(480, 67), *note(64, 480)]),
    (")", "(C HN G) E", 1, [PC0, on(0, 60), on(0, 67), off(480, 60), off(960, 67), *note(64, 960, 960)]),  # HN stays current
    ("A-G", "C D#3 e& . B@", 1, [PC0, *note(60), *note(51, 480), *note(51, 960), *note(59, 1440)]),
    ("A-G", "C(1) D", 1, [PC0, *note(60, length=960), *note(62, 960)]),
]


@pytest.mark.parametrize("command, axiom, track, expected", CASES,
                         ids=[f"{c[0]}: {c[1]}" for c in CASES])
def test_command_produces_these_midi_bytes(render, midi_rows, command, axiom, track, expected):
    _summary, paths = render(f"axiom: {axiom};\n", steps=0)
    rows = [(tick, data) for t, tick, data in midi_rows(paths["midi"])
            if t == track and (track == 1 or data[:2] == (0xFF, 0x51))]
    assert rows == expected


def test_every_command_in_the_table_has_a_midi_bytes_case():
    assert {c.name for c in COMMANDS} == {case[0] for case in CASES}


def test_a_command_without_data_sends_nothing_and_warns(render, midi_rows):
    summary, paths = render("axiom: sysex C;\n", steps=0)
    assert [d for t, _tick, d in midi_rows(paths["midi"]) if t == 1] == [(0xC0, 0), (0x90, 60, 100),
                                                                         (0x80, 60, 64)]
    assert any("sysex needs at least one data byte" in w.message for w in summary.warnings)


@pytest.mark.parametrize("axiom, message", [
    ("velN(2) N", "velN(x): x = 2 is outside 0..1; clamped to 1"),
    ("chan(17) N", "chan(n): n = 17 is outside 1..16; clamped to 16"),
    ("R(12) N", "R(x): x = 12 is outside 0..9; clamped to 9"),
    ("pc(200)", "pc(n): n = 200 is outside 1..128; clamped to 128"),
    ("cc(130, 0.5)", "cc(n, v): n = 130 is outside 0..127; clamped to 127"),
    ("bpm(2000) C", "bpm(x): x = 2000 is outside 3.6..1000; clamped to 1000"),
    ("key(9)", "key(n): n = 9 is outside -7..7; clamped to 7"),
    ("absN(60, 2) N", "absN(x) takes at most 1 parameter; the extra ones are ignored"),
])
def test_out_of_range_parameters_are_clamped_with_a_warning_at_the_module(render, axiom, message):
    summary, _paths = render(f"// a comment line\naxiom: C {axiom};\n", steps=0)
    (w,) = [w for w in summary.warnings if message in w.message]
    assert w.severity == "warning" and w.line == 2 and w.column > 7
    assert "[player: module 2 of step 0" in w.message


def test_clamped_velocity_reaches_the_file_at_the_limit(render, midi_notes):
    _summary, paths = render("axiom: velN(5) C chan(40) D;\n", steps=0)
    assert [(n[2], n[3], n[4]) for n in midi_notes(paths["midi"])] == [(60, 127, 1), (62, 127, 16)]


def test_reference_table_documents_every_command():
    text = reference_markdown()
    for c in BY_NAME.values():
        assert f"`{c.signature}`" in text.replace("\\|", "|")
    assert "`A-G(i)`" in text
