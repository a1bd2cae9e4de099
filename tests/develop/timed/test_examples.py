"""The examples of issue 4 in grammars/: each renders through its Development to a MIDI file (read back with
mido) and a MusicXML file (read back with music21), and plays what its header says."""

from __future__ import annotations

import mido
import music21
import pytest
from support.paths import REPO

import lsys_studio
from lsys_studio.cli.render import render_file
from lsys_studio.develop.engines import derivation, derive
from lsys_studio.develop.timed import timed_word_text

GRAMMARS = REPO / "grammars"
EXAMPLES = ["timed_8_3.lsys", "rhythm_11_3.lsys", "hierarchical_11_5_5.lsys", "context_11_6_3.lsys",
            "markov_bwv66_6.lsys"]


def _midi_onsets(path) -> set[tuple[float, int]]:
    mid = mido.MidiFile(str(path))
    out = set()
    for track in mid.tracks:
        now = 0
        for msg in track:
            now += msg.time
            if msg.type == "note_on" and msg.velocity > 0:
                out.add((now / mid.ticks_per_beat, msg.note))
    return out


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_renders_to_midi_and_musicxml_that_read_back(tmp_path, name):
    mid, xml = tmp_path / "out.mid", tmp_path / "out.musicxml"
    summary = render_file(GRAMMARS / name, midi=str(mid), musicxml=str(xml))
    assert summary.notes > 0
    # unison notes starting together (system (8.3) has many) are one note in a MIDI file
    assert _midi_onsets(mid) == {(n.start_beats, n.pitch) for n in summary.performance.notes()}
    score = music21.converter.parse(str(xml))
    assert len(score.recurse().notes) > 0


def test_timed_example_is_table_8_1_and_sounds_its_modules():
    model = lsys_studio.load(GRAMMARS / "timed_8_3.lsys")
    assert timed_word_text(model, 2.5) == "(B(-1), 0.5) (A(1), 0.5) (A(1), 0.5)"


def test_hierarchical_example_instances_develop_on_their_own_clocks():
    model = lsys_studio.load(GRAMMARS / "hierarchical_11_5_5.lsys")
    word = derive(model, 4)
    motifs = [i for i in word.instances.values() if i.name == "motif"]
    drones = [i for i in word.instances.values() if i.name == "drone"]
    assert [i.args for i in motifs] == [(0.0,), (7.0,), (14.0,), (21.0,)]
    assert [i.steps for i in motifs] == [3, 2, 1, 0]  # the first born has grown furthest
    assert [i.steps for i in drones] == [1, 1, 0, 0]  # half the rate


def test_context_example_applies_each_row_of_table_11_1():
    words = [str(w) for w in derivation(lsys_studio.load(GRAMMARS / "context_11_6_3.lsys"), 3)]
    assert words[1] == "( G B D ) C E D"  # rows 1 and 2
    assert words[3].startswith("C E D ( C E )")  # row 3, from ( C E ) ( G C ) in mu_2
