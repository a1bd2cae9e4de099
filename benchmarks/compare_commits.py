"""The same workloads on two checkouts of LSys Studio, A B A B ..., as CPU-time ratios (issue 12: "no benchmark
gets more than 5 % slower" across a change of layout).

Each workload (below) is the heart of one of benchmarks/*.py, written once against whichever API the checkout
has (the engine's faces moved in issue 12: ``model.derive`` became ``develop.engines.derive``, ...). A run is a
fresh interpreter with the checkout first on ``sys.path``; it times the workload body by its own CPU time
(``time.process_time``, after the imports and the setup), prints it with a fingerprint of what it
computed, and the parent checks that both checkouts computed the same thing. ``--repeat R`` (R > 1) runs one
warm-up body and then R more in the same interpreter and reports the least CPU time of the R: on a loaded
machine other processes only ever add time to a run (cache and core sharing), so the best of R is the
tightest figure of the work itself; the hash seed of every run is pinned (PYTHONHASHSEED=0). The two checkouts run in turn,
so the ratio new/old of each pair is measured under the same load; the table gives the median of the pairs'
ratios and their spread (min-max), which says how noisy the machine was.

Both checkouts read the same program texts: the ``grammars/`` of the first (the reference) checkout.

    python benchmarks/compare_commits.py OLD_CHECKOUT NEW_CHECKOUT [-n 5] [--repeat 1] [--only derive-algae,...]
    python benchmarks/compare_commits.py --list
    python benchmarks/compare_commits.py --child WORKLOAD [--repeat R]   (one run here, JSON on stdout)
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

# ------------------------------------------------------------------ the API of whichever checkout this is


def _first(*candidates: tuple[str, str]):
    """The first ``module.attribute`` of ``candidates`` that imports (new layout first, then the old one)."""
    import importlib

    for module, attr in candidates:
        try:
            return getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError):
            continue
    raise ImportError(f"none of {candidates}")


class Api:
    """The engine's faces under both layouts; each workload calls only these."""

    def __init__(self) -> None:
        self.parse_lsys = _first(("lsys_studio.lang", "parse_lsys"))
        self.parse_cell = _first(("lsys_studio.lang.cell_parser", "parse_cell"), ("lsys_studio.lang.cell", "parse_cell"))
        self.load = _first(("lsys_studio.lang.loader", "load"), ("lsys_studio.loader", "load"))
        self.development_for = _first(("lsys_studio.interpret.select", "development_for"),
                                      ("lsys_studio.interpret.composition", "development_for"))
        self.perform = _first(("lsys_studio.interpret.select", "perform"), ("lsys_studio.interpret.composition", "perform"))
        self.CellWorld = _first(("lsys_studio.develop.cells", "CellWorld"))
        self.Conductor = _first(("lsys_studio.playback.conductor", "Conductor"), ("lsys_studio.timing.conductor", "Conductor"))
        self.TDevelopment = _first(("lsys_studio.playback.tevents", "TDevelopment"),
                                   ("lsys_studio.timing.events", "TDevelopment"))
        self.Turtle = _first(("lsys_studio.interpret.turtle", "Turtle"))
        self.write_midi = _first(("lsys_studio.export.midifile", "write_midi"))
        self.write_musicxml = _first(("lsys_studio.export.musicxml", "write_musicxml"))
        self.events = _first(("lsys_studio.music", "events"))
        try:
            from lsys_studio.develop import engines
        except ImportError:
            engines = None
        self._engines = engines

    def compile(self, model, size_limit=None):
        if self._engines is not None:
            return self._engines.compile_model(model, size_limit)
        return model.compiled(size_limit=size_limit)

    def derive(self, model, n, seed=None):
        if self._engines is not None:
            return self._engines.derive(model, n, seed)
        return model.derive(n, seed=seed)

    def timed(self, model, size_limit=None):
        if self._engines is not None:
            return self._engines.timed_system(model, size_limit)
        return model.timed(size_limit=size_limit)

    def cell_world(self, model, beats):
        try:
            from lsys_studio.interpret.cell_music import cell_development
        except ImportError:
            return self.CellWorld.from_model(model, beats=beats)
        return cell_development(model, beats=beats)


