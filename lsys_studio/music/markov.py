"""Markov models learned from music and written as stochastic L-systems (thesis 11.3.4, 11.5.3).

An N-th order model predicts the next note from the N before it. It is learned by counting, in one or
more melodies, which note follows each run of N notes (a row of the transition matrix, normalised to sum
to 1, eq. 11.1). A melody comes from a list of notes, a MIDI file (mido), a MusicXML file or a piece of
music21's corpus (``bach/bwv66.6``), one part of it; rests split it, and the notes that begin phrases
(the first note, the notes after a fermata or a rest) give how often each note starts a phrase.

The model is written as a readable stochastic ``.lsys`` program whose word is one note at a time, so
playing every derivation step in turn walks the chain. Order 1 is the grammar of 11.5.3 (``C -> D : 2/3``);
order N >= 2 needs context (11.6.3), written as what was played before: ``A4 B4 | C#5 -> D5 : 1/2``. The
end of a melody becomes a rest ``,``; the axiom is a rest too, rewritten to a phrase start drawn with the
learned frequencies, and what follows a rest is learned from how phrases begin, so the chain never stops.
``smooth`` gives every unseen transition of a row a small probability (the rest shrinks so the row still
sums to 1; for N >= 2 an unseen context then backs off to the order-1 rows). :meth:`MarkovModel.report`
finds the transient, absorbing and recurrent states (ergodic: exactly one recurrent class).
"""

from __future__ import annotations

import json
import math
import os
import struct
import zipfile
from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import mido

from lsys_studio import cache
from lsys_studio.errors import UsageError
from lsys_studio.music.theory import DURATIONS, midi_to_name, parse_note_name

__all__ = ["Melody", "MarkovModel", "ChainReport", "learn", "melodies_from", "from_matrix", "BOUNDARY",
           "duration_suffix"]

BOUNDARY = ","  # the rest: where a melody ends and the next phrase begins
_SUFFIX = {v: k[0].lower() for k, v in DURATIONS.items()}  # 4.0 -> "w", 1.0 -> "q", ...
_MIDI_EXT = (".mid", ".midi")
MAX_SCORE_BYTES = 32 * 1024 * 1024  # the largest MIDI or MusicXML file read, and what an .mxl may unpack to
_DRUMS = 9  # MIDI channel 10 (0-based 9): General MIDI percussion, not a melody
_XML_EXT = (".xml", ".musicxml", ".mxl", ".krn", ".abc")


@dataclass(frozen=True, slots=True)
class Melody:
    """One voice's notes (tokens: note names such as ``F#4``, with durations ``F#4_q``), where phrases start."""

    tokens: tuple[str, ...]
    phrase_starts: frozenset[int] = frozenset({0})
    source: str = ""


def duration_suffix(beats: float) -> str:
    """``q`` for a quarter, ``qd`` dotted, ``e3`` a triplet eighth; other lengths in 1/48 beats (``b72``)."""
    for base, s in _SUFFIX.items():
        if math.isclose(beats, base):
            return s
        if math.isclose(beats, base * 1.5):
            return s + "d"
        if math.isclose(beats, base * 2 / 3):
            return s + "3"
    return f"b{max(1, round(beats * 48))}"  # never b0 or less: the token must read back as a length


def _token(name: str, beats: float | None) -> str:
    return name if beats is None else f"{name}_{duration_suffix(beats)}"


def _split(token: str) -> tuple[str, float | None]:
    """(note name, beats) of a token."""
    if "_" not in token:
        return token, None
    name, suffix = token.split("_", 1)
    if suffix.startswith("b"):
        return name, int(suffix[1:]) / 48
    base = next(v for v, s in _SUFFIX.items() if s == suffix[0])
    if suffix.endswith("d"):
        return name, base * 1.5
    if suffix.endswith("3"):
        return name, base * 2 / 3
    return name, base


def _m21_name(pitch) -> str:
    return f"{pitch.step}{(pitch.accidental.modifier if pitch.accidental else '').replace('-', '&')}" \
           f"{pitch.octave if pitch.octave is not None else 4}"


# ------------------------------------------------------------------ reading melodies

