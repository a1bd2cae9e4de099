"""``lsys-studio render``: the files it writes (read back with mido and music21), what it prints, progress,
atomic replacement and its errors."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import wave
from pathlib import Path

import numpy as np
import pytest
from support.paths import REPO

from lsys_studio.cli import main
from lsys_studio.cli.render import render_default

REPO = REPO
GRAMMARS = REPO / "grammars"
MELODY = "C E C G C E E C G C C G C E E E E".split()
PITCH = {"C": 60, "E": 64, "G": 67}


def test_equation_11_2_renders_seventeen_quarter_notes_in_midi_and_musicxml(tmp_path, capsys):
    import mido
    from music21 import converter

    mid, xml = tmp_path / "melody.mid", tmp_path / "melody.musicxml"
    assert main(["render", str(GRAMMARS / "eq_11_2_melody.lsys"), "-o", str(mid), "--musicxml", str(xml)]) == 0
    # MIDI, read back with mido: pitches, onsets and durations in beats
    f = mido.MidiFile(str(mid))
    assert f.type == 1 and len(f.tracks) == 2
    tick, started, notes = 0, {}, []
    for msg in f.tracks[1]:
        tick += msg.time
        if msg.type == "note_on" and msg.velocity:
            started[msg.note] = tick
        elif msg.type in ("note_off", "note_on"):
            notes.append((started.pop(msg.note) / f.ticks_per_beat, (tick - 0) / f.ticks_per_beat, msg.note))
    notes.sort()
    assert [n[2] for n in notes] == [PITCH[m] for m in MELODY]
    assert [n[0] for n in notes] == [float(i) for i in range(17)]
    assert [n[1] - n[0] for n in notes] == [1.0] * 17
    # MusicXML, read back with music21
    score = converter.parse(str(xml))
    assert len(score.parts) == 1
    got = [(n.pitch.midi, float(n.getOffsetInHierarchy(score)), float(n.quarterLength))
           for n in score.recurse().notes]
    assert got == [(PITCH[m], float(i), 1.0) for i, m in enumerate(MELODY)]
    out = capsys.readouterr().out
    assert out.splitlines() == [
        f"wrote {mid} (MIDI)",
        f"wrote {xml} (MusicXML)",
        "1 player: player (17 notes, channel 1, Acoustic Grand Piano)",
        "17 notes from derivation steps 0..5 in turn; 4.25 bars, 0:08.500 (17 beats)",
    ]


def test_the_console_script_renders(tmp_path):
    exe = Path(sys.executable).with_name("lsys-studio")
    mid = tmp_path / "x.mid"
    done = subprocess.run([str(exe), "render", str(GRAMMARS / "default.lsys"), "-o", str(mid), "--steps", "2"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "5 notes from derivation steps 0..2 in turn" in done.stdout and mid.stat().st_size > 50


def test_steps_beats_and_seed_options(tmp_path, capsys):
    mid = tmp_path / "m.mid"
    assert main(["render", str(GRAMMARS / "eq_11_2_melody.lsys"), "-o", str(mid), "--steps", "3"]) == 0
    assert "7 notes from derivation steps 0..3" in capsys.readouterr().out
    assert main(["render", str(GRAMMARS / "eq_11_2_melody.lsys"), "-o", str(mid), "--beats", "6"]) == 0
    assert "6 notes from derivation steps 0..3" in capsys.readouterr().out
    outs = []
    for seed in ("1", "1", "2"):
        assert main(["render", str(GRAMMARS / "markov_11_5_3.lsys"), "-o", str(mid), "--seed", seed]) == 0
        capsys.readouterr()
        outs.append(mid.read_bytes())
    assert outs[0] == outs[1] != outs[2]


def test_a_long_render_shows_progress_on_stderr(tmp_path, capsys):
    mid = tmp_path / "long.mid"
    assert main(["render", str(GRAMMARS / "markov_11_5_3.lsys"), "-o", str(mid), "--steps", "30000",
                 "--progress"]) == 0
    err = capsys.readouterr().err
    assert "render: derivation step" in err and f"render: writing {mid}" in err


def test_an_existing_output_is_kept_when_the_render_fails(tmp_path, capsys):
    mid = tmp_path / "out.mid"
    mid.write_bytes(b"old")
    src = tmp_path / "grow.lsys"
    src.write_text("set steps = 30;\naxiom: C;\nC -> C C;\n")
    assert main(["render", str(src), "-o", str(mid), "--max-modules", "1000"]) == 1
    assert "more than the limit of 1,000" in capsys.readouterr().err
    assert mid.read_bytes() == b"old"
    assert main(["render", str(src), "-o", str(mid), "--steps", "2"]) == 0
    assert mid.read_bytes()[:4] == b"MThd"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporary left behind


def test_warnings_are_printed_with_their_place(tmp_path, capsys):
    src = tmp_path / "loud.lsys"
    src.write_text("set steps = 0;\naxiom: C velN(3) D;\n")
    assert main(["render", str(src), "-o", str(tmp_path / "loud.mid")]) == 0
    err = capsys.readouterr().err
    assert f"{src}:2:10: warning: velN(x): x = 3 is outside 0..1; clamped to 1" in err


@pytest.mark.parametrize("argv, code, message", [
    (["render", "nowhere.lsys", "-o", "x.mid"], 2, "no such file: nowhere.lsys"),
    (["render", "{grammars}/default.lsys"], 2, "nothing to write: give -o OUT.mid"),
    (["render", "{grammars}/default.lsys", "-o", "x.mid", "--steps", "-1"], 2, "--steps must be 0 or more"),
    (["render", "{grammars}/default.lsys", "-o", "x.mid", "--beats", "0"], 2, "--beats must be a positive number"),
    (["render", "{grammars}/default.lsys", "-o", "no/such/folder/x.mid"], 2, "folder"),
    (["render", "{bad}", "-o", "x.mid"], 1, "bad.lsys:1:11: error: unknown player option 'chanel'"),
])
def test_errors_name_the_problem(tmp_path, capsys, monkeypatch, argv, code, message):
    (tmp_path / "bad.lsys").write_text("player p, chanel 3;\naxiom: C;\n")
    monkeypatch.chdir(tmp_path)
    argv = [a.format(grammars=GRAMMARS, bad=tmp_path / "bad.lsys") for a in argv]
    assert main(argv) == code
    assert message in capsys.readouterr().err


def test_wav_of_an_example_is_not_silent_and_lasts_as_long_as_the_composition(tmp_path, capsys):
    wav = tmp_path / "melody.wav"
    assert main(["render", str(GRAMMARS / "eq_11_2_melody.lsys"), "-o", str(tmp_path / "m.mid"),
                 "--wav", str(wav)]) == 0
    assert f"wrote {wav} (WAV)" in capsys.readouterr().out
    with wave.open(str(wav)) as w:
        rate, frames, channels = w.getframerate(), w.getnframes(), w.getnchannels()
        data = np.frombuffer(w.readframes(frames), dtype=np.int16).reshape(-1, channels) / 32768.0
    seconds = frames / rate
    assert 8.5 <= seconds <= 8.5 + 3.0  # 17 beats at 120 bpm, plus the synthesizer's release tail
    for start in np.arange(0.0, 8.5, 0.5):  # every half second of the piece sounds
        chunk = data[int(start * rate):int((start + 0.5) * rate)]
        assert np.sqrt(np.mean(chunk ** 2)) > 0.005, start
    assert np.sqrt(np.mean(data[: int(8.5 * rate)] ** 2)) > 0.02


def test_render_default_writes_what_demo_shows(tmp_path):
    if shutil.which("fluidsynth") is None:
        pytest.fail("fluidsynth not installed: run `make test`", pytrace=False)
    summary = render_default(tmp_path / "demo")
    names = sorted(os.listdir(tmp_path / "demo"))
    assert names == ["sonata.mid", "sonata.musicxml", "sonata.wav"]  # the showcase sonata (issue 14)
    assert summary.notes == 991 and summary.skipped == []
    assert "4 players: violin (279 notes, channel 1, Violin), piano (456 notes" in summary.text()


def test_render_writes_the_piano_roll_image_headlessly(tmp_path):
    # A child process: Qt's platform is fixed once per process, and this one must be "offscreen" (no
    # DISPLAY) without deciding the platform of the GUI tests that share this pytest process.
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    png = tmp_path / "roll.png"
    done = subprocess.run(
        [sys.executable, "-m", "lsys_studio.cli", "render", str(GRAMMARS / "eq_11_2_melody.lsys"),
         "--pianoroll", str(png)],
        env=env, capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
    assert f"wrote {png} (piano roll)" in done.stdout
