"""The music examples in grammars/ (issue 3 item 6): each renders to MIDI and MusicXML, the MusicXML opens in
MuseScore 3 without a warning, and each plays what its header says."""

from __future__ import annotations

import wave

import numpy as np
import pytest
from support.paths import REPO

from lsys_studio import load
from lsys_studio.cli.render import render_file
from lsys_studio.interpret import development_for, perform
from lsys_studio.music.events import ControlChange, Note

GRAMMARS = REPO / "grammars"
MUSIC_EXAMPLES = ["default.lsys", "eq_11_2_melody.lsys", "eq_11_2_melody_relative.lsys", "markov_11_5_3.lsys",
                  "chord_11_6_2_absolute.lsys", "chord_11_6_2_relative.lsys", "arpeggio_11_6_2_absolute.lsys",
                  "arpeggio_11_6_2_relative.lsys", "figure_11_5_durations.lsys", "trio_players_11_6_2.lsys",
                  "context_11_6_3.lsys", "hierarchical_11_5_5.lsys", "markov_bwv66_6.lsys", "rhythm_11_3.lsys",
                  "cell_sonata.cell", "cell_scale.cell",
                  "cell_triad.cell"]


def performance(name, **options):
    return perform(development_for(load(GRAMMARS / name), **options))


@pytest.mark.parametrize("name", MUSIC_EXAMPLES)
def test_example_renders_and_its_musicxml_opens_in_musescore(tmp_path, name, musescore, midi_notes):
    mid, xml = tmp_path / "out.mid", tmp_path / "out.musicxml"
    summary = render_file(GRAMMARS / name, midi=str(mid), musicxml=str(xml))
    assert summary.notes > 0 and not [w for w in summary.warnings if w.severity == "error"]
    assert len(midi_notes(mid)) == summary.notes
    musescore(xml)


# The other examples are forms, words or sounds first; whatever notes they make must still notate.
SILENT_EXAMPLES = {  # examples that make no notes, and why
    "cell_grow.cell": "geometry: cells divide until the pool limit",
    "cell_oscillator.cell": "a controller curve (volume), no notes",
    "cell_reaction_diffusion.cell": "a grid of concentrations, drawn, not played",
    "cell_spatial_swarm.cell": "a spatial pool of glyphs, drawn by the 3D view and `frames`, not played",
    "cell_sub_lsystem.cell": "the word of its sub-L-system, traced",
    "cell_legged_figure.cell": "figures drawn by the turtle (F is the turtle's, not a note)",
    "hilbert_11_2.lsys": "a turtle program, heard through sonify",
    "live_call_response.lsys": "it answers the notes played on its live input; offline nothing is played",
    "turtle_5_1_tree.lsys": "a turtle program: F draws",
    "turtle_plant_3d.lsys": "a turtle program: F draws",
}
FOR_EVER = {name: 32.0 for name in ("cell_chord_progression.cell", "cell_oscillator.cell", "cell_sub_lsystem.cell",
                                     "cell_reaction_diffusion.cell")}  # they grow for ever: play 32 beats
OTHER_EXAMPLES = sorted(p.name for p in GRAMMARS.iterdir()
                        if p.suffix in (".lsys", ".cell") and p.name not in MUSIC_EXAMPLES)


@pytest.mark.parametrize("name", OTHER_EXAMPLES)
def test_every_other_example_notates_in_musescore_or_is_known_to_be_silent(tmp_path, name, musescore):
    xml = tmp_path / "out.musicxml"
    summary = render_file(GRAMMARS / name, musicxml=str(xml), beats=FOR_EVER.get(name))
    if name in SILENT_EXAMPLES:
        assert summary.notes == 0, f"{name} plays now: move it out of SILENT_EXAMPLES"
        assert "no sound: " in summary.text()  # the render summary says why
        header = (GRAMMARS / name).read_text().split("\n", 3)[:3]
        assert any("Silent" in line or "no notes" in line for line in header), "its header says it is silent"
        return
    assert summary.notes > 0
    musescore(xml)


def pitches_by_onset(perf):
    out: dict[float, list[int]] = {}
    for n in perf.notes():
        out.setdefault(n.start_beats, []).append(n.pitch)
    return [sorted(v) for _k, v in sorted(out.items())]


def test_relative_melody_plays_the_same_notes_as_the_absolute_one():
    absolute, relative = performance("eq_11_2_melody.lsys"), performance("eq_11_2_melody_relative.lsys")
    assert [(n.start_beats, n.duration_beats, n.pitch) for n in relative.notes()] == \
        [(n.start_beats, n.duration_beats, n.pitch) for n in absolute.notes()]