def melodies_from(source, *, part: str | int | None = None, durations: bool = False) -> list[Melody]:
    """The melodies of ``source``: a sequence of notes (names, MIDI numbers or (name, beats) pairs), a
    MIDI or MusicXML file, or a music21 corpus name; ``part`` picks a part by name or 1-based number."""
    if isinstance(source, Melody):
        return [source]
    if isinstance(source, str | os.PathLike):
        text = str(source)
        path = Path(text)
        if path.suffix.lower() in _MIDI_EXT:
            return _from_midi(path, part, durations)
        if path.exists():
            return _from_score_file(path, text, part, durations)
        return _from_music21(_parse_corpus(text), text, part, durations)
    return [_from_list(source, durations)]


def _from_list(notes, durations: bool) -> Melody:
    tokens, starts = [], {0}
    for k, n in enumerate(notes):
        beats = None
        if isinstance(n, tuple):
            n, beats = n
        if n is None or n == BOUNDARY:  # a rest: the next note starts a phrase
            starts.add(len(tokens))
            continue
        if isinstance(n, int):
            name = midi_to_name(n)
        else:
            try:
                parse_note_name(str(n))
            except ValueError:
                raise UsageError(f"note {k + 1} of the list, {n!r}, is not a note name (C4, F#3, B&2) or a MIDI "
                                 f"number") from None
            name = str(n)
        tokens.append(_token(name, float(beats) if durations and beats is not None else None))
    return Melody(tuple(tokens), frozenset(s for s in starts if s < len(tokens)), "note list")


def _check_size(path: Path) -> None:
    """Refuse a score file, or an ``.mxl`` archive's contents, larger than :data:`MAX_SCORE_BYTES` (a 1.5 MB
    zip bomb unpacked to 7.8 GB); zipfile reads no more than each member's declared size."""
    try:
        size = path.stat().st_size
        if size > MAX_SCORE_BYTES:
            raise UsageError(f"{path} is {size:,} bytes; a score may be at most {MAX_SCORE_BYTES:,}")
        if zipfile.is_zipfile(path):
            with zipfile.ZipFile(path) as z:
                unpacked = sum(i.file_size for i in z.infolist())
            if unpacked > MAX_SCORE_BYTES:
                raise UsageError(f"{path} unpacks to {unpacked:,} bytes; a compressed score may hold at most "
                                 f"{MAX_SCORE_BYTES:,}")
    except (OSError, zipfile.BadZipFile) as exc:
        raise UsageError(f"cannot read {path}: {exc}") from None


def _from_score_file(path: Path, name: str, part, durations: bool) -> list[Melody]:
    """The melodies of a MusicXML (or other music21) file, read once: they are kept in the per-user cache
    (:mod:`lsys_studio.cache`) under a hash of the file's bytes, the part asked for, ``durations``, music21's
    version and this reader's code, so the same file is not parsed again (a score takes music21 0.3-0.6 s)
    and a changed one always is, whatever its modification time."""
    _check_size(path)
    where = cache.folder("melodies")
    try:
        data = path.read_bytes() if where is not None else b""
    except OSError as exc:
        raise UsageError(f"cannot read {path}: {exc.strerror or exc}") from None
    entry = None
    if where is not None:
        entry = where / f"{cache.digest(data, repr(part), str(durations), *_reader_version())}.json"
        got = _cached_melodies(cache.read(entry), name)
        if got is not None:
            return got
    melodies = _from_music21(_parse_file(path), name, part, durations)
    if entry is not None and where is not None:
        rows = [{"tokens": list(m.tokens), "starts": sorted(m.phrase_starts),
                 "label": m.source[len(name):] if m.source.startswith(name) else None} for m in melodies]
        if all(r["label"] is not None for r in rows) and cache.write(entry, json.dumps(rows).encode()):
            cache.prune(where, "*.json")
    return melodies


def _cached_melodies(data: bytes | None, name: str) -> list[Melody] | None:
    """The melodies of a cache entry (labelled for ``name``), or None when there is none or it is not one."""
    if data is None:
        return None
    try:
        rows = json.loads(data)
        return [Melody(tuple(str(t) for t in r["tokens"]), frozenset(int(i) for i in r["starts"]),
                       name + str(r["label"])) for r in rows]
    except (ValueError, TypeError, KeyError):
        return None  # damaged: read the file again


