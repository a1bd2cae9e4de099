"""Issue 17 f: mute and solo are options of the player statement in both languages (the one option table,
lang.composition_syntax.PLAYER_OPTIONS), spliced in place (never re-printing the program) and honoured by
the render (a muted player is left out of the MIDI file, the score and the WAV)."""

from __future__ import annotations

import difflib

import mido
import pytest

from lsys_studio.cli.render import render_file
from lsys_studio.errors import SourceError
from lsys_studio.lang.composition_syntax import PLAYER_OPTIONS
from lsys_studio.lang.loader import load
from lsys_studio.lang.lsystem_model import silenced_players
from lsys_studio.lang.tree_edit import adapter_for

LSYS = """// two voices, with the composer's comments
#define LOW C2 G1
set steps = 1;
axiom: C4 E4 G4;   // the tune
lsystem low { axiom: LOW; }
player tune, program "Flute";   // keep the flute
player bass: low,
    channel 2,   // the bass on its own channel
    program 33;
"""

CELL = """// a scale and a drone
set beats = 4;
system scale() {
    module note(integer n) {
      rules:
        : age > QN && n < 4 : -> note(n + 1);
        : age > QN : -> ;
      geom:
        absN(60) incN(n, 0) N;
    }
} note(1);
system drone() {
    module hold() { rules: : age > WN : -> ; geom: absN(36) N; }
} hold();
system piece() { } scale() drone();
player melody: scale, program "Oboe";   // the tune
player low: drone, channel 2;
"""


def _changed(old: str, new: str) -> list[str]:
    return [ln for ln in difflib.ndiff(old.splitlines(), new.splitlines()) if ln[:1] in "+-"]


def test_mute_and_solo_are_options_of_the_one_table():
    assert PLAYER_OPTIONS["mute"][0] == PLAYER_OPTIONS["solo"][0] == "flag"


@pytest.mark.parametrize("text, kind", [(LSYS, "lsys"), (CELL, "cell")])
def test_mute_and_solo_parse_print_and_decide_who_is_heard(text, kind):
    plain = load(text, kind=kind)
    assert silenced_players(plain.players) == frozenset()
    first = plain.players[0].name
    muted = load(text.replace('program "Flute";', 'program "Flute", mute 1;')
                 .replace('program "Oboe";', 'program "Oboe", mute 1;'), kind=kind)
    assert [p.mute for p in muted.players] == [True, False]
    assert silenced_players(muted.players) == {first}
    assert "mute 1" in muted.players[0].to_text()
    soloed = load(text.rstrip("\n")[:-1] + ", solo 1;\n", kind=kind)
    assert [p.solo for p in soloed.players] == [False, True]
    assert silenced_players(soloed.players) == {first}


@pytest.mark.parametrize("text, kind, line", [(LSYS, "lsys", 9), (CELL, "cell", 17)])
def test_a_flag_other_than_0_or_1_is_a_located_error(text, kind, line):
    bad = text.rstrip("\n")[:-1] + ", mute 2;\n"
    with pytest.raises(SourceError) as info:
        load(bad, kind=kind)
    assert "'mute' is 1 (on) or 0 (off)" in str(info.value) and f":{line}:" in str(info.value)


@pytest.mark.parametrize("text, kind", [(LSYS, "lsys"), (CELL, "cell")])
def test_toggling_splices_only_that_option_and_keeps_every_other_byte(text, kind):
    model = load(text, kind=kind)
    name = model.players[1].name
    edit = adapter_for(model).voice(model, name, {"mute": True})
    assert not edit.reprinted
    last = [ln for ln in text.splitlines() if ln.strip().endswith(";")][-1]
    assert _changed(text, edit.text) == [f"- {last}", f"+ {last[:-1]}, mute 1;"]
    assert edit.model.players[1].mute and not edit.model.players[0].mute
    again = adapter_for(edit.model).voice(edit.model, name, {"mute": False, "solo": True})
    assert _changed(edit.text, again.text) == [f"- {last[:-1]}, mute 1;", f"+ {last[:-1]}, mute 0, solo 1;"]
    assert load(again.text, kind=kind).players[1].solo


def _channels(mid) -> set[int]:
    return {m.channel + 1 for t in mido.MidiFile(str(mid)).tracks for m in t if m.type == "note_on"}


@pytest.mark.parametrize("text, kind", [(LSYS, "lsys"), (CELL, "cell")])
def test_the_render_leaves_out_the_players_not_heard(tmp_path, text, kind):
    src = tmp_path / f"piece.{kind}"
    src.write_text(text)
    render_file(src, midi=str(tmp_path / "all.mid"))
    assert _channels(tmp_path / "all.mid") == {1, 2}
    src.write_text(text.rstrip("\n")[:-1] + ", mute 1;\n")
    summary = render_file(src, midi=str(tmp_path / "muted.mid"), musicxml=str(tmp_path / "muted.musicxml"))
    assert _channels(tmp_path / "muted.mid") == {1}  # the bass (channel 2) is muted
    assert [p.name for p in summary.performance.players] == [load(text, kind=kind).players[0].name]
    assert (tmp_path / "muted.musicxml").read_text().count("<score-part ") == 1
    src.write_text(text.rstrip("\n")[:-1] + ", solo 1;\n")
    render_file(src, midi=str(tmp_path / "solo.mid"))
    assert _channels(tmp_path / "solo.mid") == {2}  # only the soloed bass
