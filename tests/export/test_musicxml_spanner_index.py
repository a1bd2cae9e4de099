"""The MusicXML exporter finds each note's spanners through one index (issue 12: music21 scans every spanner
for every note written, 109 000 membership tests for a two-minute four-part piece): the same spanners in the
same order as music21's own look-up, for every element of a score with slurs, hairpins and a grand staff, and
the same file as music21's own bundle writes."""

from __future__ import annotations

from music21.musicxml.m21ToXml import ScoreExporter

from lsys_studio import load
from lsys_studio.export import musicxml
from lsys_studio.export.notation import notate
from lsys_studio.interpret import development_for, perform
from lsys_studio.music.events import Note, Performance, PlayerInfo

PIECE = """set steps = 0;
axiom: velN(0.3) C D E F velN(0.4) G velN(0.55) A velN(0.7) B velN(0.9) C5
  slur(4) D E F G velN(0.9) A velN(0.7) G velN(0.55) F velN(0.4) E velN(0.3) D slur(3) C B4 A;
"""
#: a wide piano part: a braced grand staff (a StaffGroup spanner over two parts), with a slur
PIANO = Performance(tuple(Note(float(i), 1.0, p, player="piano", articulation=a) for i, (p, a) in enumerate(
    [(36, ""), (43, "slur-start"), (48, ""), (55, "slur-stop"), (60, ""), (64, "slur-start"), (72, "slur-stop"),
     (84, "")])), players=(PlayerInfo("piano", 1, 0),))


def _score(piece):
    performance = piece if isinstance(piece, Performance) else perform(development_for(load(piece)))
    return musicxml.score_to_music21(notate(performance))


def test_every_element_gets_music21_s_own_answer():
    for text in (PIECE, PIANO):
        score = _score(text)
        own = score.spannerBundle
        indexed = musicxml._indexed_spanners(score)
        assert len(own) >= 2
        for el in [score, *score.recurse()]:
            assert list(indexed.getBySpannedElement(el)) == list(own.getBySpannedElement(el))
        assert any(len(indexed.getBySpannedElement(el)) for el in score.recurse().notes)


def test_a_changed_bundle_is_indexed_again():
    score = _score(PIECE)
    indexed = musicxml._indexed_spanners(score)
    first = next(n for n in score.recurse().notes if indexed.getBySpannedElement(n))
    sp = indexed.getBySpannedElement(first)[0]
    indexed.remove(sp)  # music21 clears the bundle's cache: the index goes with it
    assert sp not in list(indexed.getBySpannedElement(first))


def test_the_file_is_the_one_music21_s_own_bundle_writes():
    score = _score(PIECE)
    own = ScoreExporter(score, makeNotation=False)
    own.parse()
    ours = ScoreExporter(_score(PIECE), makeNotation=False)
    ours.spannerBundle = musicxml._indexed_spanners(ours.stream)
    ours.parse()
    assert ours.asBytes() == own.asBytes()
