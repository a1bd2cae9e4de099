"""Geometric sonification: a turtle's path heard as a melody (thesis 11.4.2).

Two mappings of the moves a turtle made, in the order it made them:

* ``height`` (Prusinkiewicz & Hanan's Hilbert curve, Figure 11-2): a horizontal line is a note; its
  height (world y) is the pitch, its length the duration. Consecutive horizontal moves with no move in
  between that changes the height (turns are fine) form one line; vertical moves only change the
  height; a pen-up move ``f`` is a rest. In general a move sounds for its horizontal extent
  (sqrt(dx^2 + dz^2)) at the pitch of its mean height. One step l of height is one scale step of the
  key, from the range's lowest scale note at the lowest point; a curve taller than the range is
  scaled down to fit, then rounded to the scale.
* ``angles`` (after Soddell & Soddell): the path is cut into strokes at every change of direction
  and every branch point; a stroke is a note lasting its length, and its pitch is its parent
  stroke's pitch moved by the turn between them, one scale step per delta degrees (left turns and
  upward pitches go up). The first stroke starts on the scale note nearest the middle of the range;
  pitches leaving the range are folded back by octaves.

Durations are ``beats_per_step`` beats per step length l.
"""

from __future__ import annotations

import math
import re

import numpy as np

from lsys_studio.errors import UsageError
from lsys_studio.music.events import KeySignature, Note, Performance, PlayerInfo, Tempo, TimeSignature
from lsys_studio.music.theory import MAJOR, MINOR, Key, note_to_midi
from lsys_studio.timing.tempo import DEFAULT_BPM

__all__ = ["MAPPINGS", "sonify", "sonify_performance", "scale_pitches", "parse_key", "parse_range",
           "DEFAULT_RANGE"]

MAPPINGS = ("height", "angles")
DEFAULT_RANGE = (48, 84)  # C3..C6
_KEY_RE = re.compile(r"^\s*([A-Ga-g][#&b]?)\s*(m|min|minor|maj|major)?\s*$")


def parse_key(text: str) -> Key:
    """``C``, ``F#``, ``E&`` or ``Eb`` (major); ``Am``, ``c# minor``, ``Bb major``."""
    m = _KEY_RE.match(text)
    if m is None:
        raise UsageError(f"not a key: {text!r} (write e.g. C, F#, E& or Eb, Am, 'c# minor')")
    tonic, mode = m.group(1), m.group(2) or ""
    tonic = tonic[0].upper() + tonic[1:].replace("b", "&")
    try:
        return Key.from_tonic(tonic, MINOR if mode.startswith("m") and mode not in ("maj", "major") else MAJOR)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def parse_range(text: str) -> tuple[int, int]:
    """``C3:C6`` -> (48, 84)."""
    parts = text.split(":")
    if len(parts) != 2:
        raise UsageError(f"not a pitch range: {text!r} (write LOW:HIGH, e.g. C3:C6)")
    try:
        low, high = (note_to_midi(p.strip()) for p in parts)
    except ValueError as exc:
        raise UsageError(f"pitch range {text!r}: {exc}") from None
    if low >= high:
        raise UsageError(f"pitch range {text!r}: the low note must be below the high note")
    return low, high


def scale_pitches(key: Key, low: int, high: int) -> list[int]:
    """The MIDI pitches of ``key``'s scale from ``low`` to ``high`` inclusive."""
    out = [p for p in range(low, high + 1) if p % 12 in key.scale]
    if not out:
        raise UsageError(f"no note of {key.tonic_name} {key.mode} lies between MIDI {low} and {high}")
    return out


def _height_notes(path, length: float, degrees: list[int], beats: float) -> list[tuple[float, int, float]]:
    ys = np.concatenate([path.start[:, 1], path.end[:, 1]])
    low, span = float(ys.min()), float(ys.max() - ys.min())
    unit = length
    if span / unit > len(degrees) - 1 + 1e-9:
        unit = span / (len(degrees) - 1)
    tol = 1e-9 * max(abs(length), 1.0)
    d = path.end - path.start
    horiz = np.hypot(d[:, 0], d[:, 2])
    mean_y = (path.start[:, 1] + path.end[:, 1]) / 2
    index = np.clip(np.floor((mean_y - low) / unit + 0.5), 0, len(degrees) - 1).astype(int)  # halves round up
    gap = np.ones(len(path), bool)
    gap[1:] = np.abs(path.start[1:] - path.end[:-1]).max(axis=1) > tol
    notes: list[list] = []
    t, open_note = 0.0, False
    for i in range(len(path)):
        if horiz[i] <= tol:
            open_note = False  # a vertical move ends a horizontal line
            continue
        dur = horiz[i] / length * beats
        pitch = degrees[index[i]]
        if not path.drawn[i]:
            open_note = False
        elif open_note and not gap[i] and notes[-1][1] == pitch:
            notes[-1][2] += dur
        else:
            notes.append([t, pitch, dur])
            open_note = True
        t += dur
    return [tuple(n) for n in notes]


