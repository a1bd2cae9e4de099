"""The thesis's cell examples (chapters 9 and 11) as shipped in grammars/, checked against what the
thesis says they do."""

import math

import pytest

from lsys_studio.develop.cells.trace import compact
from lsys_studio.music.theory import Key

# Thesis 9.3.3: the first five steps of the sub-L-system of Figure 9-12 (the fifth with the missing
# I of the printed text restored in its third branch; the printed fourth step shows that branch
# already as [I s2::A]).
SUB_LSYSTEM_STEPS = [
    "s1::A",
    "I [s2::A] s1::A",
    "I [I s2::A] I [s2::A] s1::A",
    "I [I I s2::A] I [I s2::A] I [s2::A] s1::A",
    "I [I I I s2::A] I [I I s2::A] I [I s2::A] I [s2::A] s1::A",
]
PRINTED = ("s1::A I [s2::A] s1::A I [I s2::A] I [s2::A] s1::A I [I I s2::A] I [I s2::A] I [s2::A] s1::A "
           "I [I I I s2::A] I [I I s2::A] I [s2::A] I [s2::A] s1::A")


def test_sub_lsystem_traces_the_five_steps_of_9_3_3(cells):
    world = cells.world(cells.example("cell_sub_lsystem.cell"))
    steps = []
    for k in range(5):
        world.develop(k + 1e-9)
        steps.append(compact(world.root.sub.cells()[0]))
    assert steps == SUB_LSYSTEM_STEPS
    # the printed sequence, word for word, once the I the thesis dropped from step 5 is dropped again
    as_printed = steps[4].replace("I [I s2::A] I [s2::A] s1::A", "I [s2::A] I [s2::A] s1::A")
    assert " ".join([*steps[:4], as_printed]) == PRINTED


def test_sub_lsystem_trace_does_not_depend_on_the_step_length(cells):
    model = cells.example("cell_sub_lsystem.cell")
    for dt in (0.5, 0.25, 1 / 16):
        world = cells.world(model, timestep=dt)
        got = []
        for k in range(5):
            world.develop(k * dt + 1e-9)
            got.append(compact(world.root.sub.cells()[0]))
        assert got == SUB_LSYSTEM_STEPS


def test_scale_notes_start_at_each_cells_birth_and_stop_at_its_death(cells):
    model = cells.example("cell_scale.cell")
    world, rec = cells.world(model, record=True)
    world.develop(20)
    notes_cells = rec.named("note")
    deaths = {uid: t for _n, t, uid in rec.deaths}
    perf = cells.music(model)
    notes = cells.of_type(perf, "Note")
    assert [n.pitch for n in notes] == [60, 62, 64, 65, 67, 69, 71, 72]
    assert [(n.start_beats, n.end_beats) for n in notes] == [(b[1], deaths[b[2]]) for b in notes_cells]
    assert [(n.start_beats, n.duration_beats) for n in notes] == [(float(k), 1.0) for k in range(8)]
    assert perf.end_beats == 8.0


def test_scale_ends_with_an_empty_pool_and_the_system_ageing_on(cells):
    world = cells.world(cells.example("cell_scale.cell"))
    assert world.end_beats == 8.0
    world.develop(30)
    scale = next(c for c in world.systems() if c.name == "scale")
    assert len(scale.sub) == 0 and scale.alive and scale.age_at(30) == 30 and world.inert


@pytest.mark.parametrize("timestep", [0.1, 0.01])
def test_oscillator_switches_state_when_its_value_reaches_each_bound(cells, timestep):
    world, rec = cells.world(cells.example("cell_oscillator.cell"), record=True, timestep=timestep)
    world.develop(5)
    times = [(name.split("::")[-1], t) for name, t, _u, _p in rec.births if "state" in name]
    assert [n for n, _t in times] == ["a_state", "b_state"] * 3
    for k, (_n, t) in enumerate(times):
        assert t == pytest.approx(0.9 * k, abs=1e-9)


def test_grow_stops_at_the_pool_limit_with_one_clear_warning(cells):
    world = cells.world(cells.example("cell_grow.cell"))
    world.develop(10)
    grow = next(c for c in world.systems() if c.name == "grow")
    assert len(grow.sub) == 512 and grow.sub.frozen
    warnings = [w for w in world.warnings if "limit" in w.message]
    assert len(warnings) == 1
    assert warnings[0].format().splitlines()[0].split("/")[-1] == (
        "cell_grow.cell:13:8: warning: the pool of system 'grow' would grow to 1024 cells, over its limit of "
        "1000 cells, at 0.625 beats: its development stops there (set 'pool limit(N);' to change the limit)")