def _reader_version() -> tuple[str, ...]:
    """What the melodies of a score file depend on besides its bytes: music21's version and the code of this
    module and of the note names it uses (read once a process)."""
    if not _READER:
        try:
            m21 = version("music21")
        except PackageNotFoundError:
            m21 = "?"
        here = Path(__file__).resolve()
        _READER.extend((m21, (here.parent / "theory.py").read_text(), here.read_text()))
    return tuple(_READER)


_READER: list[str] = []


def _parse_file(path: Path):
    import music21  # lazy: music21 takes about a second to import; only this needs it

    _check_size(path)
    try:
        # forceSource: music21's parse cache is keyed on the modification time, so a file replaced by one
        # with an older time (cp -p) would be read as its old content; learn from what it holds now
        return music21.converter.parse(str(path), forceSource=True, storePickle=False)
    except Exception as exc:  # music21 raises many kinds; say which file and why
        raise UsageError(f"cannot read {path} as music: {exc}") from None


def _parse_corpus(name: str):
    from music21 import corpus  # lazy: music21 takes about a second to import; only this needs it

    try:
        return corpus.parse(name)
    except Exception:
        raise UsageError(f"no such file, and music21's corpus has no piece '{name}' (try e.g. bach/bwv66.6)") from None


def _pick_part(score, name: str, part):
    parts = list(getattr(score, "parts", [])) or [score]
    if part is None:
        return parts[0]
    if isinstance(part, int) or str(part).isdigit():
        k = int(part)
        if not 1 <= k <= len(parts):
            raise UsageError(f"{name} has {len(parts)} part(s); --part {k} is not one of them")
        return parts[k - 1]
    for p in parts:
        if (p.partName or "").lower() == str(part).lower() or (p.id and str(p.id).lower() == str(part).lower()):
            return p
    names = ", ".join(p.partName or str(p.id) for p in parts)
    raise UsageError(f"{name} has no part '{part}' (parts: {names})")


def _from_music21(score, name: str, part, durations: bool) -> list[Melody]:
    from music21 import expressions  # lazy: music21 takes about a second to import; only this needs it

    chosen = _pick_part(score, name, part)
    tokens: list[str] = []
    starts = {0}
    unpitched = 0
    for el in chosen.recurse().notesAndRests:
        if el.isRest:
            starts.add(len(tokens))
            continue
        if not hasattr(el, "pitches") or not el.pitches:  # <unpitched> percussion has no pitch to learn
            unpitched += 1
            continue
        pitch = max(el.pitches, key=lambda p: p.ps) if el.isChord else el.pitch
        if el.tie is not None and el.tie.type in ("continue", "stop") and tokens:
            if durations:  # a tied note lengthens the one before
                prev, beats = _split(tokens[-1])
                tokens[-1] = _token(prev, beats + float(el.quarterLength))
            continue
        tokens.append(_token(_m21_name(pitch), float(el.quarterLength) if durations else None))
        if any(isinstance(e, expressions.Fermata) for e in el.expressions):
            starts.add(len(tokens))  # the note after a fermata begins a phrase
    if not tokens:
        drums = f" (only {unpitched} unpitched percussion notes)" if unpitched else ""
        raise UsageError(f"{name}: the chosen part has no pitched notes{drums}")
    label = f"{name} ({chosen.partName or 'part'})" if getattr(score, "parts", None) else name
    return [Melody(tuple(tokens), frozenset(s for s in starts if s < len(tokens)), label)]


