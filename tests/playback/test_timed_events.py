"""The TEvent tree (thesis 9.6.1.5) and relocation: what you hear is what you export, seeks give the music
playing through gives, sequences and synchronised groups place their children, offsets in SMPTE."""

from __future__ import annotations

import random
from fractions import Fraction

import pytest
from support.paths import REPO

from lsys_studio.errors import UsageError
from lsys_studio.interpret.select import perform
from lsys_studio.music.events import ControlChange, Note, ProgramChange
from lsys_studio.playback.conductor import Conductor
from lsys_studio.playback.seek import Seeker
from lsys_studio.playback.tevents import (
    CHASE,
    END,
    START,
    TDevelopment,
    TSequence,
    TSynchro,
    as_offset,
    performance_of,
)
from lsys_studio.timing.smpte import FrameRate, parse_timecode
from lsys_studio.timing.tempo import TimingError

GRAMMARS = REPO / "grammars"
# Every example with music that ends within a few minutes (the others grow too long to test in full).
MUSIC = sorted(p.name for p in GRAMMARS.iterdir() if p.suffix in (".lsys", ".cell") and p.name not in {
    "cell_chord_progression.cell", "cell_oscillator.cell", "cell_reaction_diffusion.cell", "cell_grow.cell",
    "cell_sub_lsystem.cell", "turtle_5_1_tree.lsys", "turtle_plant_3d.lsys", "cell_legged_figure.cell",
    "hilbert_11_2.lsys"})  # (turtle programs play no notes: their F draws; hilbert is heard through sonify)


def same_music(a, b) -> bool:
    """The same events in the same order (simultaneous ones too: every Development orders them one way)."""
    return list(a) == list(b)


@pytest.mark.parametrize("name", MUSIC)
def test_the_conductors_intervals_play_what_the_one_offline_render_gives(live, name):
    # Conductor.render of one development is the engine's one offline render (interpret.select.perform);
    # a timed-event tree round it is performed interval by interval by the free-run ticker, the path of
    # live playback: both must give the same events, players and title.
    path = GRAMMARS / name
    reference = live.offline(path)
    assert same_music(reference.events, perform(live.development(path)).events)
    ticked = Conductor(TSynchro([TDevelopment(live.development(path))])).render()
    assert same_music(ticked.events, reference.events)
    assert ticked.players == reference.players and ticked.title == reference.title


def _messages(development, intervals) -> list:
    conductor = Conductor(development)
    out, t = [], Fraction(0)
    for d in intervals:
        out += [(m.seconds, m.message.bytes()) for m in conductor.perform(t, d).messages]
        t += d
    return out


@pytest.mark.parametrize("name", ["rhythm_11_3.lsys", "timed_8_3.lsys"])
def test_a_timed_piece_sends_the_same_messages_in_live_intervals_as_in_one(live, name):
    # Live playback performs intervals of about a frame; a render, long ones. Simultaneous notes and note
    # ends (a hi-hat and a snare on one beat, a note ending where the next of its pitch starts) must go
    # out in one order either way.
    path = GRAMMARS / name
    length_s = Fraction(live.development(path).end_beats + 1) / 2  # 120 bpm, and a beat more
    one = _messages(live.development(path), [length_s])
    rng = random.Random(name)
    pieces = []
    while sum(pieces) < length_s:
        pieces.append(Fraction(rng.choice([1, 1, 2, 3, 5]), 200))  # 5 ms to 25 ms
    assert one and _messages(live.development(path), pieces) == one


def play_from(leaf: TDevelopment, t: Fraction, step: Fraction = Fraction(1, 7)) -> list:
    """Locate ``leaf`` to ``t`` seconds and perform to the end in steps: the events that start."""
    leaf.locate(t)
    out = []
    while not leaf.finished():
        out += [i.event for i in leaf.perform(t, t + step) if i.kind == START]
        t += step
    return out


