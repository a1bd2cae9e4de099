"""1 000 random mutations of the example programs all parse (and print back unchanged) and develop, or are
dropped at the time or size limit, or by an arithmetic error while developing, always with the reason.
(``benchmarks/evolve.py --mutations 10000`` runs the full 10 000.)"""

from __future__ import annotations

import random
from collections import Counter

from lsys_studio.evolve import RenderOptions, RenderPool, RenderTask, mutate
from lsys_studio.evolve.population import genotype_text, kind_of
from lsys_studio.lang.loader import load

DROPS = ("time limit: ", "size limit: ", "evaluation error: ")


def test_a_thousand_random_mutations_parse_and_develop_or_are_dropped_with_a_reason(helpers):
    paths = sorted(helpers.grammars.glob("*.lsys")) + sorted(helpers.grammars.glob("*.cell")) + \
        sorted(helpers.programs.glob("*.cell"))
    parents = [load(p) for p in paths]
    options = RenderOptions(time_limit=0.5, size_limit=20_000, beats=8.0)  # 8 beats of each piece
    rng = random.Random(2024)
    outcome: Counter = Counter()
    tasks = []
    for i in range(1000):
        parent, path = parents[i % len(parents)], paths[i % len(paths)]
        child = mutate(parent, rng)
        assert child.text != genotype_text(parent)
        assert genotype_text(child.model) == child.text  # printed, parsed back, printed the same
        tasks.append(RenderTask(child.text, kind_of(parent), path.name, str(path.parent)))
    with RenderPool(2) as pool:
        results = pool.map(tasks, options)
    for task, r in zip(tasks, results, strict=True):
        if r.ok:
            outcome["ok"] += 1
        else:
            assert r.reason.startswith(DROPS), f"{task.name}: {r.reason}\n{task.text}"
            outcome[r.reason.split(":")[0]] += 1
    print(dict(outcome))
    assert outcome["ok"] > 800 and outcome["evaluation error"] < 60
