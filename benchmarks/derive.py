"""Derivation speed: modules produced per second, beside references timed in the same run.

* D0L algae grown past a million modules; reference: a ``str.join`` over a dict, the fastest plain-Python
  D0L step (target: 100x).
* Parametric workloads of 10 000+ modules (issue 13): the issue's 1 000 branches ``[ B(1) C(i)... ]``
  (21 000 modules, ``C(x) -> C(x+1); B(x) -> B(x*0.99);``, 100 steps), a bracketed context-sensitive one, a
  stochastic one and a growing one with conditions. Reference: the plain loop a user would write (a list of
  ``(symbol, params)`` tuples, the rules as lambdas in a dict; target 10x), and lindenmayer.js 1.5.4 on
  node, installed with npm into a temporary folder (target 2x; the column is skipped, and says why, when
  node or npm is missing or the install fails).
* ``derive(n)`` called again on an unchanged model (the axiom word is not rebuilt).
* The peak memory (the child's own VmHWM) of a 10-million-module D0L word and of a 10-million-module
  parametric word with one parameter a module (target < 300 MB).

Rates are modules per CPU second (best of 3), on every side: the machine may be shared.
Run: ``python benchmarks/derive.py`` (``--quick`` for a smaller run, ``--no-node`` to skip lindenmayer.js).
"""

from __future__ import annotations

import argparse
import json
import random
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lsys_studio.develop.engines import compile_model  # noqa: E402
from lsys_studio.lang import parse_lsys  # noqa: E402

ALGAE = "axiom: A; A -> A B; B -> A;"


# ------------------------------------------------------------------ workloads (ours, plain Python, JS)

def issue_axiom(branches: int) -> list[tuple[str, tuple | None]]:
    out: list[tuple[str, tuple | None]] = []
    for _ in range(branches):
        out += [("[", None), ("B", (1.0,))] + [("C", (float(i),)) for i in range(19)] + [("]", None)]
    return out


CTX_UNIT = [("B", 1), ("A", 1), ("[", None), ("+", None), ("A", 2), ("B", 3), ("]", None), ("A", 4), ("[", None),
            ("-", None), ("A", 1), ("[", None), ("A", 4), ("]", None), ("]", None), ("A", 5), ("B", 2)]


def ctx_axiom(units: int) -> list[tuple[str, tuple | None]]:
    return [(s, None if v is None else (float(v + k % 7),)) for k in range(units) for s, v in CTX_UNIT]


def sto_axiom(units: int) -> list[tuple[str, tuple | None]]:
    out: list[tuple[str, tuple | None]] = []
    for k in range(units):
        out += [("A", (float(k % 10),)), ("[", None), ("B", (1.0,)), ("]", None)]
    return out


def program_text(axiom: list[tuple[str, tuple | None]], rules: str, head: str = "") -> str:
    def text(s, p):
        return s if p is None else f"{s}({', '.join(repr(v) for v in p)})"
    return f"{head}axiom: {' '.join(text(s, p) for s, p in axiom)};\n{rules}"


ISSUE_RULES = "C(x) -> C(x+1);\nB(x) -> B(x*0.99);\n"
CTX_RULES = "B(a) < A(x) -> A(x + 1);\nB(y) > A(x) -> B(y * 0.5);\n"  # bracket-aware, + - ignored
STO_RULES = "A(x) -> A(x + 1) : 0.5;\nA(x) -> A(x * 0.5) : 0.5;\nB(x) -> B(x + 1);\n"
GROW_RULES = ("A(t) : t < 12 -> B(t) [ + C(t) A(t+1) ] [ - A(t+1) ];\nA(t) : t >= 12 -> C(t);\n"
              "B(x) : x < 1000 -> B(x*0.99);\nC(x) -> C(x+1);\n")


def plain_step(word, rules):
    """The plain loop: each module's rule (a lambda of its parameters) gives its successor or None."""
    out = []
    app, ext = out.append, out.extend
    for name, p in word:
        r = rules.get(name)
        s = r(*p) if r is not None else None
        if s is None:
            app((name, p))
        else:
            ext(s)
    return out


PLAIN_ISSUE = {"C": lambda x: [("C", (x + 1,))], "B": lambda x: [("B", (x * 0.99,))]}
PLAIN_STO = {"A": lambda x: [("A", (x + 1,))] if random.random() < 0.5 else [("A", (x * 0.5,))],
             "B": lambda x: [("B", (x + 1,))]}