def test_grow_keeps_memory_bounded_and_stays_responsive(cells):
    import time
    import tracemalloc

    world = cells.world(cells.example("cell_grow.cell"))
    tracemalloc.start()
    world.develop(1)
    first = tracemalloc.get_traced_memory()[0]
    t0 = time.perf_counter()
    world.develop(500)
    spent = time.perf_counter() - t0
    after = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    assert after - first < 200_000, "a stopped pool must not keep allocating"
    assert spent < 1.0, "after the stop nothing is left to do"
    assert world._ncells == 1 + 1 + 512


def _arp_notes(perf):
    return [n for n in perf.events if type(n).__name__ == "Note"]


def test_triad_crescendo_then_diminished_decrescendo_as_smooth_controller_streams(cells):
    perf = cells.music(cells.example("cell_triad.cell"))
    notes = cells.of_type(perf, "Note")
    assert sorted((n.start_beats, n.end_beats, n.pitch) for n in notes) == [
        (0.0, 16.0, 60), (0.0, 16.0, 64), (0.0, 16.0, 67), (16.0, 24.0, 60), (16.0, 24.0, 63), (16.0, 24.0, 66)]
    ccs = cells.of_type(perf, "ControlChange")
    vol = [(c.start_beats, c.value) for c in ccs if c.controller == 7]
    rising = [v for t, v in vol if t < 16]
    falling = [v for t, v in vol if t >= 16]
    assert rising == sorted(rising) and rising[0] == 0 and rising[-1] >= 126
    assert falling == sorted(falling, reverse=True) and falling[-1] == 0
    assert len(set(rising)) > 100 and len(set(falling)) > 100, "a smooth stream, not a few steps"
    for t, v in vol:  # the curve is the solution of the rate equations: t/16, then 1 - (t-16)/8
        exact = t / 16 if t < 16 else max(0.0, 1 - (t - 16) / 8)
        assert abs(v - exact * 127) <= 1.5
    filt = [(c.start_beats, c.value) for c in ccs if c.controller == 74]
    ft = 4 * math.log(1 + 3.5) / 1.4  # filterf = (0.1/0.35)(e^(0.35 t) - 1) reaches 1 here
    assert max(v for t, v in filt if t < 16) == 127
    assert next(t for t, v in filt if v == 127) == pytest.approx(ft, abs=1 / 16)
    assert [v for t, v in filt if t > 16] == sorted([v for t, v in filt if t > 16], reverse=True)


def test_sonata_renders_its_sections_in_order_with_markers_and_key_changes(cells):
    perf = cells.music(cells.example("cell_sonata.cell"))
    sections = [(m.start_beats, m.text) for m in cells.of_type(perf, "Marker") if m.kind == "section"]
    assert sections == [(0.0, "exposition"), (24.0, "development"),
                        (36.0, "recapitulation")]
    parts = [(m.start_beats, m.text.split("::")[-1]) for m in cells.of_type(perf, "Marker") if m.kind == "marker"]
    assert parts == [(0.0, "groupA"), (8.0, "bridge"), (12.0, "groupB"), (20.0, "codetta"),
                     (36.0, "groupA"), (44.0, "bridge"), (48.0, "groupB"), (56.0, "coda")]
    keys = [(k.start_beats, k.sharps) for k in cells.of_type(perf, "KeySignature")]
    assert keys == [(0.0, 0), (8.0, 1), (24.0, -1), (28.0, 2), (32.0, 1), (36.0, 0)]
    notes = cells.of_type(perf, "Note")
    assert perf.end_beats == 64.0 and len(notes) == 8 + 8 + 8 + 4 + 24 + 8 + 8 + 8 + 8
    g_major = set(Key(1).scale)
    second_group = [n for n in notes if 8 <= n.start_beats < 24]
    assert all((n.pitch % 12) in g_major for n in second_group)
    assert any(n.pitch % 12 == 6 for n in second_group), "F sharp: the exposition's second key is G major"
    recap = [n for n in notes if n.start_beats >= 36]
    assert all(n.pitch % 12 in set(Key(0).scale) for n in recap), "the recapitulation stays at home"
    assert notes[-1].pitch == 60, "the coda ends on the tonic"


# Figure 11-11: the chords each chord may move to.
ALLOWED = {
    "tonic": {"tonic", "supertonic", "mediant", "subdominant", "dominant", "submediant", "seventh"},
    "supertonic": {"dominant", "mediant", "subdominant", "submediant", "seventh"},
    "mediant": {"submediant", "subdominant", "supertonic", "dominant"},
    "subdominant": {"dominant", "tonic", "submediant", "supertonic", "seventh", "mediant"},
    "dominant": {"tonic", "submediant", "mediant", "subdominant"},
    "submediant": {"supertonic", "dominant", "subdominant", "mediant"},
    "seventh": {"tonic", "submediant", "mediant", "dominant"},
}
DEGREE = {name: k for k, name in enumerate(
    ["tonic", "supertonic", "mediant", "subdominant", "dominant", "submediant", "seventh"], start=1)}


