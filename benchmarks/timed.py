"""Timed L-systems and Markov learning: speed beside references measured in the same run.

1. Sampling a timed system of 10 000 live modules at 25 frames per second (the thesis's animation case,
   8.6): each frame advances the incremental development (8.5.2) and evaluates every module's
   development function (the parameters interpretation sees). Reference: real time at the system's
   tempo (the criterion is >= 50x faster than real time), and the derivation function D computed from
   the axiom for the same frame, as a sampler without forward development would have to.
2. Learning an order-2 Markov model from 100 chorales of music21's corpus (criterion: under a minute).
   Reference: music21 parsing the same files alone.

Run: ``python benchmarks/timed.py`` (``--quick`` for a smaller run).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lsys_studio.develop.engines import timed_system
from lsys_studio.lang import parse_lsys  # noqa: E402

# 10 000 voices; each module is a note whose length (WN, HN, QN or EN) comes from its parameter, so the
# lives are staggered and rewrites happen all the time: a dense texture, not a metronome.
VOICES = 10_000
LENGTHS = (4.0, 2.0, 1.0, 0.5)
PROGRAM = """\
set bpm = 120;
axiom: {axiom};
(N(p, d), 4) : d > 0.75 -> (N(p + 1, d / 2), 4 - d / 2);
(N(p, d), 4) : d <= 0.75 -> (N(p - 3, 4), 0);
g_N(p, d, age, T) = 0.5 + 0.5 * age / T;
"""


def system(voices: int):
    mods = []
    for k in range(voices):
        d = LENGTHS[k % 4]
        offset = (k % 97) / 97 * d  # already part-way through its note
        mods.append(f"(N({k % 12}, {d!r}), {4 - d + offset!r})")
    return timed_system(parse_lsys(PROGRAM.format(axiom=" ".join(mods))), size_limit=10 * voices)


def _sample(ts, frames: int, beats_per_frame: float):
    state = ts.state()
    state.record_births = False
    rewrites = 0
    t0, c0 = time.perf_counter(), time.process_time()
    for f in range(1, frames + 1):
        t = f * beats_per_frame
        rewrites += 0 if state.next_change >= t else 1
        state.advance(t)
        state.developed()
    return time.perf_counter() - t0, time.process_time() - c0, rewrites, len(state)


def bench_sampling(voices: int, seconds: float, repeats: int = 3) -> float:
    ts = system(voices)
    bpm = 120.0
    beats_per_frame = bpm / 60 / 25
    frames = int(seconds * 25)
    runs = [_sample(ts, frames, beats_per_frame) for _ in range(repeats)]
    wall = min(r[0] for r in runs)
    cpu = min(r[1] for r in runs)
    rewrites, live = runs[0][2], runs[0][3]
    ratio = seconds / wall
    print(f"timed sampling: {live:,} live modules, {frames} frames at 25 fps = {seconds:g} s of music at {bpm:g} bpm "
          f"({frames * beats_per_frame:g} beats; {rewrites} frames with rewrites); best of {repeats} runs")
    print(f"  incremental + development functions: {wall:.3f} s wall ({cpu:.3f} s CPU), {wall / frames * 1e3:.3f} ms "
          f"per frame -> {ratio:.1f}x faster than real time by the wall clock, {seconds / cpu:.1f}x by CPU time "
          f"(criterion >= 50x: {'met' if ratio >= 50 else 'NOT met'}; the machine is shared, see os.getloadavg "
          f"{', '.join(f'{x:.1f}' for x in os.getloadavg())})")
    sample = [frames // 3, frames // 2, frames]
    t1 = time.perf_counter()
    for f in sample:
        ts.word_at(f * beats_per_frame)
    d_frame = (time.perf_counter() - t1) / len(sample)
    print(f"  reference, D(axiom, t) recomputed for a frame: {d_frame * 1e3:.1f} ms per frame "
          f"({d_frame / (wall / frames):.0f}x the incremental frame; grows with t)")
    return ratio


def bench_markov(pieces: int) -> float:
    from music21 import corpus

    from lsys_studio.music.markov import learn

    paths = [p for p in corpus.getComposer("bach") if str(p).endswith(".mxl")][:pieces]
    t1 = time.perf_counter()
    model = learn([str(p) for p in paths], 2, part=1)
    wall = time.perf_counter() - t1
    t0 = time.perf_counter()
    for p in paths:
        corpus.parse(p)
    parse = time.perf_counter() - t0
    t2 = time.perf_counter()
    text = model.to_lsys()
    write = time.perf_counter() - t2
    print(f"markov: order 2 from {len(paths)} chorales (first part): {model.notes:,} notes, {len(model.contexts()):,} "
          f"contexts, {len(text.splitlines()):,} program lines")
    print(f"  learn (parse + count) {wall:.2f} s (criterion < 60 s: {'met' if wall < 60 else 'NOT met'}); "
          f"write program {write:.2f} s")
    print(f"  reference, music21 parsing the same files again (its cache now warm): {parse:.2f} s "
          f"(learning took {wall / parse:.2f}x that)")
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    bench_sampling(VOICES, 10.0 if args.quick else 60.0)
    bench_markov(20 if args.quick else 100)


if __name__ == "__main__":
    main()
