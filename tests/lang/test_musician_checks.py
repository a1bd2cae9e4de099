"""Checks for musicians (issue 14): 'b' written as a flat, a 'set' nothing reads, an axiom the default steps
would play twice, and note counts that count what the MIDI file holds."""

from __future__ import annotations

import pytest
from support.paths import GRAMMARS

from lsys_studio.cli.render import render_file
from lsys_studio.errors import SourceError
from lsys_studio.lang.cell_parser import parse_cell
from lsys_studio.lang.lsys_parser import parse_lsys


def messages(text: str) -> list[str]:
    return [w.message for w in parse_lsys(text).warnings]


def test_b_as_a_flat_is_warned_with_its_fix():
    got = messages("set steps = 0; axiom: Bb4 Eb F;")
    assert "'Bb4' is not a flat: 'b' is the note B, so it reads as B b4; the flat is '&': write 'B&4'" in got
    assert any("write 'E&'" in m for m in got)
    assert not messages("set steps = 0; axiom: B&4 E& F;")
    with pytest.raises(SourceError, match=r"'b' is not a flat: the flat is '&', write 'B&4'"):
        parse_cell("system s() { module a() { geom: Bb4; } } a;")


def test_a_setting_nothing_reads_is_warned_with_did_you_mean():
    (w,) = parse_lsys("set tempo = 90; set steps = 0; axiom: C;").warnings
    assert w.message.startswith("'set tempo' does nothing") and "(did you mean 'bpm'?)" in w.message
    assert (w.line, w.column) == (1, 5)
    assert not messages("set tempo = 90; set steps = 0; axiom: C; C -> velN(tempo / 100) C;")  # used: a constant
    assert not messages("set bpm = 90; set steps = 0; axiom: C;")
    with pytest.raises(SourceError, match=r"unknown setting 'tempo' \(did you mean 'bpm'\?\)"):
        parse_cell("set tempo = 90; system s() { } ;")


def test_an_axiom_the_default_steps_play_twice_is_warned():
    got = messages("axiom: C D E;")
    assert got == ["the axiom will be played twice: without 'set steps', derivation steps 0 and 1 are both played "
                   "and no production changes the word; add 'set steps = 0;' to play it once"]
    assert not messages("set steps = 0; axiom: C D E;")
    assert not messages("axiom: C D E; C -> D;")
    assert not messages("set angle = 90; axiom: F + F;")  # a turtle program: nothing is heard twice


def test_note_counts_count_what_the_midi_file_holds(tmp_path):
    summary = render_file(GRAMMARS / "timed_8_3.lsys", midi=str(tmp_path / "t.mid"))
    assert summary.notes == 15 and len(summary.performance.notes()) == 87  # unisons are one MIDI note
    assert "player (15 notes" in summary.text() and "\n15 notes;" in summary.text()