@pytest.mark.parametrize("name", MUSIC)
def test_a_seek_anywhere_gives_exactly_the_music_playing_through_gives(live, name):
    path = GRAMMARS / name
    reference = live.offline(path)
    leaf = TDevelopment(live.development(path), every_beats=4)  # many snapshots: restores are exercised
    length = leaf.duration_s()
    rng = random.Random(name)
    points = [Fraction(0), length * Fraction(999, 1000)] + [
        Fraction(rng.uniform(0, float(length))).limit_denominator(997) for _ in range(5)]
    for t in points:
        beats = leaf.beats_at(t)
        expected = [e for e in reference.events if e.start_beats >= beats]
        assert same_music(play_from(leaf, t), expected), f"seek to {float(t):.3f} s"
    assert len(leaf.seeker.marks) > 1


def test_seeks_backwards_restore_snapshots_and_forwards_carry_on(live):
    seeker = Seeker(live.development(live.WALK), every_beats=16)
    played = seeker.advance(400)  # playing through keeps a snapshot every 16 beats
    assert seeker.marks == tuple(Fraction(16 * k) for k in range(26))
    reference = [e for e in played if e.start_beats >= 100]
    seeker.seek(100)  # back: restores the snapshot at beat 96, develops 4 beats
    assert seeker.now == 100 and seeker.advance(400) == reference
    seeker.seek(50)
    seeker.seek(60)  # forward within reach: carries on from 50
    assert seeker.now == 60
    assert seeker.prepare(800) and seeker.marks[-1] == 800 and seeker.now == 60  # indexed ahead, back at 60


def test_prepare_with_a_budget_indexes_in_pieces(live):
    seeker = Seeker(live.development(live.WALK, steps=2000), every_beats=4)
    pieces = 0
    while not seeker.prepare(6000, budget_s=0.001):
        pieces += 1
        assert seeker.now == 0
    assert pieces > 1 and seeker.marks[-1] >= 6000 - 4


def test_after_a_seek_the_controllers_programs_and_tempo_are_chased(live):
    path = GRAMMARS / "trio_players_11_6_2.lsys"
    reference = live.offline(path)
    leaf = TDevelopment(live.development(path))
    leaf.learn_to(18)  # the file's 100 bpm is learnt on the way (before, the map is the default 120)
    t = leaf.seconds_at(18)
    assert t == Fraction(54, 5)
    chase = leaf.locate(t)
    assert all(i.kind == CHASE and i.seconds == float(t) for i in chase)
    before = [e for e in reference.events if e.start_beats < 18]
    want_cc = {(e.channel, e.controller): e.value for e in before if isinstance(e, ControlChange)}
    want_programs = {e.channel: e.program for e in before if isinstance(e, ProgramChange)}
    got = [i.event for i in chase]
    assert {(e.channel, e.controller): e.value for e in got if isinstance(e, ControlChange)} == want_cc
    assert {e.channel: e.program for e in got if isinstance(e, ProgramChange)} == want_programs
    assert all(e.start_beats == 18 for e in got) and len(want_cc) >= 4


def test_tempo_changes_of_the_development_place_every_event_where_the_file_does(live):
    reference = live.offline(live.TEMPO_CHANGES)
    assert {e.bpm for e in reference.tempos()} == {120, 240, 60}
    leaf = TDevelopment(live.development(live.TEMPO_CHANGES))
    items = leaf.perform(0, 1000)
    starts = [i for i in items if i.kind == START and isinstance(i.event, Note)]
    ends = [i for i in items if i.kind == END]
    assert [i.event for i in starts] == list(reference.notes())
    for i in starts:
        assert i.seconds == pytest.approx(reference.seconds_at(i.event.start_beats), abs=1e-12)
    for i in ends:
        assert i.seconds == pytest.approx(reference.seconds_at(i.event.end_beats), abs=1e-12)
    # a seek lands on the beats the seconds mean under those tempos, learnt on the way there
    fresh = TDevelopment(live.development(live.TEMPO_CHANGES))
    t = Fraction(reference.seconds_at(15.5))
    fresh.locate(t)
    assert fresh.beats_at(t) == Fraction(31, 2)
    first = next(i for i in fresh.perform(t, t + 5) if i.kind == START and isinstance(i.event, Note))
    assert first.event == next(n for n in reference.notes() if n.start_beats >= 15.5)