def _check_midi_chunks(path: Path) -> int:
    """Walk a MIDI file's chunks before mido does: a chunk may not claim more bytes than the file holds (a
    14-byte file claiming 4 GB made mido ask for them), and the division may not be 0. Returns the division."""
    try:
        size = path.stat().st_size
        if size > MAX_SCORE_BYTES:
            raise UsageError(f"{path} is {size:,} bytes; a MIDI file may be at most {MAX_SCORE_BYTES:,}")
        data = path.read_bytes()
    except OSError as exc:
        raise UsageError(f"cannot read {path}: {exc.strerror or exc}") from None
    if data[:4] != b"MThd" or len(data) < 14:
        raise UsageError(f"cannot read {path} as a MIDI file: it does not start with a MIDI header")
    at = 0
    while at + 8 <= len(data):
        length = struct.unpack(">I", data[at + 4:at + 8])[0]
        if length > len(data) - at - 8:
            raise UsageError(f"cannot read {path} as a MIDI file: a chunk at byte {at} claims {length:,} bytes, "
                             f"more than the file holds")
        at += 8 + length
    division = struct.unpack(">H", data[12:14])[0]
    if division == 0 or (division & 0x8000 and not division & 0xFF):
        raise UsageError(f"cannot read {path} as a MIDI file: its time division is 0 ticks")
    return division


def _ticks_per_beat(mid, division: int) -> float:
    """Ticks per beat: the division, or for SMPTE time (top bit set: frames a second x ticks a frame) the
    ticks in one beat at the file's first tempo (120 bpm when it sets none)."""
    if not division & 0x8000:
        return float(division)
    fps = 256 - (division >> 8)  # the high byte is minus the frame rate, two's complement
    per_frame = division & 0xFF
    tempo = next((m.tempo for t in mid.tracks for m in t if m.type == "set_tempo"), 500_000)
    return max(1e-9, fps * per_frame * tempo / 1e6)


def _from_midi(path: Path, part, durations: bool) -> list[Melody]:
    division = _check_midi_chunks(path)
    try:
        mid = mido.MidiFile(str(path))
    except (OSError, ValueError, EOFError, KeyError, IndexError, struct.error) as exc:
        raise UsageError(f"cannot read {path} as a MIDI file: {exc}") from None

    def pitched(m) -> bool:
        return m.type == "note_on" and m.channel != _DRUMS

    tracks = [t for t in mid.tracks if any(pitched(m) for m in t)]
    if not tracks:
        if any(m.type == "note_on" for t in mid.tracks for m in t):
            raise UsageError(f"{path} holds only drum notes (MIDI channel 10): no melody to learn")
        raise UsageError(f"{path} holds no notes")
    if part is None:
        track = tracks[0]
    elif str(part).isdigit():
        if not 1 <= int(part) <= len(tracks):
            raise UsageError(f"{path} has {len(tracks)} track(s) with notes; --part {part} is not one of them")
        track = tracks[int(part) - 1]
    else:
        named = [t for t in tracks if t.name.lower() == str(part).lower()]
        if not named:
            raise UsageError(f"{path} has no track '{part}' (tracks: {', '.join(t.name or '?' for t in tracks)})")
        track = named[0]
    ppq = _ticks_per_beat(mid, division)
    now, onsets, on = 0, {}, {}
    spans = []
    for msg in track:
        now += msg.time
        if getattr(msg, "channel", None) == _DRUMS:
            continue
        if msg.type == "note_on" and msg.velocity > 0:
            on[msg.note] = now
        elif msg.type in ("note_off", "note_on") and msg.note in on:
            spans.append((on.pop(msg.note), now, msg.note))
    for start, end, note in spans:  # the top voice: the highest note at each onset
        if start not in onsets or note > onsets[start][1]:
            onsets[start] = (end, note)
    tokens, starts, last_end = [], {0}, None
    for start in sorted(onsets):
        end, note = onsets[start]
        if last_end is not None and start - last_end >= ppq:  # a silence of a beat or more: a new phrase
            starts.add(len(tokens))
        beats = round((end - start) / ppq * 48) / 48 if durations else None
        tokens.append(_token(midi_to_name(note), beats))
        last_end = end
    return [Melody(tuple(tokens), frozenset(s for s in starts if s < len(tokens)), str(path))]


# ------------------------------------------------------------------ the model

