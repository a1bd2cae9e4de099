"""Evolution benchmark (issue 9).

1. One generation: 16 mutated children of the sonata (``grammars/cell_sonata.cell``; without a cell engine
   that plays it, the largest ``grammars/*.lsys`` example and a heavier one) developed and
   rendered (music and form), first in one process (the reference), then in the worker pool with one worker
   and with all cores. Target: under 5 s on this machine's cores. Prints the pool's speed-up over one process.
2. ``--mutations N`` (default 10 000): N random mutations of every example program, each developed in the
   pool; every one must parse and develop, or be dropped at the time or size limit (or by an arithmetic
   error) with its reason.

Run: ``.venv/bin/python benchmarks/evolve.py [--quick] [--mutations N]``.
"""

from __future__ import annotations

import argparse
import os
import random
import sys
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

from lsys_studio.errors import UsageError
from lsys_studio.evolve import RenderOptions, RenderPool, RenderTask, develop_child, mutate
from lsys_studio.evolve.population import genotype_text, kind_of
from lsys_studio.interpret.select import development_for
from lsys_studio.lang.loader import load

GENERATION_TARGET_S = 5.0
ROOT = Path(__file__).resolve().parents[1]
GRAMMARS = ROOT / "grammars"
OPTIONS = RenderOptions(time_limit=5.0, size_limit=200_000)
DROPS = ("time limit: ", "size limit: ", "evaluation error: ")


def _task(text: str, kind: str, path: Path) -> RenderTask:
    return RenderTask(text, kind, path.name, str(path.parent))


def _size(path: Path, model, steps: int | None) -> int:
    """How much a program grows: modules in its last word plus notes played (deterministic, unlike a time)."""
    r = develop_child(_task(genotype_text(model), kind_of(model), path), replace(OPTIONS, steps=steps))
    return r.word_length + r.notes if r.ok else -1


def germinals() -> list[tuple[Path, object, int | None, str]]:
    """The sonata (else the largest .lsys example: most modules and notes); then, to show the pool's speed-up
    on real work, the largest example with two more derivation steps."""
    out = []
    sonatas = sorted(GRAMMARS.glob("*sonata*.cell"))
    if sonatas:
        sonata = load(sonatas[0])
        try:
            development_for(sonata)
        except UsageError:
            pass
        else:
            out.append((sonatas[0], sonata, None, "the sonata (thesis Figure 11-10)"))
    models = {p: load(p) for p in sorted(GRAMMARS.glob("*.lsys"))}
    if not out:
        own = {p: _size(p, m, None) for p, m in models.items()}
        why = "no *sonata*.cell yet" if not sonatas else "the cell engine cannot play the sonata yet"
        a = max(own, key=own.get)
        out.append((a, models[a], None, f"the largest .lsys example ({why})"))
    steps = {p: int(m.settings_dict.get("steps", 1)) + 2 for p, m in models.items()}
    more = {p: _size(p, m, steps[p]) for p, m in models.items()}
    b = max(more, key=more.get)
    out.append((b, models[b], steps[b], f"a heavier generation, to see the pool's speed-up on real work: the "
                                        f"largest .lsys example at {steps[b]} steps"))
    return out


