"""Issue 15, pickups in timed and .cell programs (as ``set pickup`` in an .lsys composition): the MIDI file
holds the pickup as a short bar, the score numbers it 0 and shows the piece's metre; read back with
music21, and opened in MuseScore 3."""

from __future__ import annotations

import mido
import pytest
from music21 import converter, meter, stream

from lsys_studio.cli.render import render_file
from lsys_studio.errors import SourceError

TIMED = """set bpm = 100;
set beats = 7;
set pickup = 1;
meter 3/4;
module step;
axiom: (step(0), 0.999);
(step(n), QN) : n < 7 -> (absN(60 + n), 0) (N, 0) (step(n + 1), 0);
"""

CELL = """set pickup = 1;
set beats = 9;
system scale(integer start, integer end) {
    module note(integer n) {
      rules:
        : age > QN && n < end : -> note(n + 1);
        : age > QN : -> ;
      geom:
        absN(start) incN(n, 0) N;
    }
} note(1);

system piece() { } scale(60, 9);
"""


def _render(tmp_path, name, text):
    src = tmp_path / name
    src.write_text(text)
    xml, mid = tmp_path / f"{src.stem}.musicxml", tmp_path / f"{src.stem}.mid"
    render_file(src, musicxml=str(xml), midi=str(mid))
    return xml, mid, converter.parse(str(xml), format="musicxml", forceSource=True)


def _signatures(mid):
    out, tick = [], 0
    for msg in mido.MidiFile(str(mid)).tracks[0]:
        tick += msg.time
        if msg.type == "time_signature":
            out.append((tick, msg.numerator, msg.denominator))
    return out, mido.MidiFile(str(mid)).ticks_per_beat


@pytest.mark.parametrize("name, text, metre, bar", [("up.lsys", TIMED, "3/4", 3), ("up.cell", CELL, "4/4", 4)])
def test_a_pickup_bar_is_bar_0_in_the_score_and_a_short_bar_in_midi(tmp_path, musescore, name, text, metre, bar):
    xml, mid, score = _render(tmp_path, name, text)
    part = score.parts[0]
    measures = list(part.getElementsByClass(stream.Measure))
    assert measures[0].number == 0 and [m.number for m in measures[:3]] == [0, 1, 2]
    assert measures[0].duration.quarterLength == 1 and measures[0].paddingLeft == bar - 1
    assert measures[1].duration.quarterLength == bar
    sigs = [(m.number, t.ratioString) for m in measures for t in m.getElementsByClass(meter.TimeSignature)]
    assert sigs == [(0, metre)]  # the pickup shows the piece's metre, no 1/4 bar
    assert [p.midi for n in measures[0].notes for p in n.pitches] == [60]  # the upbeat is the first note
    assert 'implicit="yes"' in xml.read_text().split("</measure>")[0]  # an upbeat bar, not counted
    signatures, ppq = _signatures(mid)
    assert signatures == [(0, 1, 4), (ppq, int(metre[0]), 4)]
    musescore(xml)


@pytest.mark.parametrize("name, text, line", [
    ("bad.lsys", TIMED.replace("set pickup = 1;", "set pickup = 5;"), 3),
    ("bad.cell", CELL.replace("set pickup = 1;", "set pickup = 4.5;"), 1),
])
def test_a_pickup_that_is_not_shorter_than_a_bar_is_a_located_error(tmp_path, name, text, line):
    src = tmp_path / name
    src.write_text(text)
    with pytest.raises(SourceError) as info:
        render_file(src, midi=str(tmp_path / "x.mid"))
    assert "pickup" in str(info.value) and f"{name}:{line}" in str(info.value)