@dataclass(frozen=True)
class ChainReport:
    """Which states are transient, absorbing, recurrent (thesis 11.3.4: ergodic chains are preferred)."""

    states: int
    recurrent_classes: tuple[tuple[tuple[str, ...], ...], ...]
    transient: tuple[tuple[str, ...], ...]
    absorbing: tuple[tuple[str, ...], ...]

    @property
    def ergodic(self) -> bool:
        """Exactly one recurrent class (and any number of transient states)."""
        return len(self.recurrent_classes) == 1

    def lines(self) -> list[str]:
        def show(states):
            return ", ".join(" ".join(s) for s in states[:8]) + (" ..." if len(states) > 8 else "")

        out = [f"states: {self.states}; recurrent classes: {len(self.recurrent_classes)} "
               f"({', '.join(str(len(c)) for c in self.recurrent_classes)} states); transient: {len(self.transient)}; "
               f"absorbing: {len(self.absorbing)}"]
        if self.transient:
            out.append(f"transient (visited at most a few times, then never again): {show(self.transient)}")
        if self.absorbing:
            out.append(f"absorbing (the chain stays there for ever): {show(self.absorbing)}")
        out.append("ergodic: one recurrent class" if self.ergodic else
                   f"not ergodic: {len(self.recurrent_classes)} recurrent classes; where the chain ends up depends on "
                   f"where it starts")
        return out


