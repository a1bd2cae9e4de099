"""Compositions (thesis 11.6.2): players voicing L-systems, deriving in step, interpretation modes, and the
Development protocol they implement."""

from __future__ import annotations

import pytest

from lsys_studio.develop.engines import derive
from lsys_studio.develop.protocol import Development
from lsys_studio.errors import SourceError
from lsys_studio.interpret import LSystemComposition, development_for, perform
from lsys_studio.lang.lsys_parser import parse_lsys
from lsys_studio.music.events import Marker, PlayerInfo, ProgramChange, Tempo, TimeSignature

TWO_SYSTEMS = """
set steps = 2;
lsystem melody { axiom: C; C -> C E; E -> G; }
lsystem bass { axiom: WN c2 .; }
player lead: melody, program "Flute", velocity 0.5;
player low: bass, channel 5, program 33;
"""


def notes_of(perf, player=None):
    return [(n.start_beats, n.duration_beats, n.pitch, n.channel) for n in perf.notes()
            if player is None or n.player == player]


def play(text, **options):
    return perform(development_for(parse_lsys(text, "piece.lsys"), **options))


def test_a_plain_file_is_a_one_player_composition():
    perf = play("set steps = 2;\naxiom: C;\nC -> C E;\n")
    assert perf.players == (PlayerInfo("player", 1, 0),)
    assert [n[2] for n in notes_of(perf)] == [60, 60, 64, 60, 64, 64]


def test_players_sharing_an_lsystem_have_their_own_voicing():
    perf = play("""set steps = 1;
axiom: C D;
C -> C E;
player high, program "Violin", transpose 12;
player low, channel 3, program 43, transpose -24, velocity 0.25;
""")
    assert perf.players == (PlayerInfo("high", 1, 40), PlayerInfo("low", 3, 42))
    high, low = notes_of(perf, "high"), notes_of(perf, "low")
    assert [(s, p) for s, _d, p, _c in high] == [(0, 72), (1, 74), (2, 72), (3, 76), (4, 74)]
    assert [(s, p + 36) for s, _d, p, _c in low] == [(s, p) for s, _d, p, _c in high]
    assert {n.channel for n in perf.notes() if n.player == "low"} == {3}
    assert {n.velocity for n in perf.notes() if n.player == "low"} == {32}
    programs = [(e.player, e.program, e.channel, e.start_beats) for e in perf.of_type(ProgramChange)]
    assert programs == [("high", 40, 1, 0.0), ("low", 42, 3, 0.0)]


def test_players_with_their_own_lsystems_derive_in_step():
    perf = play(TWO_SYSTEMS)
    # step k starts for both players when the longer part of step k-1 has ended (the bass: 4 beats)
    assert [(s, p) for s, _d, p, _c in notes_of(perf, "lead")] == [(0, 60), (4, 60), (5, 64), (8, 60), (9, 64),
                                                                  (10, 67)]
    assert [(s, d, p, c) for s, d, p, c in notes_of(perf, "low")] == [(0, 4, 36, 5), (4, 4, 36, 5), (8, 4, 36, 5)]
    assert [(m.start_beats, m.text) for m in perf.of_type(Marker)] == [(0, "step 0"), (4, "step 1"), (8, "step 2")]
    assert {m.kind for m in perf.of_type(Marker)} == {"section"}
    assert perf.end_beats == 12


def test_a_fixed_step_length_cuts_longer_parts():
    perf = play(TWO_SYSTEMS.replace("set steps = 2;", "set steps = 2; set step_beats = 2;"))
    assert notes_of(perf, "low") == [(0, 2, 36, 5), (2, 2, 36, 5), (4, 2, 36, 5)]
    assert [s for s, *_x in notes_of(perf, "lead")] == [0, 2, 3, 4, 5]  # step 2's G would start at 6: cut
    assert perf.end_beats == 6


def test_interpret_final_plays_only_the_last_word():
    text = "set steps = 3;\naxiom: C;\nC -> C E;\nE -> G;\n"
    word = derive(parse_lsys(text), 3)
    final = play("interpret final;\n" + text)
    assert [n.pitch for n in final.notes()] == [{"C": 60, "E": 64, "G": 67}[m.name] for m in word]
    assert [n.start_beats for n in final.notes()] == [float(i) for i in range(len(word))]
    assert len(play(text).notes()) == 1 + 2 + 3 + len(word)


