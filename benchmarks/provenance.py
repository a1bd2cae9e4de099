"""Provenance benchmark: rendering every ``.lsys`` composition in grammars/ with notes that name their
production, against the same render naming only the derivation step, timed in the same run; the
hierarchical and music-context examples also played longer (more steps), so their times are not noise.

Target: for each kind (discrete, hierarchical, music context) the total with provenance within 1.5x of
the total without. Run: ``.venv/bin/python benchmarks/provenance.py [--repeat N]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from lsys_studio.interpret.lsystem_music import LSystemComposition
from lsys_studio.interpret.select import development_for, perform
from lsys_studio.lang.loader import load

GRAMMARS = Path(__file__).resolve().parents[1] / "grammars"
TARGET_RATIO = 1.5
LONGER = {"hierarchical_11_5_5.lsys": 12, "context_11_6_3.lsys": 12}  # also played with this many steps


def best_time(development, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        perform(development)
        best = min(best, time.perf_counter() - t0)
    return best


def kind(model) -> str:
    return "hierarchical" if model.is_hierarchical else "music context" if model.has_music_context else "discrete"


def cases():
    """(label, model, options) for each composition played."""
    for path in sorted(GRAMMARS.glob("*.lsys")):
        model = load(path)
        if not isinstance(development_for(model), LSystemComposition):
            continue  # timed systems play through their own development
        yield path.name, model, {}
        if path.name in LONGER:
            yield f"{path.name} ({LONGER[path.name]} steps)", model, {"steps": LONGER[path.name]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15, help="renders per example and mode (the best counts)")
    args = ap.parse_args(argv)
    totals: dict[str, list[float]] = {}  # kind -> [without, with]
    print(f"{'example':44s} {'kind':13s} {'step only':>10s} {'provenance':>11s} {'ratio':>6s}")
    for label, model, options in cases():
        on = development_for(model, provenance=True, **options)
        off = development_for(model, provenance=False, **options)
        t_off, t_on = best_time(off, args.repeat), best_time(on, args.repeat)
        sums = totals.setdefault(kind(model), [0.0, 0.0])
        sums[0] += t_off
        sums[1] += t_on
        print(f"{label:44s} {kind(model):13s} {t_off * 1e3:8.2f}ms {t_on * 1e3:9.2f}ms {t_on / t_off:6.2f}")
    worst = 0.0
    for name, (t_off, t_on) in totals.items():
        worst = max(worst, t_on / t_off)
        print(f"{'total':44s} {name:13s} {t_off * 1e3:8.2f}ms {t_on * 1e3:9.2f}ms {t_on / t_off:6.2f}")
    print(f"worst kind's ratio {worst:.2f} (target <= {TARGET_RATIO})")
    return 0 if worst <= TARGET_RATIO else 1


if __name__ == "__main__":
    sys.exit(main())