def test_a_sequence_plays_each_child_when_the_one_before_ends_plus_its_offset(live):
    first = TDevelopment(live.development(GRAMMARS / "default.lsys"), name="melody")  # 17 beats: 8.5 s
    second = TDevelopment(live.development("set steps = 0;\naxiom: G A;\n"), "00:00:01:12", name="coda")
    sequence = TSequence([first, second])
    assert second.offset_s == Fraction(1) + Fraction(12, 25)
    assert sequence.duration_s() == Fraction(17, 2) + Fraction(37, 25) + 1
    items = sequence.perform(0, 20)
    coda = [i for i in items if i.part is second and i.kind == START and isinstance(i.event, Note)]
    assert [(i.seconds, i.event.pitch) for i in coda] == [(pytest.approx(9.98), 67), (pytest.approx(10.48), 69)]
    assert sequence.start_of(second) == Fraction(17, 2) + Fraction(37, 25)
    assert sequence.finished()
    sequence.locate(Fraction(10))  # into the coda: its second note is next
    later = [i.event.pitch for i in sequence.perform(10, 20) if i.kind == START and isinstance(i.event, Note)]
    assert later == [69]


def test_a_synchro_starts_each_child_at_its_smpte_offset(live):
    a = TDevelopment(live.development(GRAMMARS / "default.lsys"), name="a")
    b = TDevelopment(live.development(GRAMMARS / "default.lsys"), "00:00:10;00", name="b")  # 29.97 drop-frame
    group = TSynchro([a, b], offset=2)
    assert b.offset_s == parse_timecode("00:00:10;00").to_seconds() == Fraction(1001, 100)
    items = group.perform(0, 30)
    first = {leaf.name: min(i.seconds for i in items if i.part is leaf and isinstance(i.event, Note))
             for leaf in (a, b)}
    assert first == {"a": 2.0, "b": pytest.approx(2 + 10.01)}
    assert group.end_s == 2 + Fraction(1001, 100) + Fraction(17, 2)
    assert group.start_of(b) == 2 + Fraction(1001, 100)


def test_several_developments_render_as_one_performance_with_players_named_apart(live):
    a = TDevelopment(live.development(GRAMMARS / "default.lsys"), name="left")
    b = TDevelopment(live.development("set bpm = 60; set steps = 0;\naxiom: G A;\n"), 3, name="right")
    performance = Conductor(TSynchro([a, b])).render()
    assert [p.name for p in performance.players] == ["player", "right/player"]
    right = [n for n in performance.notes() if n.player == "right/player"]
    # at 60 bpm, one second later: in the main development's 120 bpm these are beats 6 and 8, two long
    assert [(n.start_beats, n.duration_beats, n.pitch) for n in right] == [(6.0, 2.0, 67), (8.0, 2.0, 69)]
    assert len(performance.notes()) == 17 + 2
    assert {e.bpm for e in performance.tempos()} == {120}


@pytest.mark.parametrize("text,rate,seconds", [
    ("00:00:10:00", None, 10),
    ("00:01:00;02", None, Fraction(1800 * 1001, 30000)),  # the first label of minute 1 in drop-frame
    ("00:00:01:12", FrameRate.FPS_24, Fraction(3, 2)),
    (2.5, None, Fraction(5, 2)),
    ("1.25", None, Fraction(5, 4)),
])
def test_offsets_are_seconds_or_smpte(text, rate, seconds):
    assert as_offset(text, rate) == seconds


def test_bad_offsets_say_what_is_wrong():
    with pytest.raises(TimingError, match="offset cannot be negative"):
        as_offset(-1)
    with pytest.raises(TimingError, match="not a timecode"):
        as_offset("00:00:1O:00")
    with pytest.raises(UsageError, match="grows for ever"):
        Conductor(TDevelopment(_Endless())).render()


class _Endless:
    """A development that never ends (a cell world without a limit has end_beats None too)."""

    title = "endless"

    def reset(self):
        self.now = 0.0

    def advance(self, t):
        self.now = max(self.now, t)
        return []

    now_beats = property(lambda self: self.now)
    end_beats = None

    def players(self):
        return ()

    def snapshot(self):
        return self.now

    def restore(self, snap):
        self.now = snap


def test_performance_of_one_development_keeps_its_events_untouched(live):
    leaf = TDevelopment(live.development(GRAMMARS / "default.lsys"))
    items = leaf.perform(0, 100)
    performance = performance_of(leaf, items)
    assert performance.events == live.offline(GRAMMARS / "default.lsys").events