def test_steps_and_mode_given_as_options_override_the_file():
    text = "set steps = 5;\naxiom: C;\nC -> E;\nE -> C G C;\nG -> ;\n"
    assert len(play(text).notes()) == 17
    assert len(play(text, steps=2).notes()) == 1 + 1 + 3
    assert [n.pitch for n in play(text, steps=4, interpret="final").notes()] == [60, 67, 60, 60, 67, 60]


def test_beats_limit_cuts_the_piece_and_shortens_the_crossing_note():
    perf = play("set steps = 0;\naxiom: C HN D E;\n", beats=2)
    assert notes_of(perf) == [(0, 1, 60, 1), (1, 1, 62, 1)]
    assert perf.end_beats == 2


def test_master_tempo_and_meter_come_from_the_file():
    perf = play("set bpm = 90;\nmeter 3/4;\nset steps = 0;\naxiom: C D E;\n")
    assert [(e.start_beats, e.bpm) for e in perf.of_type(Tempo)] == [(0, 90)]
    assert [(e.numerator, e.denominator) for e in perf.of_type(TimeSignature)] == [(3, 4)]
    assert perf.end_seconds == pytest.approx(2.0)


def test_markers_can_be_turned_off_and_are_off_for_long_derivations():
    assert not play("set markers = 0;\nset steps = 3;\naxiom: C;\n").of_type(Marker)
    assert not play("set steps = 100;\naxiom: C;\n").of_type(Marker)
    assert len(play("set steps = 100; set markers = 1;\naxiom: C;\n").of_type(Marker)) == 101


def test_unassigned_players_take_free_channels_skipping_drums_and_explicit_ones():
    text = "axiom: C;\n" + "".join(f"player p{i};\n" for i in range(10)) + "player d, channel 2;\n"
    dev = development_for(parse_lsys(text))
    assert [p.channel for p in dev.players()] == [1, 3, 4, 5, 6, 7, 8, 9, 11, 12, 2]


def test_a_player_uses_the_equivalents_of_its_own_lsystem():
    perf = play("lsystem m { equiv C X; axiom: X E X; }\nplayer p: m;\nset steps = 0;\n")
    assert [n.pitch for n in perf.notes()] == [60, 64, 60]


def test_the_composition_is_a_development():
    dev = development_for(parse_lsys(TWO_SYSTEMS))
    assert isinstance(dev, LSystemComposition) and isinstance(dev, Development)
    assert dev.end_beats == 12


def _chunked(dev, size):
    dev.reset()
    out, t = [], 0.0
    while t < dev.end_beats + 1:
        t += size
        out.extend(dev.advance(t))
    return out


def test_advancing_in_any_chunk_sizes_gives_the_same_events():
    text = "seed 7;\nset steps = 6;\naxiom: C;\nC -> C E : 1/2;\nC -> G C : 1/2;\nE -> D;\nG -> E C;\n"
    dev = development_for(parse_lsys(text))
    whole = list(perform(dev).events)
    for size in (0.25, 1.0, 3.7, 100.0):
        assert sorted(_chunked(dev, size), key=lambda e: e.start_beats) == whole
    assert all(dev.advance(t) == [] for t in (dev.end_beats + 2, dev.end_beats + 3))


def test_events_come_in_the_window_asked_for():
    dev = development_for(parse_lsys(TWO_SYSTEMS))
    first = dev.advance(4.0)
    assert first and all(e.start_beats < 4.0 for e in first)
    second = dev.advance(9.0)
    assert all(4.0 <= e.start_beats < 9.0 for e in second) and dev.now_beats == 9.0