_B = ("[", None), ("]", None)
PLAIN_GROW = {
    "A": lambda t: ([("B", (t,)), ("[", None), ("+", None), ("C", (t,)), ("A", (t + 1,)), ("]", None), ("[", None),
                     ("-", None), ("A", (t + 1,)), ("]", None)] if t < 12 else [("C", (t,))]),
    "B": lambda x: [("B", (x * 0.99,))] if x < 1000 else None,
    "C": lambda x: [("C", (x + 1,))],
}


def plain_context_step(word, ignore=frozenset("+-")):
    """The plain loop for ``B < A -> ...; B > A -> ...``: brackets matched with a stack, then each module
    looks left (skipping ignored symbols, stepping out of a branch, jumping over closed ones) or right."""
    n = len(word)
    match = [-1] * n
    stack = []
    for i, (s, _) in enumerate(word):
        if s == "[":
            stack.append(i)
        elif s == "]":
            j = stack.pop()
            match[i], match[j] = j, i

    def left(i):
        j = i - 1
        while j >= 0:
            s = word[j][0]
            if s == "]":
                j = match[j] - 1
            elif s == "[" or s in ignore:
                j -= 1
            else:
                return s
        return None

    def right(i):
        j = i + 1
        while j < n:
            s = word[j][0]
            if s == "[":
                j = match[j] + 1
            elif s in ignore:
                j += 1
            elif s == "]":
                return None
            else:
                return s
        return None

    out = []
    app = out.append
    for i, (s, p) in enumerate(word):
        if s == "A" and left(i) == "B":
            app(("A", (p[0] + 1,)))
        elif s == "B" and right(i) == "A":
            app(("B", (p[0] * 0.5,)))
        else:
            app((s, p))
    return out


def plain_derive(axiom, steps, step):
    word, produced = axiom, 0
    for _ in range(steps):
        word = step(word)
        produced += len(word)
    return word, produced


# ------------------------------------------------------------------ lindenmayer.js

JS = r"""
const LSystem = require('lindenmayer');
const [kind, size, steps] = [process.argv[2], +process.argv[3], +process.argv[4]];
const P = (symbol, x) => ({symbol, x});
let axiom = [], productions = {};
if (kind === 'issue') {
  for (let b = 0; b < size; b++) {
    axiom.push(P('['), P('B', 1)); for (let i = 0; i < 19; i++) axiom.push(P('C', i)); axiom.push(P(']'));
  }
  productions = {C: ({part}) => P('C', part.x + 1), B: ({part}) => P('B', part.x * 0.99)};
} else if (kind === 'ctx') {
  const unit = JSON.parse(process.argv[5]);
  for (let k = 0; k < size; k++) for (const [s, v] of unit) axiom.push(v === null ? P(s) : P(s, v + k % 7));
  productions = {'B<A': ({part}) => P('A', part.x + 1), 'B>A': ({part}) => P('B', part.x * 0.5)};
} else if (kind === 'sto') {
  for (let k = 0; k < size; k++) axiom.push(P('A', k % 10), P('['), P('B', 1), P(']'));
  productions = {A: {successors: [{weight: 0.5, successor: ({part}) => P('A', part.x + 1)},
                                  {weight: 0.5, successor: ({part}) => P('A', part.x * 0.5)}]},
                 B: ({part}) => P('B', part.x + 1)};
} else if (kind === 'grow') {
  axiom = [P('A', 0)];
  productions = {
    A: ({part}) => part.x < 12 ? [P('B', part.x), P('['), P('+'), P('C', part.x), P('A', part.x + 1), P(']'),
                                   P('['), P('-'), P('A', part.x + 1), P(']')] : P('C', part.x),
    B: ({part}) => part.x < 1000 ? P('B', part.x * 0.99) : false,
    C: ({part}) => P('C', part.x + 1)};
}
const ls = new LSystem({axiom, productions, ignoredSymbols: '+-'});
let best = Infinity, produced = 0, length = 0;
for (let rep = 0; rep < 3; rep++) {
  ls.setAxiom(axiom.slice());
  const t0 = process.cpuUsage();  // CPU time (user + system), as the Python side measures
  produced = 0;
  for (let k = 0; k < steps; k++) { ls.iterate(1); produced += ls.axiom.length; }
  const used = process.cpuUsage(t0);
  best = Math.min(best, (used.user + used.system) / 1e6);
  length = ls.axiom.length;
}
console.log(JSON.stringify({seconds: best, produced, length}));
"""


