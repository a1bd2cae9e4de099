"""The showcase (issue 14): pieces of two to five minutes a composer would choose to listen to. Each is
measured from the MIDI file `render` writes, and the measures are pinned: note durations, velocities,
range across the parts, rests between the melody's phrases, and players sounding together."""

from __future__ import annotations

import re
import wave
from pathlib import Path

import mido
import numpy as np
import pytest

from lsys_studio.cli.render import render_file

SHOWCASE = Path(__file__).resolve().parents[2] / "grammars" / "showcase"
PIECES = ["sonata.cell", "chorale_markov.lsys", "groove_timed.lsys", "spirograph.cell"]


def tracks_of(path) -> list[list[tuple[float, float, int, int, int]]]:
    """Per MIDI track with notes: (start beats, length beats, pitch, velocity, channel 1-16)."""
    mid = mido.MidiFile(str(path))
    out = []
    for track in mid.tracks:
        tick, open_, notes = 0, {}, []
        for m in track:
            tick += m.time
            if m.type == "note_on" and m.velocity > 0:
                open_[(m.channel, m.note)] = (tick, m.velocity)
            elif m.type in ("note_on", "note_off") and (m.channel, m.note) in open_:
                start, vel = open_.pop((m.channel, m.note))
                notes.append((start / mid.ticks_per_beat, (tick - start) / mid.ticks_per_beat, m.note, vel,
                              m.channel + 1))
        if notes:
            out.append(sorted(notes))
    return out


def variety(path) -> dict:
    """The measures the showcase pins (see the module docstring)."""
    tracks = tracks_of(path)
    notes = [n for t in tracks for n in t]
    end = max(n[0] + n[1] for n in notes)
    melody = next(t for t in tracks if t[0][4] != 10)  # the first pitched player
    breaths = sum(1 for a, b in zip(melody, melody[1:], strict=False) if b[0] - (a[0] + a[1]) >= 1 - 1e-6)
    samples = [k / 4 + 0.01 for k in range(int(end * 4))]  # a note counts for at least half a beat
    spans = [[(n[0], n[0] + max(n[1], 0.5)) for n in t] for t in tracks]
    together = sum(sum(any(a <= t < b for a, b in sp) for sp in spans) >= 2 for t in samples) / len(samples)
    pitched = [n[2] for n in notes if n[4] != 10]
    return {"players": len(tracks), "durations": len({round(n[1], 3) for n in notes}),
            "velocities": len({n[3] for n in notes}), "range": max(pitched) - min(pitched), "breaths": breaths,
            "together": together, "seconds": mido.MidiFile(str(path)).length}


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    folder = tmp_path_factory.mktemp("showcase")
    out = {}
    for name in PIECES:
        mid = folder / (Path(name).stem + ".mid")
        out[name] = (render_file(SHOWCASE / name, midi=str(mid)), mid)
    return out


@pytest.mark.parametrize("name", PIECES)
def test_showcase_piece_has_the_variety_of_music(rendered, name):
    summary, mid = rendered[name]
    v = variety(mid)
    assert not [w for w in summary.warnings if w.severity == "error"]
    assert 120 <= v["seconds"] <= 300, v  # two to five minutes
    assert v["players"] >= 3, v
    assert v["durations"] >= 4, v
    assert v["velocities"] >= 8, v
    assert v["range"] >= 24, v  # two octaves across the parts
    assert v["breaths"] >= 4, v  # the melody rests between phrases
    assert v["together"] >= 0.6, v  # two players or more sound together for most of the piece


PINNED = {  # what the pieces measure now: a change to a piece or the engine that moves these is seen
    "sonata.cell": {"players": 4, "durations": 6, "range": 50},
    "chorale_markov.lsys": {"players": 3, "durations": 5, "range": 36},
    "groove_timed.lsys": {"players": 4, "durations": 13, "range": 47},
    "spirograph.cell": {"players": 4, "durations": 6, "range": 53},
}


@pytest.mark.parametrize("name", PIECES)
def test_showcase_measures_are_pinned(rendered, name):
    v = variety(rendered[name][1])
    assert {k: v[k] for k in PINNED[name]} == PINNED[name]


def test_showcase_sonata_has_programs_tracks_and_named_sections(rendered):
    mid = mido.MidiFile(str(rendered["sonata.cell"][1]))
    programs = {}
    for track in mid.tracks:
        name = next((m.name for m in track if m.type == "track_name"), "")
        changes = [m.program for m in track if m.type == "program_change"]
        if changes:
            programs[name] = changes[0]
    assert programs == {"violin": 40, "piano": 0, "cello": 42}  # GM Violin, Acoustic Grand Piano, Cello
    markers = [m.text for track in mid.tracks for m in track if m.type == "marker"]
    assert markers == ["exposition", "development", "recapitulation", "coda"]
    assert rendered["sonata.cell"][0].performance.players[3].channel == 10


def test_showcase_sonata_engraves_in_musescore_with_its_sections_as_rehearsal_marks(tmp_path, musescore):
    xml = tmp_path / "sonata.musicxml"
    render_file(SHOWCASE / "sonata.cell", musicxml=str(xml))
    marks = re.findall(r"<rehearsal[^>]*>([^<]*)</rehearsal>", xml.read_text())
    assert marks == ["exposition", "development", "recapitulation", "coda"]
    musescore(xml)


def test_showcase_sonata_wav_is_not_silent(tmp_path):
    wav = tmp_path / "sonata.wav"
    render_file(SHOWCASE / "sonata.cell", wav=str(wav))
    with wave.open(str(wav)) as w:
        frames = np.frombuffer(w.readframes(w.getnframes()), dtype=np.int16).astype(float)
        seconds = w.getnframes() / w.getframerate()
    assert seconds > 140
    second = len(frames) // int(seconds)
    loud = [np.sqrt((frames[i:i + second] ** 2).mean()) > 100 for i in range(0, len(frames) - second, second)]
    assert sum(loud) / len(loud) > 0.95  # sound through the whole piece
