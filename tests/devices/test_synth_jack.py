"""The built-in synthesiser on a real JACK server (the dummy driver), heard by a separate JACK process.

Nothing is mocked: FluidSynth's own JACK client plays the FluidR3 GM SoundFont, driven by the Conductor
through the scheduler; ``audio_peer.py`` records its ports in another process, stamping every cycle on the
monotonic clock. Timing is judged only on runs in which JACK kept time (no XRun); content always.
"""

from __future__ import annotations

import random
import time
import wave
from pathlib import Path

import numpy as np
import pytest
from support import audio_peer

from lsys_studio.devices.synth import BuiltinSynth
from lsys_studio.interpret.select import development_for
from lsys_studio.lang.loader import load
from lsys_studio.playback.conductor import Conductor

#: real-time: run alone, after the parallel part of `make test`.
pytestmark = pytest.mark.realtime

#: 208 sixteenth notes at 180 bpm on a xylophone (a sharp attack: FluidR3's own onset is 0.5 ms at every pitch).
XYLOPHONE = ('set bpm = 180; set steps = 25;\naxiom: SN C D E G A G E D;\nC -> D; D -> E; E -> G; G -> A; A -> C;\n'
           'player lead, program "Xylophone";\n')
#: One held note on a flute (its fundamental is the strongest partial) and one low on an organ.
HELD = 'set bpm = 60; set steps = 0;\naxiom: WN A HN R WN C3;\nplayer lead, program "Flute";\n'
SILENT_RMS = 1e-3  # -60 dBFS: "silent"


def development(text: str):
    return development_for(load(text))


@pytest.fixture(scope="module")
def synth(jack_server):
    s = BuiltinSynth(audio="jack", autoconnect=False, client_name="lsys-synth-test")
    assert s.backend == "jack" and s.ports == ["lsys-synth-test:left", "lsys-synth-test:right"]
    yield s
    s.close()


def note_deadlines(conductor) -> list[tuple[int, int]]:
    """(deadline ns, note) of every note-on the scheduler hands over, collected as it goes."""
    got: list[tuple[int, int]] = []

    def on_sent(deadline, _sent, message):
        if message.type == "note_on" and message.velocity:
            got.append((deadline, message.note))

    conductor.scheduler.on_sent = on_sent
    return got


def write_wav(path: Path, rec) -> None:
    """The recording as 16-bit stereo WAV (artifacts/, to listen to)."""
    data = np.clip(rec.audio, -1, 1)
    with wave.open(str(path), "wb") as w:
        w.setnchannels(data.shape[1])
        w.setsampwidth(2)
        w.setframerate(rec.rate)
        w.writeframes((data * 32767).astype("<i2").tobytes())


def test_every_note_sounds_at_its_scheduled_time(synth, jack_server, tmp_path, artifacts_dir):
    period_s = jack_server.period / jack_server.sample_rate
    for _attempt in range(3):
        xruns = jack_server.xruns()
        with audio_peer.recorder(synth.ports, tmp_path) as rec:
            c = Conductor(development(XYLOPHONE), output=synth)
            deadlines = note_deadlines(c)
            c.play()
            assert c.wait(60) and c.drained(10)
            time.sleep(0.3)
            c.close()
        lost = jack_server.xruns() - xruns
        recording = rec.result
        assert len(deadlines) == 208
        delays = audio_peer.onsets(recording, [t for t, _ in deadlines])
        missing = [i for i, d in enumerate(delays) if d is None]
        assert not missing, f"no onset heard for notes {missing[:10]}"
        if lost == 0:
            break
    write_wav(artifacts_dir / "synth_xylophone.wav", recording)
    errors = np.abs(np.array(delays))
    p99 = float(np.percentile(errors, 99))
    print(f"onset |error| p50 {1000 * np.median(errors):.2f} ms, p99 {1000 * p99:.2f} ms, "
          f"max {1000 * errors.max():.2f} ms over {len(errors)} notes; {lost} xruns")
    if lost == 0:  # JACK kept time: judge timing
        assert p99 <= period_s + 0.005


def test_a_held_notes_spectral_peak_is_its_pitch(synth, jack_server, tmp_path, artifacts_dir):
    with audio_peer.recorder(synth.ports, tmp_path) as rec:
        c = Conductor(development(HELD), output=synth)
        deadlines = note_deadlines(c)
        c.play()
        assert c.wait(30) and c.drained(10)
        time.sleep(0.3)
        c.close()
    recording = rec.result
    wav = artifacts_dir / "synth_held.wav"
    write_wav(wav, recording)
    assert len(deadlines) == 2
    with wave.open(str(wav), "rb") as w:  # listen to the file written: its samples are what is judged
        assert w.getframerate() == recording.rate and w.getnchannels() == 2
        frames = np.frombuffer(w.readframes(w.getnframes()), "<i2").reshape(-1, 2) / 32768.0
    mono = frames.mean(axis=1)
    for start_ns, note in deadlines:
        a = recording.frame_of_ns(start_ns + 300_000_000)
        chunk = mono[a:a + recording.rate]  # one second of the held note, past its attack
        assert np.sqrt(np.mean(chunk ** 2)) > 0.005, "the held note is silent"
        spectrum = np.abs(np.fft.rfft(chunk * np.hanning(len(chunk))))
        freqs = np.fft.rfftfreq(len(chunk), 1 / recording.rate)
        peak = freqs[np.argmax(spectrum[1:]) + 1]
        heard = 69 + 12 * np.log2(peak / 440)
        assert abs(heard - note) <= 1, f"note {note} sounded with its peak at {peak:.1f} Hz (MIDI {heard:.2f})"


