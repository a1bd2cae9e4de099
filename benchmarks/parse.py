"""Parsing speed (issue 13 target 3): ``parse_lsys`` beside lark's path (``parse_lsys_lark``), same run.

Workloads: a 1 MB axiom; 1 000, 5 000 and 20 000 productions ``Pk(x) : x < k -> Pk(x+1) [ + F(x) ] Q(x*2);``
(the names declared by a ``module`` statement); a 1 MB program (20 000 productions) with one ';' left off
(time to the located error); and the program ``markov learn`` writes from 60 Bach chorales (music21's
corpus; about 2 000 lines), when music21 is installed. Both paths share preprocessing and the model
builder; they differ in how the text becomes a tree. Targets: at least 1 MB/s, and linear: the time per
KB at 20 000 productions within 1.5x of that at 1 000.

Times are CPU seconds of this process (best of ``--repeat``), so other work on a shared machine counts less.
Every row parses from nothing; the re-check row (a keystroke in the 5 000-production program) parses the
text after the keystroke once its version before was parsed, as the studio does.
Run: ``python benchmarks/parse.py`` (``--quick``: smaller sizes and no lark on the largest).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lsys_studio.errors import SourceError  # noqa: E402
from lsys_studio.lang import lsys_parser  # noqa: E402
from lsys_studio.lang.lsys_parser import parse_lsys, parse_lsys_lark  # noqa: E402


def productions(n: int, missing_semicolon_at: int | None = None) -> str:
    lines = ["module " + ", ".join(f"P{k}" for k in range(n)) + ";", "axiom: P0(0);"]
    for k in range(n):
        end = "" if k == missing_semicolon_at else ";"
        lines.append(f"P{k}(x) : x < {k} -> P{k}(x+1) [ + F(x) ] Q(x*2){end}")
    return "\n".join(lines) + "\n"


def axiom(size: int) -> str:
    unit = "F(1) [ + F(2) G ] - A(3, 4) "
    n = size // len(unit) + 1
    rows = [unit * min(40, n - i) for i in range(0, n, 40)]
    return "axiom: " + "\n".join(rows) + ";\n"


def markov_program(pieces: int = 60) -> str | None:
    try:
        from music21 import corpus
    except ImportError:
        return None
    from lsys_studio.music.markov import learn

    paths = [p for p in corpus.getComposer("bach") if str(p).endswith(".mxl")][:pieces]
    return learn([str(p) for p in paths], 2, part=1).to_lsys()


def cpu(fn, text: str, repeat: int, fresh: bool = True) -> tuple[float, str]:
    """Best CPU time of ``repeat`` runs, and what came out (ok, or the first line of the error). ``fresh``:
    each run parses from nothing (what the file's last parse left for the next is forgotten first)."""
    best, what = float("inf"), ""
    for _ in range(repeat):
        if fresh:
            lsys_parser._LAST.clear()
        t0 = time.process_time()
        try:
            fn(text, "bench.lsys")
            what = "ok"
        except SourceError as err:
            what = str(err).splitlines()[0]
        best = min(best, time.process_time() - t0)
    return best, what


def row(label: str, text: str, repeat: int, lark: bool) -> float:
    kb = len(text.encode()) / 1024
    fast, got = cpu(parse_lsys, text, repeat)
    line = f"{label:<34} {kb:8.0f} KB  fast {fast:7.3f} s  {kb / fast:8.0f} KB/s"
    if lark:
        ref, ref_got = cpu(parse_lsys_lark, text, 1)
        line += f"   lark {ref:7.2f} s  {kb / ref:6.0f} KB/s   fast/lark {ref / fast:6.1f}x"
        if ref_got != got:
            line += f"   RESULTS DIFFER: {got!r} vs {ref_got!r}"
    print(line + ("" if got == "ok" else f"   -> {got}"), flush=True)
    return fast / kb


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller workloads, lark only on the small ones")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-markov", action="store_true", help="skip the learned Markov program")
    args = ap.parse_args()
    big = 300_000 if args.quick else 1_000_000
    sizes = (1000, 5000, 6000 if args.quick else 20_000)
    print(f"parse_lsys (fast parser) beside parse_lsys_lark (lark, the path before), CPU s, best of {args.repeat}")
    row(f"axiom of {big // 1000} KB", axiom(big), args.repeat, True)
    per_kb = {}
    for n in sizes:
        per_kb[n] = row(f"{n:,} productions", productions(n), args.repeat, not (args.quick and n > 5000))
    n = sizes[-1]
    row(f"{n:,} productions, one ';' missing", productions(n, missing_semicolon_at=n // 2), args.repeat, True)
    if not args.no_markov:
        text = markov_program()
        if text is None:
            print("Markov program: music21 is not installed; row skipped")
        else:
            row(f"Markov, 60 chorales ({len(text.splitlines()):,} lines)", text, args.repeat, True)
    n = sizes[1]
    text = productions(n)
    edited = text.replace("P17(x) : x < 17", "P17(x) : x < 18", 1)
    fresh, _ = cpu(parse_lsys, edited, args.repeat)
    again = float("inf")
    for _ in range(args.repeat):  # the studio's re-check after a keystroke: the file's last parse reused
        lsys_parser._LAST.clear()
        parse_lsys(text, "bench.lsys")
        again = min(again, cpu(parse_lsys, edited, 1, fresh=False)[0])
    print(f"{n:,} productions, one keystroke re-checked: {again:.3f} s (a fresh parse of the same text "
          f"{fresh:.3f} s, {fresh / again:.1f}x)")
    ratio = per_kb[sizes[-1]] / per_kb[sizes[0]]
    print(f"linearity: time per KB at {sizes[-1]:,} productions / at {sizes[0]:,} = {ratio:.2f} "
          f"(target <= 1.5: {'met' if ratio <= 1.5 else 'NOT met'})")


if __name__ == "__main__":
    main()
