"""Provenance benchmark: rendering every ``.lsys`` composition in grammars/ with notes that name their
production, against the same render naming only the derivation step, timed in the same run.

Target: the total with provenance within 1.5x of the total without. Run: ``.venv/bin/python
benchmarks/provenance.py [--repeat N]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from lsys_studio.interpret.composition import LSystemComposition, development_for, perform
from lsys_studio.loader import load

GRAMMARS = Path(__file__).resolve().parents[1] / "grammars"
TARGET_RATIO = 1.5


def best_time(development, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        perform(development)
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15, help="renders per example and mode (the best counts)")
    args = ap.parse_args(argv)
    total_on = total_off = 0.0
    print(f"{'example':34s} {'step only':>10s} {'provenance':>11s} {'ratio':>6s}")
    for path in sorted(GRAMMARS.glob("*.lsys")):
        model = load(path)
        if not isinstance(development_for(model), LSystemComposition):
            continue  # timed systems play through their own development
        on = development_for(model, provenance=True)
        off = development_for(model, provenance=False)
        t_off, t_on = best_time(off, args.repeat), best_time(on, args.repeat)
        total_on += t_on
        total_off += t_off
        print(f"{path.name:34s} {t_off * 1e3:8.2f}ms {t_on * 1e3:9.2f}ms {t_on / t_off:6.2f}")
    ratio = total_on / total_off
    print(f"{'total':34s} {total_off * 1e3:8.2f}ms {total_on * 1e3:9.2f}ms {ratio:6.2f} (target <= {TARGET_RATIO})")
    return 0 if ratio <= TARGET_RATIO else 1


if __name__ == "__main__":
    sys.exit(main())