@dataclass(frozen=True)
class MarkovModel:
    """Counts of what follows each context (the last ``order`` tokens, cut after a rest), phrase-start
    counts, the order-1 counts (for back-off), and the smoothing probability."""

    order: int
    counts: Mapping[tuple[str, ...], Mapping[str, float]]
    starts: Mapping[str, float]
    unigram: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    smooth: float = 0.0
    source: str = ""
    notes: int = 0
    phrases: int = 0

    @property
    def alphabet(self) -> tuple[str, ...]:
        """Every token the model can produce (the rest last)."""
        seen = set(self.starts)
        for row in self.counts.values():
            seen.update(row)
        seen.discard(BOUNDARY)
        return (*sorted(seen, key=_pitch_order), BOUNDARY) if any(
            BOUNDARY in row for row in self.counts.values()) or self.smooth else tuple(sorted(seen, key=_pitch_order))

    def _smoothed(self, row: Mapping[str, float]) -> dict[str, float]:
        total = sum(row.values())
        probs = {k: v / total for k, v in row.items()}
        if not self.smooth:
            return probs
        unseen = [a for a in self.alphabet if a not in row]
        spare = self.smooth * len(unseen)
        if spare >= 1:
            raise UsageError(f"smoothing {self.smooth:g} for {len(unseen)} unseen transitions leaves nothing for the "
                             f"ones seen; use a smaller --smooth (below {1 / len(unseen):.3g})")
        out = {k: v * (1 - spare) for k, v in probs.items()}
        out.update({a: self.smooth for a in unseen})
        return out

    def row(self, context: Sequence[str]) -> dict[str, float]:
        """P(next | context) as a dict (smoothed); the rest's row is the phrase-start distribution."""
        context = tuple(context)
        if context == (BOUNDARY,):
            return self._smoothed({k: v for k, v in self.starts.items()}) if self.smooth else \
                self._plain(self.starts)
        if context not in self.counts:
            raise KeyError(context)
        return self._smoothed(self.counts[context])

    @staticmethod
    def _plain(row):
        total = sum(row.values())
        return {k: v / total for k, v in row.items()}

    def contexts(self) -> list[tuple[str, ...]]:
        keys = [c for c in self.counts if c != (BOUNDARY,)]
        return sorted(keys, key=lambda c: [(_pitch_order(x)) for x in c])

    def matrix(self) -> dict[str, dict[str, float]]:
        """Order 1: the transition matrix as ``{current: {next: probability}}`` (Figure 11-1)."""
        if self.order != 1:
            raise ValueError("a transition matrix is drawn for order-1 models")
        return {c[0]: self.row(c) for c in self.contexts()}

    # ---- the chain's structure
    def _next_context(self, ctx: tuple[str, ...], token: str) -> tuple[str, ...]:
        if token == BOUNDARY:
            return (BOUNDARY,)
        ctx = (*ctx, token)[-self.order:]
        if BOUNDARY in ctx:
            ctx = ctx[len(ctx) - 1 - ctx[::-1].index(BOUNDARY):]
        return ctx

    def _successors(self, ctx):
        row = self.row(ctx)
        nexts = set()
        for tok, p in row.items():
            if p <= 0:
                continue
            nxt = self._next_context(ctx, tok)
            if nxt not in self.counts and nxt != (BOUNDARY,):
                nxt = (tok,) if (tok,) in self.counts else nxt  # backs off to order 1
            nexts.add(nxt)
        return nexts

    def report(self) -> ChainReport:
        """Transient, absorbing and recurrent states of the chain the program walks."""
        start = (BOUNDARY,) if self.starts else self.contexts()[0]
        graph: dict[tuple, set] = {}
        todo = [start, *self.contexts()]
        while todo:
            s = todo.pop()
            if s in graph or (s not in self.counts and s != (BOUNDARY,)):
                continue
            graph[s] = self._successors(s)
            todo.extend(graph[s])
        comps = _sccs(graph)
        where = {s: i for i, c in enumerate(comps) for s in c}
        closed = [c for i, c in enumerate(comps) if all(where.get(t) == i for s in c for t in graph[s] if t in graph)]
        recurrent = {s for c in closed for s in c}
        absorbing = tuple(sorted((s for s in graph if graph[s] == {s}), key=str))
        transient = tuple(sorted((s for s in graph if s not in recurrent), key=str))
        return ChainReport(len(graph), tuple(tuple(sorted(c, key=str)) for c in closed), transient, absorbing)

    # ---- the program
    def to_lsys(self, *, seed: int = 1, steps: int | None = None, title: str = "") -> str:
        """A readable stochastic program (see the module docstring); ``lsys-studio render`` plays it."""
        durations = any("_" in t for t in self.alphabet)
        order = self.order
        head = ["// Thesis 11.3.4 and 11.5.3: a Markov model of melody written as a stochastic L-system.",
                f"// {title or 'Markov model'}: order {order}, learned from {self.source or 'a melody'}",
                f"// {self.notes} notes in {self.phrases} phrase(s); {len(self.alphabet)} symbols; "
                + (f"smoothing {self.smooth:g} for unseen transitions" if self.smooth else "no smoothing"),
                "// Each derivation step is one note; '|' separates what was played before from the current note."]
        head += [f"// {line}" for line in self.report().lines()]
        out = [*head, f"seed {seed};", f"set steps = {steps if steps is not None else max(16, 4 * self.notes)};"]
        if durations:
            names = [t for t in self.alphabet if t != BOUNDARY]
            out += [f"equiv {name} {' '.join(ts)};" for name, ts in _group_by_note(names)]
        out.append("axiom: ,;")
        out.append("// the rest begins a phrase: how often each note starts one")
        out += self._rule_lines((BOUNDARY,), durations)
        if durations:
            out.append("dur(x) ->;")
        out.append(f"// what follows each {'note' if order == 1 else f'run of up to {order} notes'}")
        for ctx in self.contexts():
            out += self._rule_lines(ctx, durations)
        if self.smooth and order > 1:
            out.append("// contexts never seen (reached through smoothing) back off to order 1")
            for tok in sorted(self.unigram, key=_pitch_order):
                out += self._rule_lines((tok,), durations, self.unigram[tok])
        return "\n".join(out) + "\n"

    def _rule_lines(self, ctx, durations: bool, row=None) -> list[str]:
        probs = self._smoothed(row) if row is not None else self.row(ctx)
        raw = row if row is not None else (self.starts if ctx == (BOUNDARY,) else self.counts[ctx])
        exact = not self.smooth and all(float(v).is_integer() for v in raw.values())
        total = sum(raw.values())
        pred = ctx[-1] if len(ctx) == 1 else f"{' '.join(ctx[:-1])} | {ctx[-1]}"
        lines = []
        for tok in sorted(probs, key=_pitch_order):
            p = probs[tok]
            if p <= 0:
                continue
            w = str(Fraction(int(raw[tok]), int(total))) if exact else repr(p)
            succ = tok if tok == BOUNDARY or not durations else f"dur({_split(tok)[1]:g}) {tok}"
            lines.append(f"{pred} -> {succ} : {w};")
        return lines


def _group_by_note(tokens):
    groups: dict[str, list[str]] = defaultdict(list)
    for t in tokens:
        groups[_split(t)[0]].append(t)
    return sorted(groups.items(), key=lambda kv: _pitch_order(kv[0]))


