"""Derivation speed: modules produced per second, beside references timed in the same run.

Workloads (issue 2): a D0L algae system grown past a million modules (reference: a
``str.join`` over a dict, the fastest plain-Python D0L step); a parametric system with brackets
and conditions; a bracket-aware context-sensitive system. The last two are compared with a plain
pure-Python interpreter that walks the expression trees (below), as a straightforward
implementation would. Also: the peak memory of a 10-million-module word, in a fresh process.

Run: ``python benchmarks/derive.py`` (``--quick`` for a smaller run).
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lsys_studio.develop.engines import compile_model
from lsys_studio.lang import evaluate, parse_lsys  # noqa: E402

ALGAE = "axiom: A; A -> A B; B -> A;"

PARAMETRIC = """
axiom: A(0);
A(t) : t < DEPTH -> B(t) [ + C(t) A(t+1) ] [ - A(t+1) ];
A(t) : t >= DEPTH -> C(t);
B(x) : x < 1000 -> B(x*0.99);
C(x) -> C(x+1);
"""

CONTEXT = """
ignore + -;
axiom: AXIOM;
B < A -> B;
B > A -> C;
C -> A;
"""


# ------------------------------------------------------------------ the plain reference interpreter

def reference_step(model, word, strategy_first=True):
    """One parallel step on a list of (name, params) pairs: tree-walking evaluation, linear search."""
    ignore = set(model.ignore)
    out = []
    n = len(word)
    for i, (name, params) in enumerate(word):
        chosen = None
        for prod in model.productions:
            if prod.strict.name != name or prod.strict.arity != (len(params) if params else 0):
                continue
            env = {}
            if prod.strict.params:
                env.update(zip(prod.strict.params, params, strict=True))
            ok = True
            if prod.left:  # walk left, skipping branches and ignored symbols
                j, k = i - 1, len(prod.left) - 1
                while k >= 0:
                    if j < 0:
                        ok = False
                        break
                    nm = word[j][0]
                    if nm in ignore or nm == "[":
                        j -= 1
                        continue
                    if nm == "]":
                        depth = 1
                        j -= 1
                        while j >= 0 and depth:
                            depth += {"]": 1, "[": -1}.get(word[j][0], 0)
                            j -= 1
                        continue
                    if nm != prod.left[k].name:
                        ok = False
                        break
                    k -= 1
                    j -= 1
            if ok and prod.right:
                j = i + 1
                for pat in prod.right:
                    while j < n and (word[j][0] in ignore or word[j][0] == "["):
                        if word[j][0] == "[":
                            depth = 1
                            j += 1
                            while j < n and depth:
                                depth += {"[": 1, "]": -1}.get(word[j][0], 0)
                                j += 1
                        else:
                            j += 1
                    if j >= n or word[j][0] != pat.name:
                        ok = False
                        break
                    j += 1
            if not ok:
                continue
            if prod.condition is not None and not evaluate(prod.condition, env):
                continue
            chosen = prod
            break
        if chosen is None:
            out.append((name, params))
            continue
        for t in chosen.successor:
            out.append((t.name, tuple(float(evaluate(a, env)) for a in t.args) if t.args is not None else None))
    return out


def reference_derive(model, n):
    word = [(m.name, tuple(float(evaluate(a, {})) for a in m.args) if m.args is not None else None)
            for m in model.axiom]
    produced = 0
    for _ in range(n):
        word = reference_step(model, word)
        produced += len(word)
    return word, produced


def join_baseline(n):
    table = {"A": "AB", "B": "A"}
    s = "A"
    produced = 0
    for _ in range(n):
        s = "".join([table[c] for c in s])
        produced += len(s)
    return s, produced


# ------------------------------------------------------------------ measurement

_compiled: dict[int, object] = {}


def best_of(fn, repeat):
    best, result = float("inf"), None
    fn()  # warm up: compile, first-call costs
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def ours(model, n):
    if id(model) not in _compiled:  # compile once (not in the timing)
        _compiled[id(model)] = compile_model(model, size_limit=50_000_000)
    compiled = _compiled[id(model)]
    produced = 0
    word = None
    for k, word in enumerate(compiled.derivation(n)):
        if k:
            produced += len(word)
    return word, produced


def _peak_rss_mib(code: str) -> list[str]:
    """Run ``code`` in a fresh interpreter; its output followed by its peak RSS in KiB.

    The peak is the process's own VmHWM: getrusage's ru_maxrss survives fork and exec on Linux, so a
    child of this (by then large) benchmark would report at least the parent's size."""
    root = str(Path(__file__).resolve().parents[1])
    prog = f"import sys\nsys.path.insert(0, {root!r})\n{code}\n" \
           "print(next(line.split()[1] for line in open('/proc/self/status') if line.startswith('VmHWM')))"
    return subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, check=True).stdout.split()


