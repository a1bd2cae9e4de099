"""Issue 15, drums: channel 10 is an unpitched percussion part with one instrument per GM drum it plays
(``<score-instrument>`` named after the drum, ``<midi-instrument>`` with its ``<midi-unpitched>`` key, an
``<instrument id>`` on every note), read back with music21 and understood by MuseScore 3."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from music21 import converter, instrument, note
from support.render import instrument_clashes

from lsys_studio.export.musicxml import write_musicxml
from lsys_studio.music import gm
from lsys_studio.music.events import Note, Performance, PlayerInfo

# a bar of groove: kick and closed hi-hat, hi-hat, snare and hi-hat, open hi-hat; then ride, cabasa, crash
HITS = [(0, 36), (0, 42), (1, 42), (2, 38), (2, 42), (3, 46), (4, 51), (5, 69), (6, 49), (6, 36)]


def _groove(tmp_path):
    notes = [Note(float(t), 1.0, k, player="kit", channel=10) for t, k in HITS]
    notes.append(Note(0.0, 4.0, 48, player="bass", channel=2))
    perf = Performance(tuple(notes), players=(PlayerInfo("bass", 2, 33), PlayerInfo("kit", 10, 0)))
    path = tmp_path / "groove.musicxml"
    write_musicxml(perf, path)
    return path


def _drums_by_note(path) -> list[tuple[str, str]]:
    """(staff position, drum name) of every unpitched note, in document order, through its instrument id."""
    root = ET.parse(path).getroot()
    names = {si.get("id"): si.findtext("instrument-name") for si in root.iter("score-instrument")}
    out = []
    for n in root.iter("note"):
        u = n.find("unpitched")
        if u is not None:
            out.append((u.findtext("display-step") + u.findtext("display-octave"), names[n.find("instrument").get("id")]))
    return out


def test_the_kit_has_one_instrument_per_drum_with_its_gm_name_and_key(tmp_path):
    root = ET.parse(_groove(tmp_path)).getroot()
    kit = next(sp for sp in root.iter("score-part") if sp.findtext("part-name") == "kit")
    keys = sorted({k for _t, k in HITS})
    assert [si.findtext("instrument-name") for si in kit.findall("score-instrument")] == \
        [gm.drum_name(k) for k in keys] == ["Bass Drum 1", "Acoustic Snare", "Closed Hi-Hat", "Open Hi-Hat",
                                           "Crash Cymbal 1", "Ride Cymbal 1", "Cabasa"]
    midi = kit.findall("midi-instrument")
    assert [int(m.findtext("midi-unpitched")) for m in midi] == [k + 1 for k in keys]  # 1-based in MusicXML
    assert {m.findtext("midi-channel") for m in midi} == {"10"}
    assert [si.get("id") for si in kit.findall("score-instrument")] == [m.get("id") for m in midi]
    assert len({si.get("id") for si in root.iter("score-instrument")}) == len(list(root.iter("score-instrument")))
    bass = next(sp for sp in root.iter("score-part") if sp.findtext("part-name") == "bass")
    assert bass.find("midi-instrument/midi-unpitched") is None  # pitched parts are untouched


def test_every_drum_note_names_its_drum_in_time_order(tmp_path):
    expected = []
    for t in sorted({t for t, _k in HITS}):
        expected += [(gm.drum_display(k)[0], gm.drum_name(k)) for k in sorted(k for s, k in HITS if s == t)]
    assert _drums_by_note(_groove(tmp_path)) == expected


def test_music21_reads_the_kit_back(tmp_path):
    score = converter.parse(str(_groove(tmp_path)), format="musicxml", forceSource=True)
    kit = next(p for p in score.parts if p.partName == "kit")
    first = kit.getInstrument()
    assert isinstance(first, instrument.UnpitchedPercussion)  # music21 reads a part's first instrument only
    assert (first.instrumentName, first.percMapPitch) == ("Bass Drum 1", 36)
    hits = list(kit.recurse().getElementsByClass(note.Unpitched)) + [
        u for c in kit.recurse().getElementsByClass("PercussionChord") for u in c.notes]
    assert sorted(u.displayName for u in hits) == sorted(gm.drum_display(k)[0] for _t, k in HITS)


def test_musescore_builds_its_drum_set_from_the_kit(tmp_path, musescore):
    path = _groove(tmp_path)
    musescore(path)  # the PDF: no line but the replayed drum-instrument notes
    musescore(path, "_ms.musicxml")  # MuseScore's own MusicXML of what it understood
    back = tmp_path / "groove_ms.musicxml"
    assert _drums_by_note(back) == _drums_by_note(path)  # every note kept its drum, by name
    ms = ET.parse(back).getroot()
    unpitched = {int(m.findtext("midi-unpitched")) for m in ms.iter("midi-instrument") if m.find("midi-unpitched") is not None}
    assert {k + 1 for _t, k in HITS} <= unpitched


def test_musescores_own_drum_file_prints_the_same_instrument_notes(tmp_path, musescore):
    """The one MuseScore line the fixture lets through is MuseScore 3's own: its first import pass keeps one
    instrument per moment, so its own drum-set export of two drums struck together prints it on import."""
    path = _groove(tmp_path)
    musescore(path, "_ms.musicxml")
    own = tmp_path / "groove_ms.musicxml"
    clashes = [c for part in ET.parse(own).getroot().findall("part") for c in instrument_clashes(part)]
    assert clashes  # kick and hi-hat together, then a snare: MuseScore files two drums at one moment
    musescore(own)  # and the fixture checks MuseScore prints exactly those