GRAMMARS = Path(os.environ.get("LSYS_BENCH_GRAMMARS", Path(__file__).resolve().parents[1] / "grammars"))

# ------------------------------------------------------------------ the workloads
# Each returns (setup, body): setup (not timed) builds what the body needs; body's result is its fingerprint.

Workload = Callable[[Api], tuple[Callable[[], object], Callable[[object], object]]]
WORKLOADS: dict[str, tuple[str, Workload]] = {}


def workload(name: str, where: str):
    def register(fn: Workload) -> Workload:
        WORKLOADS[name] = (where, fn)
        return fn
    return register


PARAMETRIC = """
axiom: A(0);
A(t) : t < 13 -> B(t) [ + C(t) A(t+1) ] [ - A(t+1) ];
A(t) : t >= 13 -> C(t);
B(x) : x < 1000 -> B(x*0.99);
C(x) -> C(x+1);
"""
CONTEXT = "ignore + -;\naxiom: {axiom};\nB < A -> B;\nB > A -> C;\nC -> A;\n"
CONTEXT_UNIT = "B A [ + A A ] A [ - A [ A ] ] A A "


def _derivation(api: Api, text: str, steps: int, repeat: int):
    def setup():
        compiled = api.compile(api.parse_lsys(text), 50_000_000)
        list(compiled.derivation(1))
        return compiled

    def body(compiled):  # every word's columns built: a word may be lazy in one checkout, eager in the other
        return sum(len(w.codes) + len(w.params or ()) for _ in range(repeat) for w in compiled.derivation(steps))
    return setup, body


@workload("derive-algae", "derive.py: D0L algae, the derivation to mu_30, 100 times")
def _algae(api):
    return _derivation(api, "axiom: A; A -> A B; B -> A;", 30, 100)


@workload("derive-parametric", "derive.py: parametric + brackets + conditions, 19 steps, 10 times")
def _parametric(api):
    return _derivation(api, PARAMETRIC, 19, 10)


@workload("derive-context", "derive.py: context-sensitive, bracket-aware, 4 000 units, 4 steps, 5 times")
def _context(api):
    return _derivation(api, CONTEXT.format(axiom=CONTEXT_UNIT * 4000), 4, 5)


@workload("derive-repeat", "derive.py: derive(0) again on an unchanged 60 000-module parametric model")
def _derive_again(api):
    model = api.parse_lsys("axiom: " + " ".join(f"F({i % 7})" for i in range(60000)) + "; F(x) -> F(x+1);")

    def setup():
        api.derive(model, 0)
        return model

    def body(m):
        return sum(len(api.derive(m, 0).params) for _ in range(20))
    return setup, body


@workload("parse-lsys", "parse/load: the context program with 1 500 units in its axiom (19 500 modules) parsed")
def _parse(api):
    text = CONTEXT.format(axiom=CONTEXT_UNIT * 1500)
    return (lambda: text), (lambda t: len(api.parse_lsys(t).axiom))


@workload("load-grammars", "parse/load: every grammars/*.lsys and *.cell loaded, 5 times")
def _load_all(api):
    paths = sorted(GRAMMARS.glob("*.lsys")) + sorted(GRAMMARS.glob("*.cell"))
    texts = [(p.name, p.read_text()) for p in paths]

    def body(_):
        n = 0
        for _ in range(5):
            for name, text in texts:
                model = api.parse_cell(text, name) if name.endswith(".cell") else api.parse_lsys(text)
                n += 1 if model is not None else 0
        return n
    return (lambda: None), body


TIMED = """\
set bpm = 120;
axiom: {axiom};
(N(p, d), 4) : d > 0.75 -> (N(p + 1, d / 2), 4 - d / 2);
(N(p, d), 4) : d <= 0.75 -> (N(p - 3, 4), 0);
g_N(p, d, age, T) = 0.5 + 0.5 * age / T;
"""


@workload("timed-sampling", "timed.py: 10 000 live timed modules sampled at 25 fps for 60 s of music")
def _timed(api):
    mods = []
    for k in range(10_000):
        d = (4.0, 2.0, 1.0, 0.5)[k % 4]
        mods.append(f"(N({k % 12}, {d!r}), {4 - d + (k % 97) / 97 * d!r})")
    ts = api.timed(api.parse_lsys(TIMED.format(axiom=" ".join(mods))), 100_000)

    def body(system):
        state = system.state()
        state.record_births = False
        for f in range(1, 1501):
            state.advance(f * 0.08)
            state.developed()
        return len(state)
    return (lambda: ts), body


