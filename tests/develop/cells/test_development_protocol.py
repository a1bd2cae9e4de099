"""The cell world as a Development (lsys_studio.develop.protocol): the Conductor, render and the GUI
drive it without knowing what it is; what you hear does not depend on how it is driven."""

import pytest

from lsys_studio.develop.cells import CellWorld
from lsys_studio.develop.protocol import Development
from lsys_studio.interpret.cell_music import cell_development
from lsys_studio.interpret.select import development_for


def play(world, steps):
    world.reset()
    out, t = [], 0.0
    for dt in steps:
        t += dt
        out.extend(world.advance(t))
    return out


def key(e):
    return (type(e).__name__, e.start_beats, getattr(e, "pitch", None), getattr(e, "value", None),
            getattr(e, "duration_beats", None), getattr(e, "text", None), getattr(e, "sharps", None))


@pytest.mark.parametrize("example", ["cell_sonata.cell", "cell_triad.cell", "cell_chord_progression.cell"])
def test_the_events_do_not_depend_on_the_sizes_of_the_steps_taken(cells, example):
    world = cell_development(cells.example(example), beats=48)
    assert isinstance(world, Development)
    whole = play(world, [48.0])
    small = play(world, [0.1] * 480)
    uneven = play(world, [0.37, 5.0, 0.013, 11.9, 30.717])
    assert sorted(map(key, whole)) == sorted(map(key, small)) == sorted(map(key, uneven))
    assert len({type(e).__name__ for e in whole}) >= 3


def test_advance_hands_out_each_event_once_in_the_window_asked_for(cells):
    world = cell_development(cells.example("cell_scale.cell"))
    first = world.advance(2.5)
    assert [e.start_beats for e in first if type(e).__name__ == "Note"] == [0.0, 1.0, 2.0]
    assert all(e.start_beats < 2.5 for e in first)
    second = world.advance(5.0)
    assert [e.start_beats for e in second if type(e).__name__ == "Note"] == [3.0, 4.0]
    assert world.now_beats == 5.0


def test_a_note_started_before_the_window_ends_is_handed_out_with_its_whole_length(cells):
    world = cell_development(cells.example("cell_triad.cell"))
    notes = [e for e in world.advance(0.5) if type(e).__name__ == "Note"]
    assert sorted(n.duration_beats for n in notes) == [16.0, 16.0, 16.0]


def test_snapshot_and_restore_continue_exactly_as_playing_through(cells):
    world = cell_development(cells.example("cell_chord_progression.cell"), seed=5)
    world.advance(30)
    snap = world.snapshot()
    rest = world.advance(90)
    world.advance(120)
    world.restore(snap)
    again = world.advance(90)
    assert list(map(key, rest)) == list(map(key, again)) and len(rest) > 100


def test_reset_starts_again_from_the_axiom_with_the_same_seed(cells):
    world = cell_development(cells.example("cell_chord_progression.cell"), seed=2)
    a = world.advance(40)
    world.reset()
    assert list(map(key, world.advance(40))) == list(map(key, a))


def test_end_beats_is_where_a_finite_piece_stops_changing(cells):
    assert cell_development(cells.example("cell_sonata.cell")).end_beats == 64.0
    assert cell_development(cells.example("cell_chord_progression.cell")).end_beats is None
    assert cell_development(cells.example("cell_chord_progression.cell"), beats=16).end_beats == 16


def test_a_length_cuts_the_notes_sounding_at_the_end(cells):
    perf = cells.music(cells.example("cell_triad.cell"), beats=10.0)
    notes = cells.of_type(perf, "Note")
    assert sorted(n.end_beats for n in notes) == [10.0, 10.0, 10.0]
    assert perf.end_beats == 10.0


def test_render_finds_the_cell_world_for_a_cell_program(cells):
    dev = development_for(cells.example("cell_scale.cell"), steps=None, beats=None, seed=None, interpret=None,
                          size_limit=None)
    assert isinstance(dev, CellWorld)
    assert [p.name for p in dev.players()] == ["cell_scale"]


def test_program_settings_choose_tempo_and_length(cells):
    text = "set bpm = 90; set beats = 3; system s { module A() { rules: : age > 1 : -> A; geom: N; } } A;"
    perf = cells.music(text)
    assert [e.bpm for e in cells.of_type(perf, "Tempo")] == [90.0]
    assert [(n.start_beats, n.end_beats) for n in cells.of_type(perf, "Note")] == [(0, 1), (1, 2), (2, 3)]