def test_silent_after_stop_also_after_200_random_transport_operations(synth, jack_server, tmp_path):
    rng = random.Random(16)
    checks: list[tuple[int, int]] = []  # (stop ns, next operation ns): silent from stop + 0.3 s until then
    with audio_peer.recorder(synth.ports, tmp_path) as rec:
        c = Conductor(development(XYLOPHONE), output=synth)
        c.play()
        time.sleep(1.0)
        c.stop()
        stopped = time.monotonic_ns()
        time.sleep(0.6)
        checks.append((stopped, time.monotonic_ns()))
        for _ in range(200):
            op = rng.choice(("play", "play", "stop", "locate", "tempo"))
            if op == "play":
                c.play()
            elif op == "stop":
                c.stop()
            elif op == "locate":
                c.locate(rng.uniform(0, 40))
            else:
                c.set_tempo(rng.uniform(60, 400))
            if op == "stop" and rng.random() < 0.25:
                stopped = time.monotonic_ns()
                time.sleep(0.5)
                checks.append((stopped, time.monotonic_ns()))
            else:
                time.sleep(rng.uniform(0, 0.08))
        c.play()
        time.sleep(0.5)
        c.stop()
        stopped = time.monotonic_ns()
        time.sleep(0.7)
        checks.append((stopped, time.monotonic_ns()))
        c.close()
    recording = rec.result
    assert recording.rms_after(checks[0][0] - 500_000_000, 0.4) > 0.005, "nothing played before the first stop"
    loud = []
    for stop_ns, until_ns in checks:
        start = stop_ns + 300_000_000
        level = recording.rms_after(start, (until_ns - start) / 1e9)
        if level > SILENT_RMS:
            loud.append((round((stop_ns - checks[0][0]) / 1e9, 2), round(level, 4), [round(recording.rms_after(stop_ns + k * 50_000_000, 0.05), 4) for k in range(12)]))
    assert len(checks) >= 10 and not loud, f"{len(loud)} of {len(checks)} stops still sounded after 0.3 s: {loud[:5]}"


#: A program, volume and pan set once at the start, then long notes: a locate into the middle must chase them.
CHASED = 'set bpm = 120; set steps = 0;\naxiom: pc(41) vol(0.3) pan(0.2) WN C WN D WN E WN F;\n'


def test_after_a_locate_the_program_and_controllers_are_chased_and_nothing_keeps_sounding(synth):
    import mido

    c = Conductor(development(CHASED), output=synth)
    try:
        for message in (mido.Message("program_change", channel=0, program=0),  # another state than the music's
                        mido.Message("control_change", channel=0, control=7, value=127),
                        mido.Message("control_change", channel=0, control=10, value=64)):
            synth.send(message)
        c.locate(8)
        c.play()
        deadline = time.monotonic() + 10
        while synth.voices() == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert synth.voices() > 0, "nothing sounded after the locate"
        state = synth._synth.program_info(0)[2], synth._synth.get_cc(0, 7), synth._synth.get_cc(0, 10)
        assert state == (40, round(0.3 * 127), round(0.2 * 127)), state
        c.locate(2)  # while sounding: the old note is cut, the new one starts
        time.sleep(0.5)
        c.stop()
        time.sleep(0.1)
        assert synth.voices() == 0
    finally:
        c.close()


def test_play_without_a_port_plays_on_the_builtin_synth(jack_server, tmp_path):
    import os
    import subprocess
    import sys

    piece = tmp_path / "scale.lsys"
    # four seconds of rests first: the recorder (a fresh interpreter) must be listening before the first note
    piece.write_text('set bpm = 120;\naxiom: R R R R R R R R C D E F G A B C5;\nplayer lead, program "Xylophone";\n')
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen([sys.executable, "-m", "lsys_studio.cli", "play", str(piece)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 90  # a fresh interpreter and the 140 MB SoundFont: slow when busy
        while True:  # its JACK ports appear, then the recorder listens before the first note (after 4 s)
            ports = subprocess.run(["jack_lsp", "-s", jack_server.name], capture_output=True, text=True).stdout
            if "LSys Studio synth:left" in ports or proc.poll() is not None or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        assert proc.poll() is None, f"play ended before its synth's ports appeared: {proc.communicate()[1]}"
        with audio_peer.recorder(["LSys Studio synth:left", "LSys Studio synth:right"], tmp_path,
                                 name="lsys-cli-rec") as rec:
            out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "into Built-in synth (jack, FluidR3_GM.sf2)" in err and "played 16 notes" in out
    level = float(np.sqrt(np.mean(rec.result.mono() ** 2)))
    assert level > 0.003, f"play on the built-in synth was silent (RMS {level:.5f})"
