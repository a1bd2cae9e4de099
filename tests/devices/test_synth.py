"""The built-in synthesiser without an audio system (audio="none", samples pulled): what each message does
to the sound, the SoundFont search and its messages, and ``play`` without a SoundFont."""

from __future__ import annotations

import subprocess
import sys

import mido
import numpy as np
import pytest

from lsys_studio.devices.synth import BuiltinSynth, SynthError, audio_choice, find_soundfont

RATE = 48000


@pytest.fixture
def synth():
    s = BuiltinSynth(audio="none", sample_rate=RATE)
    yield s
    s.close()


def peak_midi(block: np.ndarray) -> float:
    x = block.mean(axis=1)
    spectrum = np.abs(np.fft.rfft(x * np.hanning(len(x))))
    freqs = np.fft.rfftfreq(len(x), 1 / RATE)
    return 69 + 12 * np.log2(freqs[np.argmax(spectrum[1:]) + 1] / 440)


def rms(block: np.ndarray) -> float:
    return float(np.sqrt(np.mean(block ** 2)))


def test_notes_programs_bend_and_controllers_change_the_sound(synth):
    synth.send(mido.Message("program_change", channel=0, program=73))  # flute
    synth.send(mido.Message("note_on", channel=0, note=69, velocity=100))
    synth.render(RATE // 4)
    held = synth.render(RATE)
    assert rms(held) > 0.005 and abs(peak_midi(held) - 69) < 0.5
    synth.send(mido.Message("pitchwheel", channel=0, pitch=8191))  # +2 semitones (the default range)
    synth.render(RATE // 10)
    assert abs(peak_midi(synth.render(RATE)) - 71) < 0.5
    synth.send(mido.Message("pitchwheel", channel=0, pitch=0))
    synth.send(mido.Message("control_change", channel=0, control=10, value=0))  # hard left
    synth.render(RATE // 10)
    left = synth.render(RATE // 2)
    assert rms(left[:, 0]) > 2 * rms(left[:, 1])
    loud = rms(left)
    synth.send(mido.Message("control_change", channel=0, control=7, value=20))  # volume down
    synth.render(RATE // 10)
    assert rms(synth.render(RATE // 2)) < loud / 4
    synth.send(mido.Message("note_off", channel=0, note=69))
    synth.render(RATE)
    assert rms(synth.render(RATE // 10)) < 1e-3


def test_cancel_cuts_every_voice_and_keeps_the_controllers(synth):
    synth.send(mido.Message("program_change", channel=2, program=48))  # strings: a long release
    synth.send(mido.Message("control_change", channel=2, control=7, value=77))
    for note in (48, 55, 64):
        synth.send(mido.Message("note_on", channel=2, note=note, velocity=110))
    synth.render(RATE // 2)
    assert synth.voices() > 0
    synth.cancel()
    synth.render(RATE // 50)
    assert synth.voices() == 0 and rms(synth.render(RATE // 10)) < 1e-4
    assert synth._synth.get_cc(2, 7) == 77 and synth._synth.program_info(2)[2] == 48


def test_the_soundfont_is_found_in_the_standard_places_or_said_how_to_get_one(tmp_path, monkeypatch):
    monkeypatch.delenv("LSYS_SOUNDFONT", raising=False)
    assert find_soundfont().suffix in (".sf2", ".sf3")  # fluid-soundfont-gm is installed here
    mine = tmp_path / "mine.sf2"
    mine.write_bytes(b"RIFF")
    assert find_soundfont(mine) == mine
    monkeypatch.setenv("LSYS_SOUNDFONT", str(tmp_path / "missing.sf2"))
    with pytest.raises(SynthError, match="apt install fluid-soundfont-gm"):
        find_soundfont()
    with pytest.raises(SynthError, match="cannot load SoundFont"):
        BuiltinSynth(mine, audio="none")  # not a real SoundFont
    with pytest.raises(SynthError, match="choose one of"):
        audio_choice("oss")
    assert audio_choice("pipewire") == "pulseaudio"


def test_play_without_a_soundfont_says_how_to_fix_it(tmp_path):
    env = {"LSYS_SOUNDFONT": str(tmp_path / "none.sf2"), "PATH": "/usr/bin:/bin"}
    piece = tmp_path / "p.lsys"
    piece.write_text("axiom: C D E;\n")
    proc = subprocess.run([sys.executable, "-m", "lsys_studio.cli", "play", str(piece)], capture_output=True,
                          text=True, timeout=60, env={**env, "PYTHONPATH": ":".join(sys.path)})
    assert proc.returncode == 2
    assert "fluid-soundfont-gm" in proc.stderr and "--port" in proc.stderr and "Traceback" not in proc.stderr


def test_an_audio_system_that_cannot_be_opened_is_said_with_the_fix(monkeypatch, capfd):
    monkeypatch.setenv("JACK_DEFAULT_SERVER", "lsys-no-such-server")
    monkeypatch.setenv("JACK_NO_START_SERVER", "1")
    with pytest.raises(SynthError, match="LSYS_AUDIO=jack"):
        BuiltinSynth(audio="jack")
    try:
        synth = BuiltinSynth()  # auto: no JACK server here, so PulseAudio/PipeWire, else ALSA
    except SynthError as exc:  # this machine has neither (no sound card): the message says what to do
        assert "start a JACK server" in str(exc) and "PulseAudio" in str(exc) and "aplay -l" in str(exc)
    else:
        assert synth.backend in ("pulseaudio", "alsa")
        synth.close()
    assert "ALSA lib" not in capfd.readouterr().err  # the libraries' own lines are held back
