"""WAV export through FluidSynth: the file is not silent and lasts as long as the composition.

Tolerance: FluidSynth renders until its last voice dies away (2–5 s after the last note-off depending
on the instrument); the exporter cuts the file ``tail_seconds`` (default 2 s) after the composition's
end, so the WAV lasts between the composition and the composition plus that tail, to one frame.
"""

from __future__ import annotations

import wave

import numpy as np
import pytest

from lsys_studio.errors import LSysError
from lsys_studio.export.audio import (
    DEFAULT_TAIL_SECONDS,
    MissingSynthesizerError,
    find_soundfont,
    render_wav,
)
from lsys_studio.music.events import Note, Performance, PlayerInfo, Tempo

MELODY = [60, 64, 60, 67, 60, 64, 64, 60, 67, 60, 60, 67, 60, 64, 64, 64, 64]


def read_wav(path):
    with wave.open(str(path), "rb") as w:
        assert (w.getnchannels(), w.getsampwidth(), w.getframerate()) == (2, 2, 44100)
        frames = w.readframes(w.getnframes())
        seconds = w.getnframes() / w.getframerate()
    samples = np.frombuffer(frames, dtype="<i2").astype(np.float64) / 32768.0
    return samples.reshape(-1, 2), seconds


def rms(samples) -> float:
    return float(np.sqrt(np.mean(samples ** 2))) if samples.size else 0.0


def melody() -> Performance:
    return Performance(tuple(Note(float(i), 1.0, p, player="m") for i, p in enumerate(MELODY)),
                       title="Melody", players=(PlayerInfo("m", 1, 0),))


def test_melody_wav_is_loud_enough_and_lasts_the_composition(artifacts_dir):
    perf = melody()
    path = artifacts_dir / "melody_11_2.wav"
    render_wav(perf, path)
    samples, seconds = read_wav(path)
    assert perf.end_seconds == pytest.approx(8.5)
    assert perf.end_seconds <= seconds <= perf.end_seconds + DEFAULT_TAIL_SECONDS + 1 / 44100
    assert rms(samples) > 0.01  # about -40 dBFS: clearly audible, not silence
    # sound throughout the composition, not only at its start: every second carries signal
    for k in range(int(perf.end_seconds)):
        assert rms(samples[k * 44100:(k + 1) * 44100]) > 0.003, f"second {k} is silent"


def test_tempo_and_players_change_the_length(tmp_path):
    perf = Performance((Note(0, 4, 60, player="a"), Note(2, 6, 43, player="b", channel=2), Tempo(0, 60)),
                       players=(PlayerInfo("a", 1, 19), PlayerInfo("b", 2, 32)))
    render_wav(perf, tmp_path / "slow.wav", tail_seconds=0.5)
    samples, seconds = read_wav(tmp_path / "slow.wav")
    assert seconds == pytest.approx(8.5, abs=1 / 44100)  # 8 beats at 60 bpm plus the half-second tail
    assert rms(samples) > 0.01


def test_whole_tail_is_kept_when_asked(tmp_path):
    perf = Performance((Note(0, 1, 60),), players=(PlayerInfo("", 1, 89),))  # a pad with a long release
    render_wav(perf, tmp_path / "tail.wav", tail_seconds=None)
    _samples, seconds = read_wav(tmp_path / "tail.wav")
    assert seconds > perf.end_seconds + DEFAULT_TAIL_SECONDS


def test_silence_renders_as_silence(tmp_path):
    from lsys_studio.music.events import ControlChange

    render_wav(Performance((ControlChange(4, 7, 100),)), tmp_path / "quiet.wav")
    samples, seconds = read_wav(tmp_path / "quiet.wav")
    assert seconds >= 2.0
    assert rms(samples) < 1e-4


def test_missing_soundfont_names_what_to_install(tmp_path, monkeypatch):
    with pytest.raises(MissingSynthesizerError) as err:
        find_soundfont(tmp_path / "none.sf2")
    assert isinstance(err.value, LSysError)
    monkeypatch.delenv("LSYS_SOUNDFONT", raising=False)
    with pytest.raises(MissingSynthesizerError, match="apt-get install fluidsynth fluid-soundfont-gm"):
        find_soundfont(search=(str(tmp_path / "missing.sf2"),))  # as on a machine without soundfonts


def test_soundfont_is_found_in_the_standard_place(monkeypatch):
    monkeypatch.delenv("LSYS_SOUNDFONT", raising=False)
    assert find_soundfont() == "/usr/share/sounds/sf2/FluidR3_GM.sf2"


def test_missing_fluidsynth_names_what_to_install(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # a PATH on which no fluidsynth exists
    with pytest.raises(MissingSynthesizerError, match="apt-get install fluidsynth fluid-soundfont-gm"):
        render_wav(melody(), tmp_path / "x.wav")
    assert not (tmp_path / "x.wav").exists()


def test_existing_wav_survives_a_failed_render(tmp_path):
    target = tmp_path / "keep.wav"
    target.write_bytes(b"old")
    with pytest.raises(LSysError):
        render_wav(melody(), target, soundfont=tmp_path / "no-such.sf2")
    assert target.read_bytes() == b"old"