def test_chord_examples_play_the_cadence_I_IV_V_I():
    absolute = pitches_by_onset(performance("chord_11_6_2_absolute.lsys"))
    relative = pitches_by_onset(performance("chord_11_6_2_relative.lsys"))
    assert absolute == [[60, 64, 67], [65, 69, 72], [55, 59, 62], [60, 64, 67]]
    assert relative == [[60, 64, 67], [65, 69, 72], [67, 71, 74], [60, 64, 67]]
    for chords in (absolute, relative):
        assert [sorted({p % 12 for p in c}) for c in chords] == [[0, 4, 7], [0, 5, 9], [2, 7, 11], [0, 4, 7]]


def test_arpeggio_examples_play_the_chords_one_note_at_a_time():
    for name in ("arpeggio_11_6_2_absolute.lsys", "arpeggio_11_6_2_relative.lsys"):
        perf = performance(name)
        notes = perf.notes()
        assert len(notes) == 16 and [n.start_beats for n in notes] == [i / 2 for i in range(16)]
        assert [n.pitch % 12 for n in notes[:4]] == [0, 4, 7, 4]
        assert sorted({n.pitch % 12 for n in notes[4:8]}) == [0, 5, 9]
        assert sorted({n.pitch % 12 for n in notes[8:12]}) == [2, 7, 11]


def test_duration_table_example_keeps_each_step_two_bars_with_dots_triplets_and_ties(musescore, tmp_path):
    perf = performance("figure_11_5_durations.lsys")
    markers = [m.start_beats for m in perf.of_type(__import__("lsys_studio.music.events", fromlist=["Marker"])
                                                  .Marker)]
    assert markers == [0.0, 8.0, 16.0] and perf.end_beats == 24.0
    durations = {round(n.duration_beats, 6) for n in perf.notes()}
    assert {0.75, 0.25, round(2 / 3, 6), 2.0} <= durations  # dotted eighth, sixteenth, triplet, tied quarters
    from music21 import converter

    xml = tmp_path / "durations.musicxml"
    render_file(GRAMMARS / "figure_11_5_durations.lsys", musicxml=str(xml))
    score = converter.parse(str(xml))
    notes = list(score.recurse().notes)
    assert any(n.duration.dots == 1 for n in notes)
    assert any(n.duration.tuplets for n in notes)
    assert any(n.tie is not None for n in notes)


def test_trio_has_three_timbres_shared_melody_and_controller_curves():
    perf = performance("trio_players_11_6_2.lsys")
    assert [(p.name, p.channel, p.program) for p in perf.players] == [("lead", 1, 73), ("bass", 2, 32),
                                                                     ("pad", 3, 89)]
    lead = [(n.start_beats, n.pitch) for n in perf.notes() if n.player == "lead"]
    bass = [(n.start_beats, n.pitch + 24) for n in perf.notes() if n.player == "bass"]
    assert lead == bass and len(lead) == 64
    assert [p for _s, p in lead[8:16]] == [62, 64, 67, 69, 60, 69, 67, 64]  # one pentatonic degree up

    def curve(player, controller):
        return [e.value for e in perf.events if isinstance(e, ControlChange) and e.player == player
                and e.controller == controller]

    assert curve("pad", 7) == sorted(curve("pad", 7)) and len(set(curve("pad", 7))) == 8  # swelling volume
    assert curve("pad", 10)[:4] == [19, 108, 19, 108]  # pan swinging side to side
    assert curve("pad", 74) == sorted(curve("pad", 74)) and curve("pad", 74)[-1] > curve("pad", 74)[0]
    assert curve("lead", 11) == sorted(curve("lead", 11)) and curve("lead", 11)[-1] > 120
    assert {n.duration_beats for n in perf.notes() if n.player == "pad"} == {4.0}
    assert all(isinstance(n, Note) for n in perf.notes())


def test_wav_of_the_trio_sounds_for_the_whole_piece(tmp_path):
    wav = tmp_path / "trio.wav"
    summary = render_file(GRAMMARS / "trio_players_11_6_2.lsys", wav=str(wav))
    seconds = summary.performance.end_seconds  # 32 beats at 100 bpm
    assert seconds == pytest.approx(19.2)
    with wave.open(str(wav)) as w:
        rate, frames, channels = w.getframerate(), w.getnframes(), w.getnchannels()
        data = np.frombuffer(w.readframes(frames), dtype=np.int16).reshape(-1, channels) / 32768.0
    assert seconds <= frames / rate <= seconds + 3.0
    window = int(rate)
    levels = [np.sqrt(np.mean(data[i:i + window] ** 2)) for i in range(0, int(seconds * rate) - window, window)]
    assert min(levels) > 0.005 and np.sqrt(np.mean(data ** 2)) > 0.02
