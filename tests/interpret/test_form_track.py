"""The 3D view draws the geometry of the very development the player plays: the same steps, seed and words,
so a stochastic program shows the word being heard (it used to re-derive with its own steps and seed 1)."""

from __future__ import annotations

import numpy as np

from lsys_studio.develop.engines import derive
from lsys_studio.interpret.form_track import FormRecorder
from lsys_studio.interpret.select import development_for, perform
from lsys_studio.interpret.turtle import Turtle
from lsys_studio.lang.lsys_parser import parse_lsys
from lsys_studio.music.events import Marker
from lsys_studio.music.theory import midi_to_name

# F and G sound (notes) and draw (F is the turtle's forward line); the rules choose at random.
WALK = """\
set steps = 4;
axiom: F;
F -> F + G : 0.5;
F -> G - F F : 0.5;
G -> F : 0.5;
G -> G G : 0.5;
"""
SEED = 7


def _played(performance, start: float, stop: float) -> list[str]:
    """Note letters of the notes starting in [start, stop)."""
    return [midi_to_name(n.pitch).rstrip("0123456789-") for n in performance.notes() if start <= n.start_beats < stop]


def _same_geometry(a, b) -> bool:
    return all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in
               ((a.lines.start, b.lines.start), (a.lines.end, b.lines.end)))


def test_the_form_drawn_is_the_word_played_with_a_non_default_seed():
    model = parse_lsys(WALK, "walk.lsys")
    dev = development_for(model, seed=SEED)
    form = FormRecorder(model, dev, seed=SEED)
    assert dev.end_beats > 0  # develops the whole piece once before it is performed: recorded once only
    performance = perform(dev)
    track = form.track(performance)
    sections = [m.start_beats for m in performance.events if isinstance(m, Marker) and m.kind == "section"]
    assert [k for k, _s, _w in form.words] == [0, 1, 2, 3, 4]
    assert [start for start, _g in track.frames] == sections  # each word drawn while its step plays
    turtle = Turtle.for_model(model)
    differs = False
    for (k, start, word), (_start, geometry) in zip(form.words, track.frames, strict=True):
        stop = sections[k + 1] if k + 1 < len(sections) else performance.end_beats
        heard = _played(performance, start, stop)
        assert heard == [m for m in str(word).split() if m in ("F", "G")]  # the drawn word is the heard word
        assert str(word) == str(derive(model, k, seed=SEED))
        assert _same_geometry(geometry, turtle.interpret(derive(model, k, seed=SEED)))
        assert track.at(start + 1e-6) is geometry
        differs |= str(word) != str(derive(model, k, seed=1))
    assert differs  # with seed 1 (what the view used to draw) some step's word is another one


def test_the_form_of_a_composition_is_its_first_players_system_and_final_mode_draws_the_last_word():
    text = WALK + "lsystem bass {\n    axiom: C;\n    C -> C C;\n}\nplayer lead;\nplayer low: bass, channel 2;\n"
    model = parse_lsys(text, "duo.lsys")
    dev = development_for(model, seed=SEED, interpret="final")
    form = FormRecorder(model, dev, seed=SEED)
    track = form.track(perform(dev))
    assert [(k, start) for k, start, _w in form.words] == [(4, 0.0)]
    assert str(form.words[0][2]) == str(derive(model, 4, seed=SEED))
    assert len(track.frames) == 1 and not track.empty


def test_a_timed_system_draws_nothing_here():
    model = parse_lsys("set beats = 4;\naxiom: (C, 0);\n(C, 1) -> E;\n", "timed.lsys")
    dev = development_for(model)
    assert FormRecorder(model, dev).track(perform(dev)).empty