class LindenmayerJS:
    """lindenmayer.js 1.5.4 installed with npm into a temporary folder; ``why`` says why it is unavailable."""

    def __init__(self, enabled: bool):
        self.folder = None
        self.why = ""
        if not enabled:
            self.why = "skipped (--no-node)"
            return
        if shutil.which("node") is None or shutil.which("npm") is None:
            self.why = "skipped: node/npm not on PATH"
            return
        self.folder = tempfile.mkdtemp(prefix="lsys-bench-ljs-")
        try:
            subprocess.run(["npm", "install", "--silent", "--no-audit", "--no-fund", "lindenmayer@1.5.4"],
                           cwd=self.folder, check=True, capture_output=True, timeout=300)
        except (subprocess.SubprocessError, OSError) as exc:
            self.why = f"skipped: npm install lindenmayer@1.5.4 failed ({exc})"
            self.folder = None
            return
        Path(self.folder, "bench.js").write_text(JS)

    def rate(self, kind: str, size: int, steps: int, *extra: str) -> tuple[float, int] | None:
        """Modules per second (best of 3) and the final length, or None when unavailable."""
        if self.folder is None:
            return None
        out = subprocess.run(["node", "bench.js", kind, str(size), str(steps), *extra], cwd=self.folder,
                             check=True, capture_output=True, text=True, timeout=1200).stdout
        r = json.loads(out)
        return r["produced"] / r["seconds"], r["length"]

    def close(self) -> None:
        if self.folder is not None:
            shutil.rmtree(self.folder, ignore_errors=True)


# ------------------------------------------------------------------ measurement

def best_of(fn, repeat):
    """The least CPU time of ``repeat`` runs (CPU, not wall: the machine may be shared) and the result."""
    best, result = float("inf"), None
    for _ in range(repeat):
        t0 = time.process_time()
        result = fn()
        best = min(best, time.process_time() - t0)
    return best, result


def ours(compiled, n, seed=None):
    produced, word = 0, None
    for k, word in enumerate(compiled.derivation(n, seed)):
        if k:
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


def _peak_kib(code: str) -> list[str]:
    """Run ``code`` in a fresh interpreter; its output followed by its own peak RSS (VmHWM) in KiB.

    getrusage's ru_maxrss survives fork and exec on Linux, so a child of this (by then large) benchmark would
    report at least the parent's size; VmHWM is the child's own."""
    root = str(Path(__file__).resolve().parents[1])
    prog = f"import sys\nsys.path.insert(0, {root!r})\n{code}\n" \
           "print(next(line.split()[1] for line in open('/proc/self/status') if line.startswith('VmHWM')))"
    return subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, check=True).stdout.split()