def test_snapshot_and_restore_replay_the_same_music():
    text = "seed 3;\nset steps = 8;\naxiom: C;\nC -> C E : 0.4;\nC -> D : 0.6;\nD -> C G;\nE -> C;\nG -> D;\n"
    dev = development_for(parse_lsys(text))
    dev.reset()
    head = dev.advance(6.0)
    snap = dev.snapshot()
    rest = dev.advance(1000.0)
    dev.restore(snap)
    assert dev.advance(1000.0) == rest
    dev.reset()
    assert dev.advance(6.0) == head


def test_seed_changes_a_stochastic_composition_and_the_same_seed_repeats_it():
    text = "set steps = 30;\naxiom: C;\nC -> D : 1/2;\nC -> E : 1/2;\nD -> C;\nE -> C;\n"
    a, b, c = (notes_of(play(text, seed=s)) for s in (1, 1, 2))
    assert a == b and a != c


def test_each_note_names_its_player_and_step():
    perf = play(TWO_SYSTEMS)
    assert {(n.player, n.source) for n in perf.notes() if n.start_beats == 4} == {
        ("lead", "C -> C E · line 3 · step 1"), ("low", "axiom: WN c2 . · line 4 · step 1 (made at step 0)")}
    without = play(TWO_SYSTEMS, provenance=False)
    assert {(n.player, n.source) for n in without.notes() if n.start_beats == 4} == {("lead", "step 1"),
                                                                                    ("low", "step 1")}


@pytest.mark.parametrize("text, line, column, message", [
    ("axiom: C;\nplayer p, chanel 2;\n", 2, 11,
     "unknown player option 'chanel'; did you mean 'channel'? (options: channel, program, transpose, velocity, "
     "volume, pan, mute, solo)"),
    ("axiom: C;\nplayer p, program \"Violn\";\n", 2, 19,
     "unknown General MIDI program \"Violn\"; did you mean 'Violin'? (write a GM name such as \"Flute\" or a "
     "number 1-128)"),
    ("axiom: C;\nplayer p, channel 0;\n", 2, 19, "player option 'channel' must be in 1..16, not 0"),
    ("axiom: C;\nplayer p, transpose 1.5;\n", 2, 21, "player option 'transpose' must be a whole number, not 1.5"),
    ("axiom: C;\nplayer p: tune;\n", 2, 8, "player 'p' plays lsystem 'tune', which is not defined (lsystems: none)"),
    ("lsystem tune { axiom: C; }\nplayer p;\n", 2, 8, "player 'p' plays the file's main L-system, but the file has "
     "no top-level axiom; name an lsystem block: 'player p: tune'"),
    ("axiom: C;\nplayer p;\nplayer p, channel 2;\n", 3, 8, "a second player named 'p' (the first is on line 2)"),
    ("lsystem a { axiom: C; }\nlsystem a { axiom: D; }\n", 2, 9, "a second lsystem named 'a'"),
    ("lsystem a { axiom: C; meter 3/4; }\n", 1, 23, "'meter' statements belong at the top level of the file, not "
     "inside lsystem 'a'"),
    ("lsystem a { C -> D; }\n", 1, 9, "lsystem 'a' has no axiom: add a line like 'axiom: C;' inside its braces"),
    ("meter 3/6;\naxiom: C;\n", 1, 9, "a meter's denominator must be a power of two 1-64, not 6"),
    ("interpret some;\naxiom: C;\n", 1, 11, "unexpected 'some'; expected 'all' or 'final'"),
])
def test_composition_statement_errors_say_where_and_what(text, line, column, message):
    with pytest.raises(SourceError) as err:
        parse_lsys(text, "piece.lsys")
    d = err.value.first
    assert (d.line, d.column, d.message) == (line, column, message)


def test_composition_statements_print_back_to_the_same_program():
    model = parse_lsys(TWO_SYSTEMS + "meter 6/8;\ninterpret final;\nset bpm = 100;\n")
    again = parse_lsys(model.to_text())
    assert again.to_text() == model.to_text()
    assert again.players == tuple(p.__class__(**{**{f: getattr(p, f) for f in p.__slots__},
                                                  "line": again.players[i].line,
                                                  "column": again.players[i].column})
                                  for i, p in enumerate(model.players))
    assert (again.meter, again.interpret, [n for n, _ in again.systems]) == ((6, 8), "final", ["melody", "bass"])
