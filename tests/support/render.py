"""Helpers for the player and composition tests: render a program to real files and read them back.

pytest runs with --import-mode=importlib, so helpers are fixtures (test modules cannot import each other).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from fractions import Fraction
from pathlib import Path

import pytest

from lsys_studio.cli.render import render_file
from lsys_studio.develop.engines import derive
from lsys_studio.lang.lsys_parser import parse_lsys
from support.paths import REPO

REPO = REPO
GRAMMARS = REPO / "grammars"


def _render(tmp_path: Path):
    counter = iter(range(1_000_000))

    def render(text: str, *, musicxml: bool = False, wav: bool = False, name: str | None = None, **options):
        """Write ``text`` to a .lsys file, render it; returns (summary, paths dict)."""
        k = next(counter)
        src = tmp_path / (name or f"piece{k}.lsys")
        src.write_text(text, encoding="utf-8")
        paths = {"midi": tmp_path / f"{src.stem}.mid"}
        if musicxml:
            paths["musicxml"] = tmp_path / f"{src.stem}.musicxml"
        if wav:
            paths["wav"] = tmp_path / f"{src.stem}.wav"
        summary = render_file(src, midi=str(paths["midi"]), musicxml=str(paths.get("musicxml") or "") or None,
                              wav=str(paths.get("wav") or "") or None, **options)
        return summary, paths

    return render


@pytest.fixture
def render(tmp_path):
    """render(text, musicxml=False, wav=False, **options) -> (RenderSummary, {"midi": path, ...})."""
    return _render(tmp_path)


def _midi_rows(path) -> list[tuple[int, int, tuple[int, ...]]]:
    """(track, absolute tick, message bytes) of every channel, sysex, tempo and key message in a MIDI file."""
    import mido

    rows = []
    for ti, track in enumerate(mido.MidiFile(str(path)).tracks):
        tick = 0
        for msg in track:
            tick += msg.time
            if msg.is_meta and msg.type not in ("set_tempo", "key_signature", "marker", "time_signature"):
                continue
            rows.append((ti, tick, tuple(msg.bytes())))
    return rows


@pytest.fixture
def midi_rows():
    """midi_rows(path) -> [(track, tick, bytes), ...] in file order."""
    return _midi_rows


def _midi_notes(path) -> list[tuple[float, float, int, int, int]]:
    """(start beats, duration beats, pitch, velocity, channel 1-16) of every note, paired on/off, sorted."""
    import mido

    mid = mido.MidiFile(str(path))
    ppq = mid.ticks_per_beat
    out = []
    for track in mid.tracks:
        tick, open_ = 0, {}
        for msg in track:
            tick += msg.time
            if msg.type == "note_on" and msg.velocity > 0:
                open_[(msg.channel, msg.note)] = (tick, msg.velocity)
            elif msg.type in ("note_off", "note_on"):
                start, vel = open_.pop((msg.channel, msg.note))
                out.append((start / ppq, (tick - start) / ppq, msg.note, vel, msg.channel + 1))
        assert not open_, f"note-ons without note-offs: {open_}"
    return sorted(out)


@pytest.fixture
def midi_notes():
    """midi_notes(path) -> [(start, duration, pitch, velocity, channel), ...] read back with mido."""
    return _midi_notes


def instrument_clashes(part: ET.Element) -> list[tuple[int, str]]:
    """Where MuseScore 3's first import pass files a second instrument at a moment that already has one
    (it logs "instr 'ID', tick N/D (TICKS): element already exists" and keeps the first), as (ticks at 480 a
    quarter, instrument id). That pass keeps one instrument per moment for instrument changes: each note
    files its ``<instrument id>`` (a rest an empty one) unless that is the one in force, and times a chord's
    later notes at the end of its first. Two drums struck together always meet there (MuseScore's own
    drum-set files do too); its second pass still gives every note its drum."""
    divisions, start = 1, Fraction(0)
    filed: dict[Fraction, str] = {}
    clashes = []
    for measure in part.findall("measure"):
        now = end = Fraction(0)
        for el in measure:
            if el.tag == "attributes" and el.findtext("divisions"):
                divisions = int(el.findtext("divisions") or 1)
            elif el.tag in ("backup", "forward"):
                d = Fraction(int(el.findtext("duration") or 0), divisions)
                now = now - d if el.tag == "backup" else now + d
            elif el.tag == "note":
                t = start + now
                inst = el.find("instrument")
                ident = inst.get("id", "") if inst is not None else ""
                times = [k for k in filed if k <= t]
                if ident != (filed[max(times)] if times else ""):
                    if t in filed:
                        clashes.append((int(t * 480), ident))
                    else:
                        filed[t] = ident
                if el.find("chord") is None and el.find("grace") is None:
                    now += Fraction(int(el.findtext("duration") or 0), divisions)
            end = max(end, now)
        start += end
    return clashes


_CLASH = re.compile(r"instr '([^']*)', tick \S+ \((\d+)\): element already exists")


def _predicted_clashes(path) -> set[tuple[int, str]]:
    root = ET.parse(path).getroot()
    return {c for part in root.findall("part") for c in instrument_clashes(part)}


def _musescore(path, tmp_dir: Path, out_suffix: str = ".pdf") -> str:
    """Open a MusicXML file in MuseScore 3 (convert to PDF, headless); fail on any error or warning.
    The one line let through is MuseScore 3's instrument-change note on drums struck together, and only
    exactly where :func:`instrument_clashes` replays it (its own drum-set files print it too)."""
    program = shutil.which("mscore3")
    if program is None:
        pytest.fail("`mscore3` not found: run `make test` (as root it installs system packages)", pytrace=False)
    runtime = tmp_dir / "xdg-runtime"
    runtime.mkdir(mode=0o700, exist_ok=True)
    pdf = tmp_dir / (Path(path).stem + out_suffix)
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", "XDG_RUNTIME_DIR": str(runtime)}
    done = subprocess.run([program, "-o", str(pdf), str(path)], capture_output=True, text=True, timeout=180,
                          env=env, stdin=subprocess.DEVNULL)
    output = done.stdout + done.stderr
    assert done.returncode == 0, output
    assert pdf.is_file() and pdf.stat().st_size > 1000, output
    expected = (f"convert <{path}>...", f"to <{pdf}>", "... success!")
    lines = [line.strip() for line in output.splitlines() if line.strip() and line.strip() not in expected]
    clashes = {(int(m[2]), m[1]) for m in map(_CLASH.fullmatch, lines) if m}
    other = [line for line in lines if not _CLASH.fullmatch(line)]
    if out_suffix != ".pdf":  # MuseScore's exporter prints a line per drum note ("chord 0x... pitch N")
        other = [line for line in other if not re.fullmatch(r"chord 0x[0-9a-f]+ note 0x[0-9a-f]+ pitch \d+", line)]
    assert not other, f"MuseScore printed more than its success lines for {path}:\n{output}"
    assert clashes == _predicted_clashes(path), f"MuseScore's drum-instrument notes are not the replayed ones:\n{output}"
    return output


@pytest.fixture
def musescore(tmp_path):
    """musescore(path, out_suffix=".pdf"): open a MusicXML file in MuseScore 3 and convert it (to PDF, or
    to MusicXML with ".musicxml"); fails on any error or warning line."""
    return lambda path, out_suffix=".pdf": _musescore(path, tmp_path, out_suffix)


@pytest.fixture
def word():
    """word(text) -> the axiom of ``axiom: text;`` as a Word (the parser splits the modules)."""
    return lambda text: derive(parse_lsys(f"axiom: {text};"), 0)