def memory_of(program: str, steps: int) -> tuple[int, float, float]:
    """Modules of the word, its process's peak in MiB, and that peak above a bare import."""
    out = _peak_kib("from lsys_studio.lang import parse_lsys\nfrom lsys_studio.develop.engines import derive\n"
                    f"w = derive(parse_lsys({program!r}), {steps}, size_limit=20_000_000)\nprint(len(w))")
    base = _peak_kib("import lsys_studio.lang\nimport lsys_studio.develop.engines")
    return int(out[0]), int(out[1]) / 1024.0, (int(out[1]) - int(base[0])) / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-node", action="store_true")
    args = ap.parse_args()
    repeat = 1 if args.quick else 3
    ljs = LindenmayerJS(not args.no_node)
    rows = []
    try:
        n_algae = 24 if args.quick else 30
        algae = compile_model(parse_lsys(ALGAE), size_limit=50_000_000)
        ours(algae, 1)
        t_first, _ = best_of(lambda: ours(algae, n_algae), 1)  # the first derivation pays fresh memory's faults
        t_ours, (w, produced) = best_of(lambda: ours(algae, n_algae), 3)  # (milliseconds: best of 3 even --quick)
        t_ref, (_, produced_ref) = best_of(lambda: join_baseline(n_algae), repeat)
        assert produced == produced_ref
        rows.append(("D0L algae", len(w), produced / t_ours, produced_ref / t_ref, "str.join over a dict", 100.0,
                     None))

        scale = 5 if args.quick else 1
        work = [
            ("issue: [ B(1) C(i)... ] x1000", issue_axiom(1000 // scale), ISSUE_RULES, "", 100 // scale,
             lambda w: plain_step(w, PLAIN_ISSUE), ("issue", 1000 // scale, 100 // scale)),
            ("bracketed context, parametric", ctx_axiom(1200 // scale), CTX_RULES, "ignore + -;\n", 50 // scale,
             plain_context_step, ("ctx", 1200 // scale, 50 // scale, json.dumps(CTX_UNIT))),
            ("stochastic, parametric", sto_axiom(5000 // scale), STO_RULES, "", 50 // scale,
             lambda w: plain_step(w, PLAIN_STO), ("sto", 5000 // scale, 50 // scale)),
            ("growing, brackets + conditions", [("A", (0.0,))], GROW_RULES, "", 18,
             lambda w: plain_step(w, PLAIN_GROW), ("grow", 1, 18)),
        ]
        for name, axiom, rules, head, steps, plain, js in work:
            compiled = compile_model(parse_lsys(program_text(axiom, rules, head)), size_limit=50_000_000)
            ours(compiled, 1)  # compile-time work and the axiom word, once (an unchanged model keeps them)
            t_ours, (w, produced) = best_of(lambda c=compiled, s=steps: ours(c, s), repeat)
            random.seed(1)
            t_ref, (wr, produced_ref) = best_of(lambda a=axiom, s=steps, p=plain: plain_derive(a, s, p), repeat)
            assert len(w) == len(wr), (name, len(w), len(wr))
            if "stochastic" not in name:  # (different generators: only the sizes can agree)
                assert [(m.name, m.params) for m in w] == wr, name
            js_rate = ljs.rate(*js)
            if js_rate is not None:
                assert js_rate[1] == len(w), (name, js_rate[1], len(w))
            rows.append((name, len(w), produced / t_ours, produced_ref / t_ref, "plain Python loop", 10.0,
                         None if js_rate is None else js_rate[0]))

        print(f"{'workload':34} {'final size':>11} {'ours mod/s':>12} {'ref mod/s':>12} {'ratio':>7} {'target':>7}"
              f" {'lindenmayer.js':>15} {'ratio':>6}  reference")
        for name, size, ours_rate, ref_rate, ref_name, target, js in rows:
            ratio = ours_rate / ref_rate
            js_text = f"{js:>15,.0f} {ours_rate / js:>5.1f}x" if js else f"{'-':>15} {'-':>6}"
            flag = "" if ratio >= target and (js is None or ours_rate / js >= 2.0) else "   BELOW TARGET"
            print(f"{name:34} {size:>11,} {ours_rate:>12,.0f} {ref_rate:>12,.0f} {ratio:>6.1f}x {target:>6.0f}x"
                  f" {js_text}  {ref_name}{flag}")
        print(f"D0L algae, the first derivation in the process: {produced / t_first:,.0f} mod/s "
              f"({produced / t_first / (produced_ref / t_ref):.0f}x the reference)")
        if ljs.why:
            print(f"lindenmayer.js 1.5.4: {ljs.why}")
        else:
            print("lindenmayer.js 1.5.4: installed with npm into a temporary folder; ratio target 2x")

        # derive(n) again on an unchanged model: nothing built before is rebuilt
        big = compile_model(parse_lsys(program_text(issue_axiom(2_000), ISSUE_RULES)), size_limit=50_000_000)
        t0 = time.process_time()
        big.derive(0)
        first = time.process_time() - t0
        again, _ = best_of(lambda: big.derive(0), repeat)
        print(f"derive(0) of a {len(big.derive(0)):,}-module parametric axiom: first call {first * 1e3:,.1f} ms, "
              f"again on the unchanged model {again * 1e3:,.3f} ms")

        if not args.quick:
            size, peak, above = memory_of("axiom: A; A -> A B; B -> A;", 34)
            print(f"memory: a {size:,}-module D0L word peaks at {peak:,.0f} MiB ({above:,.0f} MiB above the "
                  f"interpreter with the engine imported)")
            size, peak, above = memory_of("axiom: F(1) F(1) F(1) F(1) F(1); F(x) -> F(x) F(x + 1);", 21)
            print(f"memory: a {size:,}-module parametric word (one parameter a module) peaks at {peak:,.0f} MiB "
                  f"({above:,.0f} MiB above the interpreter with the engine imported; target < 300 MB)")
    finally:
        ljs.close()


if __name__ == "__main__":
    main()
