"""Players in .cell programs (issue 14): the options of .lsys players, systems and modules bound to them,
each with its own state, track and part; unbound cells play on the default player."""

from __future__ import annotations

import mido
import pytest

from lsys_studio.errors import SourceError
from lsys_studio.export.midifile import write_midi
from lsys_studio.interpret import development_for, perform
from lsys_studio.lang.cell_parser import parse_cell as load
from lsys_studio.playback.conductor import Conductor

DUET = """
set bpm = 100;
player lead, program "Flute", velocity 0.8, pan 0.3;
player bass: low, program "Acoustic Bass", channel 3, transpose -12, volume 0.7;
system s() {
    module hi() { rules: : age > 2 : -> ; geom: absN(72) N; }
    system low() {
        module walk(integer n) { rules: : age > 1 && n < 3 : -> walk(n + 1); : age > 1 : -> ; geom: incN(n) N; }
    } walk(0);
} hi low;
"""


def notes(text, **kw):
    perf = perform(development_for(load(text), **kw))
    return perf, [(n.player, n.start_beats, n.duration_beats, n.pitch, n.channel) for n in perf.notes()]


def test_each_player_is_its_own_voice_with_its_own_state():
    perf, ns = notes(DUET)
    assert [p.name for p in perf.players] == ["lead", "bass"]
    assert [(p.channel, p.program) for p in perf.players] == [(1, 73), (3, 32)]
    assert [n for n in ns if n[0] == "lead"] == [("lead", 0.0, 2.0, 72, 1)]
    # the bass starts from its own middle C (not the lead's C5): 60, 61, 62, 63, an octave down
    assert [n[3] for n in ns if n[0] == "bass"] == [48, 49, 50, 51]


def test_players_are_tracks_with_their_programs_volume_and_pan(tmp_path):
    perf, _ = notes(DUET)
    path = tmp_path / "duet.mid"
    write_midi(perf, path)
    tracks = {}
    for t in mido.MidiFile(str(path)).tracks:
        name = next((m.name for m in t if m.type == "track_name"), "")
        tracks[name] = t
    lead, bass = tracks["lead"], tracks["bass"]
    assert [m.program for m in lead if m.type == "program_change"] == [73]
    assert [(m.control, m.value) for m in lead if m.type == "control_change"] == [(10, 38)]
    assert [(m.control, m.value) for m in bass if m.type == "control_change"] == [(7, 89)]
    assert {m.channel for m in bass if m.type == "note_on"} == {2}


def test_a_program_without_players_plays_on_one_default_player_as_before():
    perf, ns = notes("system s() { module a() { rules: : age > 1 : -> ; geom: C4; } } a;")
    assert [(p.name, p.channel) for p in perf.players] == [("cells", 1)]
    assert ns == [("cells", 0.0, 1.0, 60, 1)]


def test_the_unbound_player_plays_the_cells_no_one_is_bound_to():
    perf, ns = notes(DUET.replace("player lead,", "player lead: hi,"))
    assert [p.name for p in perf.players] == ["lead", "bass"]  # every cell is bound: no default player
    text = DUET.replace("player lead,", "player lead: hi,").replace("} hi low;", "module extra() { rules: : age "
                                                                   "> 1 : -> ; geom: E4; } } hi low extra;")
    perf, ns = notes(text)
    assert [p.name for p in perf.players] == ["cells", "lead", "bass"]
    assert ("cells", 0.0, 1.0, 64, 1) in ns


def test_player_statements_round_trip_through_the_printer():
    model = load(DUET)
    again = load(model.to_text())
    assert again.same_as(model) and again.players[1].cells == ("low",)


@pytest.mark.parametrize("text, message", [
    ("player a: nowhere; system s() { } ;", "player 'a' plays 'nowhere', which is no system or module"),
    ("player a; player b; system s() { } ;", "players 'a' and 'b' are both unbound"),
    ("player a, programm 3; system s() { } ;", "unknown player option 'programm'; did you mean 'program'?"),
    ("player a, program \"Flut\"; system s() { } ;", "did you mean 'Flute'?"),
    ("player a; player a: s; system s() { } ;", "a second player named 'a'"),
])
def test_player_statement_errors_are_located(text, message):
    with pytest.raises(SourceError) as err:
        load(text)
    assert message in str(err.value)
    assert err.value.diagnostics[0].line == 1


def test_conductor_lists_the_sections_of_a_cell_piece_and_locates_one():
    text = """
    system piece() {
        module t1() { rules: : age > 4 : -> piece::second(); geom: C4; }
        system first() { } t1();
        system second() { module t2() { rules: : age > 4 : -> ; geom: E4; } } t2();
    } first();
    """
    c = Conductor(development_for(load(text)))
    try:
        assert c.sections() == [(0.0, "first"), (4.0, "second")]
        assert c.locate_section("second") == 4.0
        with pytest.raises(Exception, match="no section named 'third'"):
            c.locate_section("third")
    finally:
        c.close()