@workload("markov-learn", "timed.py: an order-2 Markov model learned from 8 chorales of music21's corpus")
def _markov(api):
    from music21 import corpus

    from lsys_studio.music.markov import learn

    paths = [str(p) for p in corpus.getComposer("bach") if str(p).endswith(".mxl")][:8]
    for p in paths:  # music21's parse cache warm for both checkouts
        corpus.parse(p)
    return (lambda: paths), (lambda ps: len(learn(ps, 2, part=1).to_lsys()))


def _rd_text(size: int) -> str:
    text = (GRAMMARS / "cell_reaction_diffusion.cell").read_text()
    return text.replace("ReactionDiffusion(128, 128)", f"ReactionDiffusion({size}, {size})")


@workload("cells-rd", "cells.py: reaction-diffusion 128 x 128, vectorised, 150 ticks")
def _cells_rd(api):
    model = api.parse_cell(_rd_text(128), "cell_reaction_diffusion.cell")

    def body(m):
        world = api.CellWorld(m)
        world.develop(150.5)
        return world.now
    return (lambda: model), body


@workload("cells-rd-per-cell", "cells.py: reaction-diffusion 32 x 32 cell by cell, 20 ticks")
def _cells_slow(api):
    model = api.parse_cell(_rd_text(32), "cell_reaction_diffusion.cell")

    def body(m):
        world = api.CellWorld(m, vectorise=False)
        world.develop(20.5)
        return world.now
    return (lambda: model), body


@workload("cells-music", "cells.py: sonata + chord progression + arpeggios rendered for 600 beats")
def _cells_music(api):
    sonata = (GRAMMARS / "cell_sonata.cell").read_text()
    chords = (GRAMMARS / "cell_chord_progression.cell").read_text()
    text = f"{sonata}\n{chords}\nsystem concert() {{ }} [ sonata() ] [ chan(2) harmony() ];\n"
    model = api.parse_cell(text, "concert.cell")
    return (lambda: model), (lambda m: len(api.perform(api.cell_world(m, 600.0)).notes()))


PLANT_2D = "set angle = 20; axiom: F; F -> F [ + F ] F [ - F ] [ F ];"
BUSH_3D = "set angle = 22.5; axiom: F; F -> F F - [ - F + F & F ] + [ + F / F ^ F ] \\ [ & F ];"


def _turtle(api, text: str, n: int, repeat: int):
    model = api.load(text)
    word = api.derive(model, n)
    turtle = api.Turtle.for_model(model)
    return (lambda: word), (lambda w: sum(turtle.interpret(w).segment_count for _ in range(repeat)))


@workload("turtle-plant-2d", "turtle.py: the 2-D plant (1.2 M modules) interpreted, twice")
def _turtle2(api):
    return _turtle(api, PLANT_2D, 8, 2)


@workload("turtle-bush-3d", "turtle.py: the 3-D bush interpreted, twice")
def _turtle3(api):
    return _turtle(api, BUSH_3D, 6, 2)


def _ten_minutes(api, minutes: float = 10.0):
    ev = api.events
    beats = int(minutes * 120)
    events: list = [ev.Tempo(0, 120.0), ev.TimeSignature(0, 4, 4)]
    infos = []
    for p in range(4):
        name = f"player{p + 1}"
        infos.append(ev.PlayerInfo(name, p + 1, (0, 40, 32, 73)[p]))
        for i in range(beats * 2):
            events.append(ev.Note(i * 0.5, 0.5, (60, 67, 43, 72)[p] + (i * (p + 2)) % 12, 80 + i % 40,
                                  channel=p + 1, player=name))
    return ev.Performance(tuple(events), title="ten minutes, four players", players=tuple(infos))


def _scratch() -> str:
    """A folder for a run's files, removed when the run ends."""
    folder = tempfile.TemporaryDirectory(prefix="lsys-compare-")
    _SCRATCH.append(folder)
    return folder.name


_SCRATCH: list[tempfile.TemporaryDirectory] = []


