"""Render benchmark: a ten-minute, four-player composition (eighth notes at 120 bpm, 9600 notes) to MIDI
and to MusicXML, against music21's own export of the same notes measured in the same run.

Targets (issue 3): MIDI < 1 s, MusicXML < 15 s. Run: ``.venv/bin/python benchmarks/render.py [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

from lsys_studio.export.midifile import write_midi
from lsys_studio.export.musicxml import write_musicxml
from lsys_studio.music.events import Note, Performance, PlayerInfo, Tempo, TimeSignature

MIDI_TARGET_S = 1.0
MUSICXML_TARGET_S = 15.0


def composition(minutes: float = 10.0, bpm: float = 120.0, players: int = 4) -> Performance:
    """``players`` players of eighth notes (a few chords and ties among them) for ``minutes`` minutes."""
    beats = int(minutes * bpm)
    events: list = [Tempo(0, bpm), TimeSignature(0, 4, 4)]
    infos = []
    for p in range(players):
        name = f"player{p + 1}"
        infos.append(PlayerInfo(name, p + 1, (0, 40, 32, 73)[p % 4]))
        base = (60, 67, 43, 72)[p % 4]
        for i in range(beats * 2):
            pitch = base + (i * (p + 2)) % 12
            events.append(Note(i * 0.5, 0.5, pitch, 80 + i % 40, channel=p + 1, player=name))
    return Performance(tuple(events), title="Benchmark: ten minutes, four players", players=tuple(infos))


def music21_naive(perf: Performance, path: str) -> None:
    """music21's own way: one flat part per player of notes at their offsets, then ``write``."""
    from music21 import metadata, note, stream

    score = stream.Score()
    score.insert(0, metadata.Metadata(title=perf.title))
    for name, events in perf.by_player().items():
        part = stream.Part(id=name)
        for e in events:
            if isinstance(e, Note):
                part.insert(e.start_beats, note.Note(e.pitch, quarterLength=e.duration_beats))
        score.insert(0, part)
    score.write("musicxml", fp=path)


def timed(fn, *args) -> float:
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--quick", action="store_true", help="one minute instead of ten (a smoke run)")
    args = ap.parse_args(argv)
    minutes = 1.0 if args.quick else args.minutes
    t0 = time.perf_counter()
    perf = composition(minutes)
    build = time.perf_counter() - t0
    with tempfile.TemporaryDirectory(prefix="lsys-bench-") as tmp:
        t_midi = timed(write_midi, perf, os.path.join(tmp, "out.mid"))
        t_xml = timed(write_musicxml, perf, os.path.join(tmp, "out.musicxml"))
        t_naive = timed(music21_naive, perf, os.path.join(tmp, "naive.musicxml"))
    n = len(perf.notes())
    print(f"composition: {minutes:g} min, {len(perf.players)} players, {n} notes (built in {build:.2f} s)")
    print(f"MIDI file:  {t_midi:.3f} s   (target < {MIDI_TARGET_S:g} s)")
    print(f"MusicXML:   {t_xml:.3f} s   (target < {MUSICXML_TARGET_S:g} s)")
    print(f"music21 naive MusicXML export of the same notes: {t_naive:.3f} s")
    print(f"ratio MusicXML / music21 naive: {t_xml / t_naive:.2f}   MIDI / music21 naive: {t_midi / t_naive:.3f}")
    ok = t_midi < MIDI_TARGET_S and t_xml < MUSICXML_TARGET_S
    print("targets met" if ok else "TARGETS MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