def _signed_turn(h0: np.ndarray, h1: np.ndarray, u0: np.ndarray) -> float:
    """Degrees from heading h0 to h1: positive for a left turn or an upward pitch (about the frame u0)."""
    cross = np.cross(h0, h1)
    angle = math.degrees(math.atan2(float(np.linalg.norm(cross)), float(np.clip(np.dot(h0, h1), -1, 1))))
    left, upward = float(np.dot(cross, u0)), float(np.dot(h1, u0))
    sign = left if abs(left) >= abs(upward) else upward
    return angle if sign >= 0 else -angle


def _angle_notes(path, length: float, angle: float, degrees: list[int], beats: float):
    n = len(degrees)
    middle = (degrees[0] + degrees[-1]) / 2
    start_index = min(range(n), key=lambda k: (abs(degrees[k] - middle), k))
    if path.parent is None:
        raise UsageError("the 'angles' mapping needs a path with links (interpret(..., links=True))")
    stroke_of = np.full(len(path), -1)
    strokes: list[list] = []  # [pitch index, length]
    timeline: list[tuple[str, int | float]] = []  # ("note", stroke) or ("rest", beats)
    lengths = np.linalg.norm(path.end - path.start, axis=1)
    for i in range(len(path)):
        if not path.drawn[i]:
            timeline.append(("rest", lengths[i] / length * beats))
            continue
        p = int(path.parent[i])
        ps = stroke_of[p] if p >= 0 else -1
        same_way = p >= 0 and float(np.dot(path.heading[p], path.heading[i])) > 1 - 1e-12
        if ps >= 0 and same_way and not path.branched[i] and timeline and timeline[-1] == ("note", ps):
            strokes[ps][1] += lengths[i]
            stroke_of[i] = ps
            continue
        base = strokes[ps][0] if ps >= 0 else start_index
        steps = 0
        if p >= 0 and angle:
            steps = math.floor(_signed_turn(path.heading[p], path.heading[i], path.up[p]) / angle + 0.5)
        k = base + steps
        while k > n - 1 and k - 7 >= 0:
            k -= 7
        while k < 0 and k + 7 <= n - 1:
            k += 7
        strokes.append([min(max(k, 0), n - 1), lengths[i]])
        stroke_of[i] = len(strokes) - 1
        timeline.append(("note", len(strokes) - 1))
    notes, t = [], 0.0
    for kind, value in timeline:
        if kind == "rest":
            t += value
            continue
        k, ln = strokes[value]
        dur = ln / length * beats
        if dur > 0:
            notes.append((t, degrees[k], dur))
        t += dur
    return notes


def sonify(geometry, mapping: str = "height", key: Key | None = None, pitch_range: tuple[int, int] = DEFAULT_RANGE,
           beats_per_step: float = 1.0, velocity: int = 90, channel: int = 1,
           player: str = "turtle") -> list[Note]:
    """The notes of a turtle path (see the module docstring for the two mappings)."""
    if mapping not in MAPPINGS:
        raise UsageError(f"unknown mapping {mapping!r}; choose one of {', '.join(MAPPINGS)}")
    if not beats_per_step > 0:
        raise UsageError(f"beats per step must be positive, not {beats_per_step}")
    degrees = scale_pitches(key or Key(), *pitch_range)
    path, settings = geometry.path, geometry.settings
    if len(path) == 0:
        return []
    if mapping == "height":
        raw = _height_notes(path, settings.length, degrees, beats_per_step)
    else:
        raw = _angle_notes(path, settings.length, settings.angle, degrees, beats_per_step)
    return [Note(float(t), float(d), int(p), velocity, channel=channel, player=player, source=mapping)
            for t, p, d in raw]


def sonify_performance(geometry, *, title: str = "", bpm: float = DEFAULT_BPM, program: int = 0,
                       key: Key | None = None, **options) -> Performance:
    """:func:`sonify` as a one-player performance with tempo, 4/4 and the key signature."""
    key = key or Key()
    notes = sonify(geometry, key=key, **options)
    player = notes[0].player if notes else options.get("player", "turtle")
    events = [Tempo(0.0, bpm), TimeSignature(0.0, 4, 4), KeySignature(0.0, key.sharps, key.mode), *notes]
    return Performance(tuple(events), title, (PlayerInfo(player, options.get("channel", 1), program),))
