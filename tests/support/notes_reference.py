"""The notes every ``grammars/`` example writes to its MIDI file, as plain data, for comparing releases.

``python tests/support/notes_reference.py OUT.json`` (run with the release's tree first on PYTHONPATH)
writes the reference: per example, the sorted (channel, pitch, start tick, length in ticks, velocity) of
every note in the MIDI file ``render`` writes. tests/interpret/test_release_notes.py compares the current
code's notes with the committed reference made from commit 1c00ce3.
"""

from __future__ import annotations

import hashlib
import json
import sys
import tempfile
from pathlib import Path

import mido

GRAMMARS = Path(__file__).resolve().parents[2] / "grammars"  # also run as a script, outside pytest


def midi_notes(path) -> list[tuple[int, int, int, int, int]]:
    """(channel 1-16, pitch, start tick, length in ticks, velocity) of every note in a MIDI file, sorted."""
    out = []
    for track in mido.MidiFile(path).tracks:
        now, open_ = 0, {}
        for msg in track:
            now += msg.time
            if msg.type == "note_on" and msg.velocity > 0:
                open_.setdefault((msg.channel, msg.note), []).append((now, msg.velocity))
            elif msg.type in ("note_off", "note_on"):
                starts = open_.get((msg.channel, msg.note))
                if starts:
                    start, vel = starts.pop(0)
                    out.append((msg.channel + 1, msg.note, start, now - start, vel))
    return sorted(out)


#: Examples that grow for ever are played for this many beats (as tests/interpret/test_examples.py does).
FOR_EVER = {"cell_chord_progression.cell": 32.0, "cell_oscillator.cell": 32.0, "cell_sub_lsystem.cell": 32.0,
            "cell_reaction_diffusion.cell": 32.0}


def example_notes(example: Path) -> list[tuple[int, int, int, int, int]]:
    from lsys_studio.cli.render import render_file

    with tempfile.TemporaryDirectory() as tmp:
        mid = str(Path(tmp) / "out.mid")
        render_file(str(example), midi=mid, beats=FOR_EVER.get(example.name))
        return midi_notes(mid)


def digest(notes) -> str:
    return hashlib.sha256(json.dumps([list(n) for n in notes]).encode()).hexdigest()


def examples(folder: Path = GRAMMARS) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.suffix in (".lsys", ".cell"))


def main(out: str, folder: str | None = None) -> None:
    ref = {}
    for ex in examples(Path(folder) if folder else GRAMMARS):
        notes = example_notes(ex)
        ref[ex.name] = {"count": len(notes), "sha256": digest(notes), "first": [list(n) for n in notes[:40]]}
        print(ex.name, len(notes), flush=True)
    Path(out).write_text(json.dumps(ref, indent=1) + "\n")


if __name__ == "__main__":
    main(*sys.argv[1:])