def bench_generation(path: Path, model, steps: int | None, why: str, children: int) -> bool:
    options = replace(OPTIONS, steps=steps)
    rng = random.Random(9)
    kind = kind_of(model)
    tasks = [_task(mutate(model, rng).text, kind, path) for _ in range(children)]
    load_avg = os.getloadavg()[0]
    print(f"generation of {children} children of {path.name}: {why}; {os.cpu_count()} cores, load average "
          f"{load_avg:.1f} at the start (other processes compete for the cores when it exceeds 0)")

    t = time.perf_counter()
    one = [develop_child(task, options) for task in tasks]
    reference = time.perf_counter() - t
    print(f"  one process (reference):     {reference:7.3f} s")
    results = {}
    for workers in (1, os.cpu_count() or 1):
        t = time.perf_counter()
        with RenderPool(workers) as pool:
            pool.map(tasks[:workers], options)  # start and warm the workers, as an evolution session does
            ready = time.perf_counter() - t
            t = time.perf_counter()
            out = pool.map(tasks, options)
            results[workers] = time.perf_counter() - t
        differ = sum(a.ok != b.ok for a, b in zip(out, one, strict=True))
        if differ:  # only a child near the time limit can come out differently, when the cores are busy
            print(f"  ({differ} child(ren) kept or dropped differently from the one-process run: time limit)")
        print(f"  pool of {workers} worker(s):        {results[workers]:7.3f} s   speed-up x{reference / results[workers]:.2f}"
              f"   (starting the pool took {ready:.2f} s, once per session)")
    kept = sum(r.ok for r in one)
    notes = sum(r.notes for r in one)
    print(f"  the children's own development times add up to {sum(r.seconds for r in one):.3f} s")
    print(f"  {kept}/{children} kept, {notes} notes in all; drops: "
          + ("; ".join(sorted({r.reason.split(':')[0] for r in one if not r.ok})) or "none"))
    best = results[max(results)]
    ok = best < GENERATION_TARGET_S
    print(f"  all cores: {best:.3f} s {'<' if ok else '>='} target {GENERATION_TARGET_S:g} s: "
          f"{'PASS' if ok else 'FAIL'}")
    return ok


def bench_mutations(n: int, batch: int = 64) -> bool:
    paths = sorted(GRAMMARS.glob("*.lsys")) + sorted(GRAMMARS.glob("*.cell")) + \
        sorted((ROOT / "tests" / "evolve" / "programs").glob("*.cell"))
    parents = [load(p) for p in paths]
    options = RenderOptions(time_limit=1.0, size_limit=50_000)
    rng = random.Random(10_000)
    outcome: Counter = Counter()
    bad: list[str] = []
    t = time.perf_counter()
    mutating = 0.0
    with RenderPool() as pool:
        for start in range(0, n, batch):
            m0 = time.perf_counter()
            tasks = []
            for i in range(start, min(n, start + batch)):
                parent, path = parents[i % len(parents)], paths[i % len(paths)]
                child = mutate(parent, rng)
                if genotype_text(child.model) != child.text:
                    bad.append(f"{path.name}: round trip changed the text")
                tasks.append(_task(child.text, kind_of(parent), path))
            mutating += time.perf_counter() - m0
            for task, r in zip(tasks, pool.map(tasks, options), strict=True):
                if r.ok:
                    outcome["developed"] += 1
                elif r.reason.startswith(DROPS):
                    outcome[r.reason.split(":")[0]] += 1
                else:
                    bad.append(f"{task.name}: {r.reason}")
    total = time.perf_counter() - t
    print(f"{n} random mutations of {len(paths)} example programs in {total:.1f} s "
          f"({mutating:.1f} s mutating in this process, the rest developing in the pool):")
    for key, count in outcome.most_common():
        print(f"  {key:18s} {count:6d}  ({100 * count / n:.2f} %)")
    for line in bad[:10]:
        print(f"  FAILED {line}")
    print(f"  every mutant parsed, printed back the same, and developed or was dropped with a reason: "
          f"{'PASS' if not bad else f'FAIL ({len(bad)})'}")
    return not bad


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1 000 mutations instead of 10 000")
    ap.add_argument("--mutations", type=int, default=None, help="how many random mutations (default 10 000)")
    ap.add_argument("--children", type=int, default=16)
    args = ap.parse_args(argv)
    ok = True
    for path, model, steps, why in germinals():
        ok = bench_generation(path, model, steps, why, args.children) and ok
    n = args.mutations if args.mutations is not None else (1000 if args.quick else 10_000)
    if n:
        ok = bench_mutations(n) and ok
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