def test_chord_progression_only_moves_along_the_allowed_transitions(cells):
    model = cells.example("cell_chord_progression.cell")
    moves = set()
    for seed in range(1, 41):
        world, rec = cells.world(model, record=True, seed=seed)
        world.develop(300)
        chords = [b[0].split("::")[-1] for b in rec.births if b[0].split("::")[-1] in ALLOWED]
        assert len(chords) > 40
        for a, b in zip(chords, chords[1:], strict=False):
            assert b in ALLOWED[a], f"seed {seed}: {a} -> {b} is not allowed"
            moves.add((a, b))
    assert len(moves) >= 30, "many seeds visit almost every allowed move"


def test_chord_progression_depends_on_the_seed_and_repeats_with_it(cells):
    model = cells.example("cell_chord_progression.cell")

    def chords(seed):
        world, rec = cells.world(model, record=True, seed=seed)
        world.develop(200)
        return [(b[0], b[1]) for b in rec.births if b[0].split("::")[-1] in ALLOWED]

    assert chords(3) == chords(3)
    assert chords(3) != chords(4)


def test_arpeggios_play_the_chord_tones_of_the_chord_sounding(cells):
    model = cells.example("cell_chord_progression.cell")
    for seed in (1, 7, 11):
        world, rec = cells.world(model, record=True, seed=seed)
        world.develop(200)
        perf = cells.music(model, beats=200, seed=seed)
        events = sorted(rec.births, key=lambda b: (b[1], b[2]))
        deaths = {uid: t for _n, t, uid in rec.deaths}
        notes = {n.start_beats: n for n in cells.of_type(perf, "Note")}
        key = Key(0)
        for name, t, _uid, params in events:
            short = name.split("::")[-1]
            if not short.startswith("arpeggio"):
                continue
            chord = [b for b in events if b[0].split("::")[-1] in DEGREE and b[1] <= t
                     and deaths.get(b[2], 1e9) > t]
            assert len(chord) == 1
            marks = [b for b in events if b[0].endswith("::om") and b[1] <= t and deaths.get(b[2], 1e9) > t]
            register = int(sum(b[3][1] for b in marks))
            root = key.transpose(60 + 12 * register, DEGREE[chord[0][0].split("::")[-1]])
            n = int(params[0])
            step = 2 * n - 1 if n > 0 else 2 * n - 3  # n = 0 (Figure 11-12's turn): a third below the root
            assert notes[t].pitch == key.transpose(root, step), (seed, t, short, n)
            assert notes[t].pitch % 12 in set(key.scale)


def test_reaction_diffusion_vectorised_matches_the_cell_by_cell_path(cells):
    text = (cells.grammars / "cell_reaction_diffusion.cell").read_text().replace(
        "ReactionDiffusion(128, 128)", "ReactionDiffusion(12, 10)")
    model = cells.parse(text)
    fast, slow = cells.world(model, vectorise=True), cells.world(model, vectorise=False)
    assert fast._vectors and not slow._vectors
    fast.develop(40.5)
    slow.develop(40.5)

    def state(world):
        grid = next(c for c in world.systems() if c.name == "ReactionDiffusion")
        return [(c.s[0], c.s[1]) for c in grid.sub]

    a, b = state(fast), state(slow)
    assert len(a) == 120
    assert max(abs(x - y) for p, q in zip(a, b, strict=True) for x, y in zip(p, q, strict=True)) < 1e-9
    assert max(x for x, _y in a) - min(x for x, _y in a) > 1e-4, "the random beta makes the cells differ"


def test_legged_figure_builds_its_hierarchy(cells):
    world = cells.world(cells.example("cell_legged_figure.cell"))
    world.develop(1)
    names = [c.name for c in world.systems()]
    assert names.count("animal::bodySegment::leg") == 6
    assert names[:3] == ["root", "herd", "animal"]
    body = next(c for c in world.systems() if c.name == "animal::bodySegment")
    parts = [c.name.split("::")[-1] for c in body.sub]
    assert parts[0] == "head" and parts.count("leg") == 6 and parts.count("tail") == 1
    leg = next(c for c in world.systems() if c.name == "animal::bodySegment::leg")
    assert [c.name.split("::")[-1] for c in leg.sub] == ["joint", "legSegment", "joint", "legSegment"]
    assert "animal::bodySegment::tail" in compact(world.root.sub.cells()[0])