@workload("export-midi", "render.py: a ten-minute four-player piece (9 600 notes) written as MIDI, 5 times")
def _midi(api):
    perf = _ten_minutes(api)
    out = _scratch()

    def body(p):
        for k in range(5):
            api.write_midi(p, os.path.join(out, f"{k}.mid"))
        return os.path.getsize(os.path.join(out, "0.mid"))
    return (lambda: perf), body


@workload("export-musicxml", "render.py: a two-minute four-player piece written as MusicXML")
def _xml(api):
    perf = _ten_minutes(api, 2.0)
    out = _scratch()
    return (lambda: perf), (lambda p: api.write_musicxml(p, os.path.join(out, "x.musicxml")) and None)


#: Turtle programs stopped playing their F as notes after dc3e2f3 (a change of behaviour, not of speed).
SILENT_NOW = ("hilbert_11_2.lsys", "turtle_5_1_tree.lsys", "turtle_plant_3d.lsys")
LONGER = {"hierarchical_11_5_5.lsys": 12, "context_11_6_3.lsys": 12}  # as benchmarks/provenance.py


def _compositions(api):
    for path in sorted(GRAMMARS.glob("*.lsys")):
        model = api.load(path)
        if path.name not in SILENT_NOW and type(api.development_for(model)).__name__ == "LSystemComposition":
            yield model, {}
            if path.name in LONGER:
                yield model, {"steps": LONGER[path.name]}


@workload("render-compositions", "provenance.py: every .lsys composition (and two longer) performed with "
          "provenance, 5 times")
def _provenance(api):
    cases = list(_compositions(api))

    def body(_):
        n = 0
        for _ in range(5):
            for model, options in cases:
                n += len(api.perform(api.development_for(model, provenance=True, **options)))
        return n
    return (lambda: None), body


TEN_MINUTES = [("markov_11_5_3.lsys", {"steps": 1200}), ("trio_players_11_6_2.lsys", {"steps": 249}),
               ("rhythm_11_3.lsys", {"beats": 1200}), ("cell_chord_progression.cell", {"beats": 1200})]


@workload("conductor-render", "timing.py: ten-minute pieces (markov, trio, timed rhythm, cell chords) rendered "
          "by the Conductor")
def _conductor(api):
    models = [(api.load(GRAMMARS / name), options) for name, options in TEN_MINUTES]

    def body(ms):
        return [len(api.Conductor(api.development_for(m, **o), snapshots=False).render()) for m, o in ms]
    return (lambda: models), body


@workload("seek", "timing.py: index the four ten-minute pieces and relocate to 20 random points in each")
def _seek(api):
    models = [(api.load(GRAMMARS / name), options) for name, options in TEN_MINUTES]

    def body(ms):
        out = []
        for m, o in ms:
            leaf = api.TDevelopment(api.development_for(m, **o))
            leaf.prepare()
            rng = random.Random(6)
            length = float(leaf.duration_s())
            for _ in range(20):
                leaf.locate(rng.uniform(0, length))
            out.append(len(leaf.seeker.marks))
        return out
    return (lambda: models), body


@workload("evolve-generation", "evolve.py: 16 mutated children of the largest .lsys example developed and "
          "rendered in one process")
def _evolve(api):
    from lsys_studio.evolve import RenderOptions, RenderTask, develop_child, mutate
    from lsys_studio.evolve.population import kind_of

    path = GRAMMARS / "markov_11_5_3.lsys"
    model = api.load(path)
    rng = random.Random(9)
    texts = [mutate(model, rng).text for _ in range(16)]
    tasks = [RenderTask(t, kind_of(model), path.name, str(path.parent)) for t in texts]
    options = RenderOptions(time_limit=30.0, size_limit=200_000)
    return (lambda: tasks), (lambda ts: [(r.ok, r.notes) for r in (develop_child(t, options) for t in ts)])


# ------------------------------------------------------------------ one run, in a child interpreter


def child(name: str, repeat: int = 1) -> None:
    """One run: the body once (``repeat`` 1), or a warm-up body and then the least CPU time of ``repeat``."""
    api = Api()
    setup, body = WORKLOADS[name][1](api)
    state = setup()
    if repeat > 1:
        body(state)
    times = []
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        result = body(state)
        times.append((time.process_time() - c0, time.perf_counter() - w0))
    cpu, wall = min(times)
    print(json.dumps({"cpu": cpu, "wall": wall, "check": repr(result)[:200]}))


