"""``lsys-studio render --take``: a take of a live performance renders to what was heard; a broken take file
is refused with a message, never a traceback."""

from __future__ import annotations

import json

import mido
from support.paths import REPO

from lsys_studio.cli import main

EXAMPLE = REPO / "grammars" / "live_gesture.lsys"


def _notes(path):
    return [(m.note, m.velocity) for m in mido.MidiFile(path) if m.type == "note_on" and m.velocity]


def test_a_take_moves_the_render_from_its_beat_on(tmp_path, capsys):
    take = tmp_path / "take.json"
    take.write_text(json.dumps({"version": 1, "bindings": [], "notes": [], "end_beats": 16.0,
                                "values": [[4.5, "brightness", 1.0], [8.5, "loudness", 1.0]]}))
    plain, heard = tmp_path / "plain.mid", tmp_path / "heard.mid"
    assert main(["render", str(EXAMPLE), "-o", str(plain), "--beats", "16"]) == 0
    assert main(["render", str(EXAMPLE), "--take", str(take), "-o", str(heard)]) == 0
    a, b = _notes(plain), _notes(heard)
    assert max(p for p, _v in a) < 48 and max(p for p, _v in b) >= 60  # the wheel lifted the walk
    assert max(v for _p, v in b) == 127 and max(v for _p, v in a) < 127  # the pedal pushed it


def test_a_broken_take_is_refused_with_a_message(tmp_path, capsys):
    out = str(tmp_path / "x.mid")
    for text, says in (("{", "not a take file"), ('{"version": 9}', "not an LSys Studio take"),
                       ('{"version": 1, "bindings": [{"name": "nope"}], "values": []}', "binds no live name nope"),
                       ('{"version": 1, "values": [[1, "brightness", "x"]]}', "a broken event")):
        take = tmp_path / "take.json"
        take.write_text(text)
        assert main(["render", str(EXAMPLE), "--take", str(take), "-o", out]) != 0
        err = capsys.readouterr().err
        assert says in err and "Traceback" not in err, err
    assert main(["render", str(EXAMPLE), "--take", str(tmp_path / "missing.json"), "-o", out]) != 0
    assert "cannot read the take" in capsys.readouterr().err
