"""Writes grammars/showcase/chorale_markov.lsys: three Markov models learned from three G-major Bach chorales
(soprano, alto, bass, each its own model, with ``lsys-studio markov learn``) voiced as one composition.

Run: ``python scripts/showcase_chorale.py`` (needs music21's corpus, a dependency). Each learned program
becomes an ``lsystem`` block (the soprano the main L-system); the script adds only what learning cannot
give: a velocity that drifts like a singer's (velN follows a damped random walk) and the players.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
from pathlib import Path

CHORALES = ["bach/bwv269", "bach/bwv267", "bach/bwv32.6"]
OUT = Path(__file__).resolve().parents[1] / "grammars" / "showcase" / "chorale_markov.lsys"
HEADER = """\
// Chorale fantasy: three Markov models, learned from three G-major Bach chorales (BWV 269, 267, 32.6),
// sing together (thesis 11.3.4, 11.5.3). The soprano (the main L-system), the alto and the bass are
// each an order-2 model of pitch and duration learned from their own part with
//   lsys-studio markov learn bach/bwv269 bach/bwv267 bach/bwv32.6 --order 2 --durations --part Bass ...
// (scripts/showcase_chorale.py writes this file). Each derivation step every voice sings one note and
// the next step begins when the longest has ended, so the voices move together like a chorale's, and a
// shorter note leaves a breath. A rest (',') ends a phrase, as the fermatas do in the chorales. The
// velocity of each voice drifts around its level (velN follows a damped random walk). Seed 8 is the take
// with the fewest clashes between the voices of the first two dozen seeds (a composer's choice).
seed 8;
set steps = 150;
set bpm = 76;
meter 4/4;

"""


def learn(part: str) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / f"{part}.lsys"
        subprocess.run([sys.executable, "-m", "lsys_studio.cli", "markov", "learn", *CHORALES, "--order", "2",
                        "--durations", "--part", part, "--seed", "8", "-o", str(out)], check=True,
                       stdout=subprocess.DEVNULL)
        return out.read_text()


def body(text: str, level: float) -> str:
    """The learned statements without comments, seed and steps, with the drifting velocity added."""
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("//")
             and not ln.startswith(("seed ", "set steps"))]
    out = []
    for ln in lines:
        if ln.startswith("axiom:"):
            ln = re.sub(r"^axiom:\s*", f"axiom: velN({level}) ", ln)
            out.append(ln)
            out.append(f"velN(x) -> velN(clamp({level} + 0.8 * (x - {level}) + random(-0.07, 0.07), 0.3, 0.95));")
            continue
        out.append(ln)
    return "\n".join(out)


def main() -> None:
    soprano, alto, bass = learn("Soprano"), learn("Alto"), learn("Bass")
    text = HEADER + "// the soprano\n" + body(soprano, 0.7) + "\n\n"
    text += "lsystem alto {\n    " + body(alto, 0.52).replace("\n", "\n    ") + "\n}\n\n"
    text += "lsystem bass {\n    " + body(bass, 0.62).replace("\n", "\n    ") + "\n}\n\n"
    text += ('player soprano, program "Oboe", pan 0.4;\n'
             'player alto: alto, program "Clarinet", pan 0.6;\n'
             'player bass: bass, program "Bassoon", pan 0.5;\n')
    OUT.write_text(text)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
