"""Notation passes: every written duration is expressible, bars are full, ties join split notes,
triplets fill one beat, overlapping notes get voices, simultaneous equal notes become chords."""

from __future__ import annotations

from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from music21 import duration

from lsys_studio.export.notation import Grid, layout_measures, notate
from lsys_studio.music.events import KeySignature, Marker, Note, Performance, Tempo, TimeSignature


def elements(part, unit=48):
    """(absolute start beats, voice, element) of a notated part (grid ``unit``), in order per voice."""
    out = []
    for m in part.measures:
        start = Fraction(m.span.start, unit)
        for v, els in m.voices:
            out.extend((start + e.offset, v, e) for e in els)
    return out


def written_length(el) -> Fraction:
    d = duration.Duration(type=el.type, dots=el.dots)
    if el.tuplet:
        d.appendTuplet(duration.Tuplet(3, 2, "eighth"))
    assert d.type not in ("complex", "inexpressible", "zero")
    return Fraction(d.quarterLength)


def check_invariants(score):
    """Properties every notated score must have."""
    for part in score.parts:
        for m in part.measures:
            length = Fraction(m.span.length, score.grid.unit)
            assert m.voices and m.voices[0][0] == 1, "voice 1 is present in every bar"
            for _v, els in m.voices:
                pos = Fraction(0)
                for el in els:
                    assert el.offset == pos, "elements of a voice are contiguous"
                    assert written_length(el) == el.duration
                    pos += el.duration
                assert pos == length, "every voice fills its bar"
                groups: dict[Fraction, Fraction] = {}
                for el in els:
                    if el.tuplet:
                        groups[el.offset // 1] = groups.get(el.offset // 1, Fraction(0)) + el.duration
                assert all(total == 1 for total in groups.values()), "a triplet group fills one beat"
        by_voice: dict[int, list] = {}
        for start, v, el in elements(part, score.grid.unit):
            by_voice.setdefault(v, []).append((start, el))
        for items in by_voice.values():
            for (s0, a), (s1, b) in zip(items, items[1:], strict=False):
                if a.tie in ("start", "continue"):
                    assert b.tie in ("continue", "stop") and b.pitches == a.pitches and s1 == s0 + a.duration


def perf(*events, title="t"):
    return Performance(tuple(events), title=title)


def test_quarter_notes_in_four_four_are_written_plainly():
    score = notate(perf(*[Note(float(i), 1.0, 60 + i) for i in range(8)]))
    assert len(score.measures) == 2
    els = [e for m in score.parts[0].measures for _v, es in m.voices for e in es]
    assert [(e.type, e.dots, e.tie, e.pitches) for e in els[:2]] == [("quarter", 0, None, (60,)),
                                                                       ("quarter", 0, None, (61,))]
    check_invariants(score)


def test_note_across_a_barline_is_split_and_tied():
    score = notate(perf(Note(3.0, 2.0, 62)))
    got = [(start, e.duration, e.tie) for start, _v, e in elements(score.parts[0]) if e.pitches]
    assert got == [(3, 1, "start"), (4, 1, "stop")]
    check_invariants(score)


def test_awkward_durations_are_quantised_and_decomposed():
    score = notate(perf(*[Note(i * 0.3, 0.3, 60 + i % 12) for i in range(20)], Note(6.1, 2.45, 50)))
    check_invariants(score)
    starts = [s for s, _v, e in elements(score.parts[0]) if e.pitches and e.tie in (None, "start")]
    assert len(starts) == 21


def test_five_beat_note_becomes_whole_tied_to_quarter():
    score = notate(perf(Note(0, 5, 60), TimeSignature(0, 5, 4)))
    got = [(e.type, e.tie) for _s, _v, e in elements(score.parts[0]) if e.pitches]
    assert got == [("whole", "start"), ("quarter", "stop")]


def test_triplet_eighths_are_bracketed_within_their_beat():
    score = notate(perf(*[Note(1 + i / 3, 1 / 3, 67) for i in range(3)]))
    trip = [e for _s, _v, e in elements(score.parts[0]) if e.tuplet]
    assert [(e.type, e.bracket) for e in trip] == [("eighth", "start"), ("eighth", None), ("eighth", "stop")]
    check_invariants(score)


def test_triplet_quarter_plus_eighth():
    score = notate(perf(Note(0, 2 / 3, 60), Note(2 / 3, 1 / 3, 62)))
    trip = [(e.type, e.duration) for _s, _v, e in elements(score.parts[0]) if e.tuplet]
    assert trip == [("quarter", Fraction(2, 3)), ("eighth", Fraction(1, 3))]


def test_simultaneous_equal_notes_form_one_chord():
    score = notate(perf(Note(0, 1, 64), Note(0, 1, 60), Note(0, 1, 67)))
    first = score.parts[0].measures[0].voices
    assert len(first) == 1
    assert first[0][1][0].pitches == (60, 64, 67)


def test_overlapping_notes_of_different_lengths_get_voices():
    score = notate(perf(Note(0, 4, 48), Note(0, 1, 60), Note(1, 1, 62), Note(2, 2, 64)))
    voices = score.parts[0].measures[0].voices
    assert [v for v, _ in voices] == [1, 2]
    assert [e.pitches for e in voices[1][1] if e.pitches] in ([(48,)], [(60,), (62,), (64,)])
    assert all(e.hidden for e in voices[1][1] if not e.pitches)
    check_invariants(score)


def test_more_than_four_voices_are_cut_to_four():
    notes = [Note(i * 0.25, 4 - i * 0.25, 60 + i) for i in range(7)]
    score = notate(perf(*notes))
    assert max(len(m.voices) for m in score.parts[0].measures) == 4
    check_invariants(score)


def test_time_signature_changes_take_effect_at_the_next_barline():
    measures = layout_measures([TimeSignature(0, 3, 4), TimeSignature(4, 6, 8)], 12)
    assert [(m.numerator, m.denominator, m.new_time) for m in measures] == [
        (3, 4, True), (3, 4, False), (6, 8, True), (6, 8, False)]
    assert [m.start // 48 for m in measures] == [0, 3, 6, 9]


def test_end_just_past_a_barline_adds_no_empty_bar():
    assert len(layout_measures([], 4.01)) == 1
    assert len(layout_measures([], 4.2)) == 2
    assert len(layout_measures([], 0)) == 1


def test_conductor_items_are_placed_in_bars():
    score = notate(perf(Note(0, 8, 60), Tempo(0, 90), Tempo(5.5, 100), Marker(4, "B", "section"),
                        KeySignature(2, 2)))
    assert [(p.measure, p.offset) for p in score.tempos] == [(0, 0), (1, Fraction(3, 2))]
    assert [(p.measure, p.event.text) for p in score.markers] == [(1, "B")]
    assert [(p.measure, p.event.sharps) for p in score.parts[0].keys] == [(1, 2)]


def test_beams_join_eighths_within_a_beat_and_rests_break_them():
    score = notate(perf(Note(0, 0.5, 60), Note(0.5, 0.25, 62), Note(0.75, 0.25, 64), Note(1, 0.5, 65),
                        Note(2.5, 0.5, 67)))
    els = [e for _s, _v, e in elements(score.parts[0])]
    assert [e.beams for e in els[:3]] == [("start",), ("continue", "start"), ("stop", "stop")]
    assert all(e.beams == () for e in els[3:])


def test_grid_without_triplets_writes_third_beats_straight():
    score = notate(perf(*[Note(i / 3, 1 / 3, 60) for i in range(6)]), Grid(triplet=0))
    assert not any(e.tuplet for _s, _v, e in elements(score.parts[0]))
    check_invariants(score)


def test_grid_validation():
    with pytest.raises(ValueError):
        Grid(duple=3)
    with pytest.raises(ValueError):
        Grid(triplet=5)
    with pytest.raises(ValueError):
        Grid(max_voices=5)


note_strategy = st.builds(
    Note,
    start_beats=st.integers(0, 400).map(lambda k: k * 0.05),
    duration_beats=st.integers(1, 120).map(lambda k: k * 0.037),
    pitch=st.integers(36, 84),
)
signature_strategy = st.builds(TimeSignature, start_beats=st.integers(0, 20).map(float),
                               numerator=st.integers(1, 9), denominator=st.sampled_from([2, 4, 8, 16]))


@settings(max_examples=60, deadline=None)
@given(st.lists(note_strategy, min_size=1, max_size=30), st.lists(signature_strategy, max_size=3),
       st.sampled_from([Grid(), Grid(triplet=6), Grid(duple=4, triplet=0), Grid(duple=16, triplet=12)]))
def test_any_notes_notate_into_expressible_full_bars(notes, signatures, grid):
    performance = Performance(tuple(notes) + tuple(signatures))
    score = notate(performance, grid)
    check_invariants(score)
    written = {(round(s * 1000), p) for part in score.parts
               for s, _v, e in elements(part, grid.unit) if e.tie in (None, "start")
               for p in e.pitches}
    coarsest = Fraction(1, min(grid.duple, grid.triplet or grid.duple))
    for n in notes:  # every note starts (within half the grid's step) where it was played ...
        tolerance = coarsest / 2 + Fraction(1, 500)
        if n.start_beats > performance.end_beats - 0.5:  # ... a vanishing last note may move a step back
            tolerance += coarsest / 2
        start = Fraction(n.start_beats).limit_denominator(1000)
        assert any(abs(Fraction(s, 1000) - start) <= tolerance and p == n.pitch for s, p in written), n