def run_once(checkout: Path, name: str, grammars: Path, timeout: float, repeat: int = 1) -> dict:
    env = dict(os.environ, PYTHONPATH=str(checkout), LSYS_BENCH_GRAMMARS=str(grammars), PYTHONHASHSEED="0")
    proc = subprocess.run([sys.executable, __file__, "--child", name, "--repeat", str(repeat)], env=env,
                          capture_output=True, text=True, timeout=timeout * max(1, repeat),
                          cwd=tempfile.gettempdir())
    if proc.returncode != 0:
        raise RuntimeError(f"{name} on {checkout}: exit {proc.returncode}\n{proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def compare(old: Path, new: Path, names: list[str], runs: int, timeout: float, warmup: bool = True,
            repeat: int = 1) -> int:
    grammars = old / "grammars"
    best = f", each the best of {repeat} bodies in one interpreter" if repeat > 1 else ""
    print(f"old: {old}\nnew: {new}\n{runs} pairs each{best}, CPU seconds of the workload body (median), "
          f"ratio new/old pair by pair: median [min-max]")
    print(f"{'workload':22} {'old s':>8} {'new s':>8} {'ratio':>7}  {'spread':13}  verdict")
    slower = 0
    differs: dict[str, tuple[str, str]] = {}
    for name in names:
        if warmup:  # files in the page cache, compiled bytecode
            run_once(old, name, grammars, timeout)
            run_once(new, name, grammars, timeout)
        pairs = []
        for k in range(runs):
            order = (old, new) if k % 2 == 0 else (new, old)
            got = {c: run_once(c, name, grammars, timeout, repeat) for c in order}
            if got[old]["check"] != got[new]["check"]:
                differs[name] = (got[old]["check"], got[new]["check"])
            pairs.append((got[old]["cpu"], got[new]["cpu"]))
        ratios = sorted(n / o for o, n in pairs)
        ratio = statistics.median(ratios)
        noise = (ratios[-1] - ratios[0]) / 2
        verdict = "SLOWER" if ratio > 1.05 and ratios[0] > 1.0 else "ok"
        slower += verdict != "ok"
        print(f"{name:22} {statistics.median(o for o, _ in pairs):8.3f} {statistics.median(n for _, n in pairs):8.3f} "
              f"{ratio:7.3f}  [{ratios[0]:.3f}-{ratios[-1]:.3f}]  {verdict}" + (f" (+-{noise:.3f})" if noise > .05 else ""),
              flush=True)
    for name, (a, b) in differs.items():
        print(f"note: {name} computed different results (a change of behaviour to look at): old {a}, new {b}")
    return 1 if slower else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", nargs="?", type=Path, help="the reference checkout")
    ap.add_argument("new", nargs="?", type=Path, help="the checkout compared with it")
    ap.add_argument("-n", "--runs", type=int, default=5, help="pairs of runs per workload (default 5)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="bodies per run after a warm-up one; the run reports the least CPU time (default 1)")
    ap.add_argument("--only", default="", help="comma-separated workload names (default: all)")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds one run may take")
    ap.add_argument("--no-warmup", action="store_true", help="no warm-up pair before the counted ones")
    ap.add_argument("--list", action="store_true", help="list the workloads")
    ap.add_argument("--child", metavar="WORKLOAD", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.child, max(1, args.repeat))
        return 0
    if args.list:
        for name, (where, _fn) in WORKLOADS.items():
            print(f"{name:22} {where}")
        return 0
    if args.old is None or args.new is None:
        ap.error("give two checkouts (or --list)")
    names = [n for n in args.only.split(",") if n] or list(WORKLOADS)
    unknown = [n for n in names if n not in WORKLOADS]
    if unknown:
        ap.error(f"unknown workload(s): {', '.join(unknown)}")
    return compare(args.old.resolve(), args.new.resolve(), names, args.runs, args.timeout, not args.no_warmup,
                   max(1, args.repeat))


if __name__ == "__main__":
    sys.exit(main())
