"""Every MIDI note 0-127 survives MusicXML: written by LSys Studio, read back by music21, in sharp and in
flat keys. Names like ``C-1`` are read by music21 as C-flat in octave 1, so the lowest octave must not be
spelt that way (issue 20: absN(0) came back as MIDI 23, absN(1) raised AccidentalException)."""

from __future__ import annotations

import pytest
from music21 import converter

from lsys_studio.export.musicxml import write_musicxml
from lsys_studio.music.events import KeySignature, Note, Performance, PlayerInfo


@pytest.mark.parametrize("sharps", [0, -3], ids=["sharp-spelling", "flat-key"])
def test_every_midi_note_round_trips(tmp_path, sharps):
    notes = tuple(Note(float(i), 1.0, p, player="p") for i, p in enumerate(range(128)))
    perf = Performance(notes + (KeySignature(0, sharps),), players=(PlayerInfo("p", 1, 0),), title="all")
    path = tmp_path / "all.musicxml"
    write_musicxml(perf, path)
    score = converter.parse(str(path), format="musicxml", forceSource=True)
    # a piano part this wide is a grand staff: read both staves, in time order
    got = sorted((float(n.getOffsetInHierarchy(score)), n.pitch.midi) for n in score.recurse().notes)
    assert got == [(float(i), i) for i in range(128)]


def test_a_chord_in_the_lowest_octave_round_trips(tmp_path):
    perf = Performance(tuple(Note(0.0, 2.0, p, player="p") for p in (0, 1, 6, 11)),
                       players=(PlayerInfo("p", 1, 0),))
    write_musicxml(perf, tmp_path / "low.musicxml")
    score = converter.parse(str(tmp_path / "low.musicxml"), format="musicxml", forceSource=True)
    (c,) = list(score.recurse().getElementsByClass("Chord"))
    assert sorted(p.midi for p in c.pitches) == [0, 1, 6, 11]