def _pitch_order(token: str):
    if token == BOUNDARY:
        return (1, 0, token)
    name, beats = _split(token)
    try:
        n = parse_note_name(name)
        p = n.pitch(n.register if n.register is not None else 4)
    except ValueError:
        p = 0
    return (0, p, beats or 0.0, token)


def _sccs(graph: dict) -> list[list]:
    """Strongly connected components (iterative Tarjan)."""
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(graph[root]))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in graph:
                    continue
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(graph[w])))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    out.append(comp)
    return out


# ------------------------------------------------------------------ learning

def learn(sources: Iterable | Melody, order: int = 1, *, smooth: float = 0.0, part: str | int | None = None,
          durations: bool = False) -> MarkovModel:
    """Learn an order-``order`` model from melodies, note lists, files or corpus names (see module docstring)."""
    if not isinstance(order, int) or order < 1:
        raise UsageError(f"the order of a Markov model is a whole number >= 1, not {order!r}")
    if not 0 <= smooth < 1:
        raise UsageError(f"smoothing is a probability in [0, 1), not {smooth:g}")
    if isinstance(sources, Melody | str | os.PathLike):
        sources = [sources]
    sources = list(sources)
    if sources and all(isinstance(s, str | int | tuple) and not _is_source(s) for s in sources):
        sources = [sources]  # one list of notes
    melodies: list[Melody] = []
    for s in sources:
        melodies.extend(melodies_from(s, part=part, durations=durations))
    counts: dict[tuple[str, ...], Counter] = defaultdict(Counter)
    unigram: dict[str, Counter] = defaultdict(Counter)
    starts: Counter = Counter()
    notes = phrases = 0
    for mel in melodies:
        toks = mel.tokens
        if not toks:
            continue
        seq = [BOUNDARY, *toks, BOUNDARY]
        for i in range(2, len(seq)):  # predict seq[i] from up to `order` tokens before it (cut after a rest)
            ctx = tuple(seq[max(0, i - order):i])
            if BOUNDARY in ctx:
                ctx = ctx[len(ctx) - 1 - ctx[::-1].index(BOUNDARY):]
            counts[ctx][seq[i]] += 1
        for i in range(len(toks)):
            unigram[toks[i]][toks[i + 1] if i + 1 < len(toks) else BOUNDARY] += 1
        for p in sorted(mel.phrase_starts):
            starts[toks[p]] += 1
            phrases += 1
            if p == 0:
                continue
            for j in range(1, order):  # a phrase begun mid-melody also teaches what follows a rest
                if p + j > len(toks):
                    break
                counts[(BOUNDARY, *toks[p:p + j])][toks[p + j] if p + j < len(toks) else BOUNDARY] += 1
        notes += len(toks)
    if not notes:
        raise UsageError("no notes to learn from")
    label = ", ".join(dict.fromkeys(m.source for m in melodies if m.source)) or "notes"
    return MarkovModel(order, {k: dict(v) for k, v in counts.items()}, dict(starts),
                       {k: dict(v) for k, v in unigram.items()}, smooth, label, notes, phrases)


def _is_source(s) -> bool:
    if isinstance(s, str):
        try:
            parse_note_name(s)
            return False
        except ValueError:
            return s != BOUNDARY
    return False


def from_matrix(matrix: Mapping[str, Mapping[str, float]], *, start: Mapping[str, float] | None = None,
                source: str = "a transition matrix") -> MarkovModel:
    """An order-1 model from ``{current: {next: probability}}`` (empty rows are left out: the state never
    occurs). ``start``: how often each note starts (default: every state alike)."""
    counts = {(cur,): {n: float(p) for n, p in row.items() if p} for cur, row in matrix.items()
              if any(p for p in row.values())}
    for (cur,), row in counts.items():
        if not math.isclose(sum(row.values()), 1.0, abs_tol=1e-9):
            raise UsageError(f"row {cur} of the matrix sums to {sum(row.values()):g}, not 1 (eq. 11.1)")
    starts = dict(start) if start is not None else {c[0]: 1.0 for c in counts}
    return MarkovModel(1, counts, starts, {}, 0.0, source, 0, 0)
