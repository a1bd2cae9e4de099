"""MusicXML export: the notation passes' score built as music21 measures and written without
``makeNotation`` (the passes already did it, and music21's own pass is slow and rejects odd durations).

One part per player with the music21 instrument of its GM program, key and time signatures, tempo marks
and markers on the first part, the title in the metadata. Drums on channel 10 are an unpitched percussion
part with one instrument per GM drum it plays (:func:`_drum_kit`: music21 writes one instrument a part, so
the kit is written into the exported tree), as MuseScore's own drum-set export holds it.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from fractions import Fraction
from typing import TYPE_CHECKING, Any, Literal, cast

from lsys_studio.errors import LSysError
from lsys_studio.export.atomic import atomic_path
from lsys_studio.export.notation import (
    DEFAULT_GRID,
    Dynamic,
    Element,
    Grid,
    NotatedPart,
    NotatedScore,
    Placed,
    notate,
)
from lsys_studio.lang.program import UNTITLED
from lsys_studio.music import gm
from lsys_studio.music.events import KeySignature, Marker, Performance, Tempo

if TYPE_CHECKING:  # music21 is imported lazily (about a second); its types are only named here
    from music21 import expressions, note, pitch, stream
    from music21.clef import Clef

__all__ = ["write_musicxml", "to_music21", "score_to_music21"]

_SHARP_SPELLING = ("C", "C#", "D", "D#", "E", "F", "F#", "G", "G#", "A", "A#", "B")
_FLAT_SPELLING = ("C", "D-", "D", "E-", "E", "F", "G-", "G", "A-", "A", "B-", "B")


def _pitch(pitch_module: Any, midi: int, flats: bool) -> pitch.Pitch:
    """The music21 pitch of MIDI note ``midi`` spelt with sharps or flats. The octave is set apart from
    the name: in a name, ``C-1`` would be read as C-flat in octave 1 (MIDI 0-11 are in octave -1)."""
    spelt: pitch.Pitch = pitch_module.Pitch((_FLAT_SPELLING if flats else _SHARP_SPELLING)[midi % 12],
                                            octave=midi // 12 - 1)
    return spelt


def _tempo_number(bpm: float) -> float | int:
    return int(round(bpm)) if abs(bpm - round(bpm)) < 1e-6 else round(bpm, 2)


class _Builder:
    """Turns notated elements into music21 objects (imports music21 once, caches nothing mutable)."""

    def __init__(self) -> None:
        # lazy: music21 takes about a second to import; only MusicXML and notation need it
        from music21 import (
            articulations,
            chord,
            clef,
            duration,
            dynamics,
            expressions,
            key,
            meter,
            note,
            percussion,
            pitch,
            spanner,
            stream,
            tempo,
            tie,
        )
        self.chord, self.clef, self.duration, self.expressions = chord, clef, duration, expressions
        self.dynamics, self.spanner = dynamics, spanner
        self.marks = {"staccato": articulations.Staccato, "tenuto": articulations.Tenuto,
                      "accent": articulations.Accent}
        self.percussion, self.pitch = percussion, pitch
        self.key, self.meter, self.note, self.stream, self.tempo, self.tie = key, meter, note, stream, tempo, tie
        #: part id -> the GM drum key of each unpitched note, in the order the notes are written
        self.drum_keys: dict[str, list[int]] = {}
        self._keys: list[int] = []  # the drum keys of the part being built

    def element(self, el: Element, flats: bool, drums: bool = False) -> note.GeneralNote:
        d = self.duration.Duration(type=el.type, dots=el.dots)
        if el.tuplet:
            t = self.duration.Tuplet(3, 2, "eighth")
            if el.bracket:
                t.type = cast(Literal["start", "stop", "startStop"], el.bracket)
            d.appendTuplet(t)
        if not el.pitches:
            rest = self.note.Rest(duration=d)
            if el.hidden:
                rest.style.hideObjectOnPrint = True
            return rest
        obj: note.NotRest
        if drums:
            obj = self.drum_hits(el.pitches, d)
        elif len(el.pitches) == 1:
            obj = self.note.Note(_pitch(self.pitch, el.pitches[0], flats), duration=d)
        else:
            obj = self.chord.Chord([_pitch(self.pitch, p, flats) for p in el.pitches], duration=d)
        if el.tie:
            obj.tie = self.tie.Tie(el.tie)
        for a in el.articulations:
            if a in self.marks:
                obj.articulations.append(self.marks[a]())
        for b in el.beams:
            kind, _, direction = b.partition("-")
            obj.beams.append(kind, direction or None)
        return obj

    def drum_hits(self, keys: tuple[int, ...], d: Any) -> note.NotRest:
        """Unpitched notes at their drum-set staff positions (a chord for several, in the order the notation
        pass gave: :func:`notation.order_drum_chords`); drums drawn alike at one position are one note (the
        first key's). Each note's key is kept in :attr:`drum_keys`."""
        hits: dict[tuple[str, str], int] = {}
        for k in keys:
            hits.setdefault(gm.drum_display(k), k)
        notes = []
        for (position, head), k in hits.items():
            u = self.note.Unpitched(displayName=position)
            if head != "normal":
                u.notehead = head
            notes.append(u)
            self._keys.append(k)
        if len(notes) == 1:
            notes[0].duration = d
            return notes[0]
        return self.percussion.PercussionChord(notes, duration=d)

    def clef_for(self, part: NotatedPart) -> Clef:
        """The music21 clef of the one the notation pass chose (:func:`notation.clef_for`)."""
        return {"percussion": self.clef.PercussionClef, "bass": self.clef.BassClef, "alto": self.clef.AltoClef,
                "treble8vb": self.clef.Treble8vbClef}.get(part.clef, self.clef.TrebleClef)()

    def part(self, score: NotatedScore, part: NotatedPart, index: int, conductor: bool) -> stream.Part:
        info = part.info
        p = (self.stream.PartStaff if part.staff else self.stream.Part)(id=f"P{index + 1}")
        name = info.name or f"Player {index + 1}"
        p.partName = name
        inst = (gm.drum_instrument(info.channel, name) if part.is_drums
                else gm.music21_instrument(info.program, info.channel, name))
        inst.partId, inst.instrumentId = p.id, f"{p.id}-I1"  # stable ids: the same score, the same file
        p.insert(0, inst)
        self._keys = self.drum_keys.setdefault(str(p.id), []) if part.is_drums else []
        keys = {k.measure: k.event for k in part.keys if isinstance(k.event, KeySignature)}
        flats = False
        tempos = _by_measure(score.tempos) if conductor else {}
        markers = _by_measure(score.markers) if conductor else {}
        dyns = _by_measure(part.dynamics)
        at: dict[tuple[int, Fraction], object] = {}  # the first note written at (measure, offset)
        slur_start = None
        spanners = []

        def written(el: Element, i: int, voice: int = 1) -> note.GeneralNote:
            nonlocal slur_start
            obj = self.element(el, flats, part.is_drums)
            if el.pitches and voice == 1:  # hairpins and slurs hang on voice 1: starts written before stops
                at.setdefault((i, el.offset), obj)
                if "slur-start" in el.articulations:
                    slur_start = obj
                if "slur-stop" in el.articulations and slur_start is not None and slur_start is not obj:
                    spanners.append(self.spanner.Slur(slur_start, obj))
                    slur_start = None
            return obj

        for i, nm in enumerate(part.measures):
            span = nm.span
            m = self.stream.Measure(number=span.number)
            if span.pickup:  # an upbeat: music21 and notation programs read the padding and implicit="yes"
                m.paddingLeft = Fraction(span.numerator * 4, span.denominator) - Fraction(span.length, score.grid.unit)
                m.showNumber = self.stream.enums.ShowNumber.NEVER  # written as implicit="yes": not counted
            if i == 0:
                m.insert(0, self.clef_for(part))
            if i in keys or i == 0:
                ks = keys.get(i)
                sharps, mode = (ks.sharps, ks.mode) if ks else (0, "major")
                flats = sharps < 0
                m.insert(0, self.key.KeySignature(sharps).asKey(mode))
            if span.new_time:
                m.insert(0, self.meter.TimeSignature(f"{span.numerator}/{span.denominator}"))
            for offset, ev in tempos.get(i, ()):
                assert isinstance(ev, Tempo)
                if ev.ramp in ("accel", "rit"):  # a gradual change starts: its text, the new tempo at its end
                    text = self.expressions.TextExpression(f"{ev.ramp}.")
                    text.placement = "above"  # type: ignore[assignment]  # music21 types it as None
                    m.insert(offset, text)
                    continue
                mark = self.tempo.MetronomeMark(number=_tempo_number(ev.bpm), referent=1.0)
                mark.placement = "above"  # type: ignore[assignment]  # music21 types it as None
                m.insert(offset, mark)
            for offset, ev in dyns.get(i, ()):
                assert isinstance(ev, Dynamic)
                m.insert(offset, self.dynamics.Dynamic(ev.mark))
            for offset, ev in markers.get(i, ()):
                assert isinstance(ev, Marker)
                m.insert(offset, self.marker(ev))
            if len(nm.voices) == 1 and nm.voices[0][0] == 1:
                for el in nm.voices[0][1]:
                    m.coreInsert(el.offset, written(el, i))
            else:
                for number, els in nm.voices:
                    v = self.stream.Voice(id=str(number))
                    for el in els:
                        v.coreInsert(el.offset, written(el, i, number))
                    v.coreElementsChanged()
                    m.coreInsert(0, v)
            m.coreElementsChanged()  # one bookkeeping pass per bar, not one per note
            p.coreInsert(Fraction(span.start, score.grid.unit), m)
        p.coreElementsChanged()
        for w in part.wedges:
            first, last = at.get(w.start), at.get(w.end)
            if first is not None and last is not None and first is not last:
                kind = self.dynamics.Crescendo if w.kind == "crescendo" else self.dynamics.Diminuendo
                spanners.append(kind(first, last))
        for sp in spanners:
            p.insert(0, sp)
        return p

    def marker(self, ev: Marker) -> expressions.Expression:
        if ev.kind == "section":
            return self.expressions.RehearsalMark(ev.text)
        return self.expressions.TextExpression(ev.text)


def _by_measure(placed: Iterable[Placed]) -> dict[int, list[tuple[Fraction, Tempo | Marker | KeySignature]]]:
    out: dict[int, list[tuple[Fraction, Tempo | Marker | KeySignature]]] = {}
    for p in placed:
        out.setdefault(p.measure, []).append((p.offset, p.event))
    return out


def score_to_music21(score: NotatedScore, builder: _Builder | None = None) -> stream.Score:
    """A music21 ``Score`` of an already notated score (measures, voices, ties and tuplets as given)."""
    from music21 import metadata, stream  # lazy: music21 takes about a second to import; only this needs it

    b = builder or _Builder()
    s = stream.Score()
    md = metadata.Metadata()
    md.title = score.title or UNTITLED
    md.movementName = score.title or UNTITLED
    if score.composer:
        md.composer = score.composer
    else:  # any contributor keeps music21 from naming itself the composer
        md.addContributor(metadata.Contributor(role="software", name="LSys Studio"))
    s.insert(0, md)
    from music21 import layout

    upper = None
    for i, part in enumerate(score.parts):
        p = b.part(score, part, i, conductor=(i == 0))
        s.insert(0, p)
        if part.staff == 1:
            upper = p
        elif part.staff == 2 and upper is not None:  # one piano part on two staves, braced
            s.insert(0, layout.StaffGroup([upper, p], name=upper.partName, symbol="brace", barTogether=True))
            upper = None
    return s


def _drum_kit(root: ET.Element, part_id: str, keys: list[int]) -> None:
    """Give the exported percussion part ``part_id`` one instrument per GM drum key it plays: a
    ``<score-instrument>`` named after the drum, a ``<midi-instrument>`` on channel 10 with its
    ``<midi-unpitched>`` key (1-based), and an ``<instrument id>`` on each note (``keys``: one per unpitched
    note, in document order). MuseScore builds its drum set from these (one drum per key, each id once)."""
    score_part = root.find(f"part-list/score-part[@id='{part_id}']")
    part = root.find(f"part[@id='{part_id}']")
    if score_part is None or part is None:
        raise AssertionError(f"MusicXML export: percussion part {part_id} not in the exported tree")
    if not keys:  # a silent drum part keeps music21's one percussion instrument
        return
    channel = "10"
    for old in score_part.findall("midi-instrument"):
        channel = old.findtext("midi-channel") or channel
    for tag in ("score-instrument", "midi-device", "midi-instrument"):
        for old in score_part.findall(tag):
            score_part.remove(old)
    kit = sorted(set(keys))

    def ident(key: int) -> str:
        return f"{part_id}-I{key + 1}"

    for key in kit:
        si = ET.SubElement(score_part, "score-instrument", id=ident(key))
        ET.SubElement(si, "instrument-name").text = gm.drum_name(key)
    for key in kit:
        mi = ET.SubElement(score_part, "midi-instrument", id=ident(key))
        ET.SubElement(mi, "midi-channel").text = channel
        ET.SubElement(mi, "midi-program").text = "1"
        ET.SubElement(mi, "midi-unpitched").text = str(key + 1)
    notes = [n for n in part.iter("note") if n.find("unpitched") is not None]
    if len(notes) != len(keys):
        raise AssertionError(f"MusicXML export: {len(notes)} unpitched notes written, {len(keys)} drums notated")
    for n, key in zip(notes, keys, strict=True):
        u = n.find("unpitched")
        assert u is not None
        written = f"{u.findtext('display-step')}{u.findtext('display-octave')}"
        if written != gm.drum_display(key)[0]:
            raise AssertionError(f"MusicXML export: drum {key} written at {written}, not {gm.drum_display(key)[0]}")
        _set_instrument(n, ident(key))


def _set_instrument(note_el: ET.Element, ident: str) -> None:
    """The note's one ``<instrument id>``, where MusicXML puts it (after the duration and ties)."""
    for old in note_el.findall("instrument"):
        note_el.remove(old)
    children = list(note_el)
    at = max(i for i, c in enumerate(children) if c.tag in ("pitch", "unpitched", "rest", "duration", "tie")) + 1
    note_el.insert(at, ET.Element("instrument", id=ident))


_INDEXED: list[type] = []  # the SpannerBundle subclass below, made once music21 is imported


def _indexed_spanners(score: stream.Score) -> Any:
    """The score's spanners (slurs, hairpins, staff groups) as a music21 ``SpannerBundle`` that finds the
    spanners of a note in one look-up: music21's own scans every spanner for every note it writes (109 000
    membership tests for a two-minute four-part piece with 48 hairpins and slurs, growing with the square
    of the length). Same answers in the same order; the index is dropped whenever music21 changes the bundle
    (it clears the bundle's cache then)."""
    if not _INDEXED:
        from music21 import spanner  # lazy: music21 takes about a second to import; only this needs it

        class IndexedSpanners(spanner.SpannerBundle):
            def getBySpannedElement(self, spannedElement: Any) -> Any:
                index = self._cache.get("lsys-studio-index")
                if index is None:
                    index = {}
                    for sp in self._storage:  # in storage order, each spanner once per element: as music21
                        for e in sp.getSpannedElements():
                            found = index.setdefault(id(e), [])
                            if not found or found[-1] is not sp:
                                found.append(sp)
                    self._cache["lsys-studio-index"] = index
                key = f"lsys-studio-{id(spannedElement)}"
                got = self._cache.get(key)
                if got is None:
                    got = self._cache[key] = self.__class__(index.get(id(spannedElement), []))
                return got

        _INDEXED.append(IndexedSpanners)
    return _INDEXED[0](list(score.spannerBundle))


def to_music21(performance: Performance, grid: Grid = DEFAULT_GRID) -> stream.Score:
    """The notation passes plus :func:`score_to_music21`."""
    return score_to_music21(notate(performance, grid))


def write_musicxml(performance: Performance, path: str | os.PathLike, grid: Grid = DEFAULT_GRID) -> str:
    """Write ``performance`` as uncompressed MusicXML at ``path`` (replaced only once fully written).
    A score music21 cannot build or write is an :class:`LSysError` naming the file, not a traceback."""
    from music21.exceptions21 import Music21Exception
    from music21.musicxml.m21ToXml import ScoreExporter

    try:
        notated = notate(performance, grid)
        builder = _Builder()
        score = score_to_music21(notated, builder)
        exporter = ScoreExporter(score, makeNotation=False)
        exporter.spannerBundle = _indexed_spanners(score)
        root = exporter.parse()
        for part_id, keys in builder.drum_keys.items():
            _drum_kit(root, part_id, keys)
        data = exporter.asBytes()
        with atomic_path(path) as tmp, open(tmp, "wb") as out:
            out.write(data)
    except Music21Exception as exc:
        raise LSysError(f"cannot write MusicXML {os.fspath(path)}: music21: {exc}") from None
    return os.fspath(path)
