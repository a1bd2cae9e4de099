"""Audio export: a performance rendered to WAV by the FluidSynth command line with a General-MIDI
soundfont. When FluidSynth or a soundfont is missing, the error says exactly what to install.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import wave

from lsys_studio.errors import LSysError
from lsys_studio.export.atomic import atomic_path, outside_group
from lsys_studio.export.midifile import DEFAULT_PPQ, write_midi
from lsys_studio.music.events import Performance

__all__ = ["AudioExportError", "MissingSynthesizerError", "find_soundfont", "find_fluidsynth", "render_wav",
           "render_midi_file", "SOUNDFONT_PATHS", "INSTALL_HINT", "DEFAULT_TAIL_SECONDS"]

INSTALL_HINT = "apt-get install fluidsynth fluid-soundfont-gm"
DEFAULT_TAIL_SECONDS = 2.0

#: Where Debian, Fedora, Arch and Homebrew put a General-MIDI soundfont, most specific first.
SOUNDFONT_PATHS = (
    "/usr/share/sounds/sf2/FluidR3_GM.sf2",
    "/usr/share/sounds/sf2/default-GM.sf2",
    "/usr/share/soundfonts/FluidR3_GM.sf2",
    "/usr/share/soundfonts/default.sf2",
    "/usr/share/soundfonts/FluidR3_GM2-2.sf2",
    "/usr/local/share/soundfonts/default.sf2",
    "/opt/homebrew/share/soundfonts/default.sf2",
)


class AudioExportError(LSysError):
    """Rendering audio failed (the synthesizer reported an error or wrote nothing)."""


class MissingSynthesizerError(AudioExportError):
    """FluidSynth or a General-MIDI soundfont is not installed; the message names the packages."""


def find_fluidsynth() -> str:
    """Path of the ``fluidsynth`` program, or MissingSynthesizerError."""
    path = shutil.which("fluidsynth")
    if path is None:
        raise MissingSynthesizerError(f"audio export needs the FluidSynth program, which is not installed: "
                                      f"{INSTALL_HINT}")
    return path


def find_soundfont(soundfont: str | os.PathLike | None = None,
                   search: tuple[str, ...] = SOUNDFONT_PATHS) -> str:
    """The given soundfont, else ``$LSYS_SOUNDFONT``, else the first of ``search`` that exists."""
    if soundfont is not None:
        if not os.path.isfile(soundfont):
            raise MissingSynthesizerError(f"soundfont {os.fspath(soundfont)!r} does not exist")
        return os.fspath(soundfont)
    env = os.environ.get("LSYS_SOUNDFONT")
    for candidate in ((env,) if env else ()) + tuple(search):
        if os.path.isfile(candidate):
            return candidate
    raise MissingSynthesizerError("audio export needs a General-MIDI soundfont and none was found (looked in "
                                  f"{', '.join(search)}): {INSTALL_HINT}")


def render_midi_file(midi_path: str | os.PathLike, wav_path: str | os.PathLike, *,
                     soundfont: str | os.PathLike | None = None, sample_rate: int = 44100,
                     gain: float = 0.7, tail_seconds: float | None = DEFAULT_TAIL_SECONDS,
                     timeout: float | None = 600) -> str:
    """Render a MIDI file to a 16-bit stereo WAV at ``wav_path`` (replaced only once fully written).

    FluidSynth renders until its last voice has died away, which takes from about 2 s (organ) to 5 s
    (pads) after the last note-off. With ``tail_seconds`` the file is cut that long after the end of the
    MIDI file (with a short fade), so its length is predictable; ``None`` keeps FluidSynth's whole tail."""
    import mido

    program = find_fluidsynth()
    sf2 = find_soundfont(soundfont)
    with tempfile.TemporaryDirectory(prefix="lsys-audio-") as tmpdir:
        raw = os.path.join(tmpdir, "raw.wav")
        cmd = [program, "-ni", "-q", "-g", str(gain), "-r", str(sample_rate), "-T", "wav", "-O", "s16",
               "-F", raw, sf2, os.fspath(midi_path)]
        try:
            done = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                                  timeout=timeout, check=False)
        except subprocess.TimeoutExpired as exc:
            raise AudioExportError(f"fluidsynth did not finish rendering within {timeout} s") from exc
        if done.returncode != 0 or not os.path.isfile(raw) or not os.path.getsize(raw):
            detail = (done.stderr or done.stdout).strip()
            raise AudioExportError(f"fluidsynth failed (exit {done.returncode}) rendering "
                                   f"{os.fspath(midi_path)}: {detail or 'no output'}")
        keep = None
        if tail_seconds is not None:
            keep = mido.MidiFile(os.fspath(midi_path)).length + max(0.0, tail_seconds)
        with atomic_path(wav_path) as tmp:
            _copy_wav(raw, tmp, keep)
    return os.fspath(wav_path)


def _copy_wav(src: str, dst: str, keep_seconds: float | None, fade_seconds: float = 0.05) -> None:
    """Copy a 16-bit WAV, cutting it after ``keep_seconds`` with a linear fade-out before the cut."""
    import numpy as np

    with wave.open(src, "rb") as r, wave.open(dst, "wb") as w:
        w.setparams(r.getparams())
        rate, channels, total = r.getframerate(), r.getnchannels(), r.getnframes()
        keep = total if keep_seconds is None else min(total, round(keep_seconds * rate))
        fade_from = keep - min(keep, round(fade_seconds * rate)) if keep < total else keep
        pos = 0
        while pos < keep:
            n = min(rate, keep - pos)
            frames = r.readframes(n)
            if pos + n > fade_from:
                a = np.frombuffer(frames, dtype="<i2").reshape(-1, channels).astype(np.float64)
                idx = np.arange(pos, pos + len(a))
                a *= np.clip((keep - idx) / max(1, keep - fade_from), 0.0, 1.0)[:, None]
                frames = a.astype("<i2").tobytes()
            w.writeframes(frames)
            pos += n


def render_wav(performance: Performance, wav_path: str | os.PathLike, *,
               soundfont: str | os.PathLike | None = None, sample_rate: int = 44100, gain: float = 0.7,
               tail_seconds: float | None = DEFAULT_TAIL_SECONDS, ppq: int = DEFAULT_PPQ) -> str:
    """Render ``performance`` to WAV: its MIDI file goes to a temporary place, then through FluidSynth.
    The WAV lasts the composition plus at most ``tail_seconds`` of release."""
    find_fluidsynth()
    find_soundfont(soundfont)  # fail before any work when the tools are missing
    with tempfile.TemporaryDirectory(prefix="lsys-audio-") as tmpdir:
        with outside_group():  # FluidSynth reads this file now, whatever group the WAV belongs to
            midi = write_midi(performance, os.path.join(tmpdir, "render.mid"), ppq)
        return render_midi_file(midi, wav_path, soundfont=soundfont, sample_rate=sample_rate, gain=gain,
                                tail_seconds=tail_seconds)
