"""The external programs the product drives: FluidSynth (audio rendering) and MuseScore 3 (MusicXML reader)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

SOUNDFONT = Path("/usr/share/sounds/sf2/FluidR3_GM.sf2")


def _run(*argv: str, **env: str) -> subprocess.CompletedProcess[str]:
    if shutil.which(argv[0]) is None:
        pytest.fail(
            f"`{argv[0]}` not found: run `make test` (as root it installs system packages)", pytrace=False
        )
    return subprocess.run(argv, capture_output=True, text=True, timeout=60, env={**os.environ, **env})


def test_fluidsynth_reports_its_version():
    result = _run("fluidsynth", "--version")
    assert result.returncode == 0, result.stderr
    assert "FluidSynth" in result.stdout


def test_general_midi_soundfont_is_installed():
    assert SOUNDFONT.is_file() and SOUNDFONT.stat().st_size > 1_000_000


def test_musescore3_reports_its_version_headless():
    result = _run("mscore3", "--version", QT_QPA_PLATFORM="offscreen")
    assert result.returncode == 0, result.stderr
    assert "MuseScore" in result.stdout + result.stderr