def memory_of_ten_million() -> tuple[int, float]:
    """Modules in mu_34 of the algae system (> 10 million) and its peak memory above a bare import."""
    out = _peak_rss_mib("from lsys_studio.lang import parse_lsys\nfrom lsys_studio.develop.engines import derive\n"
                        "w = derive(parse_lsys('axiom: A; A -> A B; B -> A;'), 34, size_limit=20_000_000)\n"
                        "print(len(w))")
    base = _peak_rss_mib("import lsys_studio.lang")
    return int(out[0]), (int(out[1]) - int(base[0])) / 1024.0


def memory_of_ten_million_parametric() -> tuple[int, float]:
    """The same for a parametric word: every module carries its own parameter tuple."""
    out = _peak_rss_mib("from lsys_studio.lang import parse_lsys\nfrom lsys_studio.develop.engines import derive\n"
                        "w = derive(parse_lsys('axiom: F(1) F(1) F(1) F(1) F(1); F(x) -> F(x) F(x + 1);'),"
                        " 21, size_limit=20_000_000)\nprint(len(w))")
    base = _peak_rss_mib("import lsys_studio.lang")
    return int(out[0]), (int(out[1]) - int(base[0])) / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    repeat = 1 if args.quick else 3
    rows = []

    n_algae = 24 if args.quick else 30
    algae = parse_lsys(ALGAE)
    t_ours, (w, produced) = best_of(lambda: ours(algae, n_algae), repeat)
    t_ref, (_, produced_ref) = best_of(lambda: join_baseline(n_algae), repeat)
    assert produced == produced_ref
    rows.append(("D0L algae", len(w), produced / t_ours, produced_ref / t_ref, "str.join over a dict", 1.0))

    depth = 10 if args.quick else 13
    par = parse_lsys(PARAMETRIC.replace("DEPTH", str(depth)))
    steps = depth + 6
    t_ours, (w, produced) = best_of(lambda: ours(par, steps), repeat)
    t_ref, (wr, produced_ref) = best_of(lambda: reference_derive(par, steps), 1)
    assert produced == produced_ref and len(w) == len(wr)
    rows.append(("parametric + brackets + conditions", len(w), produced / t_ours, produced_ref / t_ref,
                 "plain tree-walking interpreter", 5.0))

    unit = "B A [ + A A ] A [ - A [ A ] ] A A "
    reps = 3000 if args.quick else 20000
    ctx = parse_lsys(CONTEXT.replace("AXIOM", unit * reps))
    steps = 4
    t_ours, (w, produced) = best_of(lambda: ours(ctx, steps), repeat)
    t_ref, (wr, produced_ref) = best_of(lambda: reference_derive(ctx, steps), 1)
    assert [m.name for m in w] == [m[0] for m in wr]
    rows.append(("context-sensitive, bracket-aware", len(w), produced / t_ours, produced_ref / t_ref,
                 "plain tree-walking interpreter", 5.0))

    print(f"{'workload':36} {'final size':>11} {'ours mod/s':>12} {'ref mod/s':>12} {'ratio':>7} {'target':>7}  reference")
    for name, size, ours_rate, ref_rate, ref_name, target in rows:
        ratio = ours_rate / ref_rate
        print(f"{name:36} {size:>11,} {ours_rate:>12,.0f} {ref_rate:>12,.0f} {ratio:>6.1f}x {target:>6.1f}x  {ref_name}"
              f"{'' if ratio >= target else '   BELOW TARGET'}")
    if not args.quick:
        size, mib = memory_of_ten_million()
        print(f"memory: a {size:,}-module D0L word costs {mib:,.0f} MiB of peak RSS above the interpreter "
              f"(target < 1024 MiB)")
        size, mib = memory_of_ten_million_parametric()
        print(f"memory: a {size:,}-module parametric word costs {mib:,.0f} MiB of peak RSS above the interpreter")
    print(f"(peak RSS of this run: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:,.0f} MiB)")


if __name__ == "__main__":
    main()
