"""Issue 17 e: what a mutation did, in musical words (evolve.describe), for both languages."""

from __future__ import annotations

import random
import re

from support.paths import REPO

from lsys_studio.evolve.describe import describe_change, interval_name, ordinal
from lsys_studio.evolve.population import mutate
from lsys_studio.lang.loader import load

LSYS = """set bpm = 96;
set steps = 3;
lsystem tune { axiom: A; A -> C incN(5) N B; B -> D E; }
lsystem low { axiom: C2 QN; C2 -> C2 G1; }
player lead: tune;
player bass: low, channel 2;
"""

CELL = """system scale(integer start, integer end) {
    module note(integer n) {
      rules:
        : age > QN && n < end : -> note(n + 1);
        : age > QN : -> ;
      geom:
        absN(start) incN(n, 0) N;
    }
} note(1);

system piece() { } scale(60, 8);
"""

_CODE = re.compile(r"\b[A-DKTX]\.\d\b")


def test_intervals_and_ordinals_read_as_a_musician_says_them():
    assert [interval_name(s) for s in (7, 5, -2, 12, 19, -1)] == [
        "up a fifth", "up a fourth", "down a tone", "up an octave", "up an octave and a fifth", "down a semitone"]
    assert [ordinal(n) for n in (1, 2, 3, 4, 11, 12, 13, 21, 22)] == \
        ["1st", "2nd", "3rd", "4th", "11th", "12th", "13th", "21st", "22nd"]


def test_tempo_a_transposition_and_a_new_rule_for_the_bass():
    parent = load(LSYS)
    child = load(LSYS.replace("set bpm = 96;", "set bpm = 112;").replace("incN(5)", "incN(7)")
                 .replace("C2 -> C2 G1;", "C2 -> C2 G1; G1 -> G1 D2;"))
    said = describe_change(parent, child)
    assert said[0] == "tempo 96 → 112"
    assert "lead: the 1st rule (A) now moves up a fifth (was a fourth)" in said
    assert "a new rule for bass: G1 grows into plays G1, plays D2" in said


def test_a_rule_gone_a_weight_and_a_player_option():
    parent = load(LSYS)
    child = load(LSYS.replace("B -> D E; ", "").replace("channel 2", "channel 3"))
    said = describe_change(parent, child)
    assert "lead: the 2nd rule (B) is gone" in said
    assert "bass: channel 2 → 3" in said


def test_a_cell_program_speaks_of_its_cells_rules_and_sound():
    parent = load(CELL, kind="cell")
    child = load(CELL.replace("age > QN && n < end", "age > EN && n < end").replace("incN(n, 0)", "incN(n + 2, 0)")
                 .replace("scale(60, 8)", "scale(62, 8)"), kind="cell")
    said = describe_change(parent, child)
    assert "the note cells: the 1st rule now fires when age > EN && n < end (was age > QN && n < end)" in said
    assert any(line.startswith("the note cells: each cell") for line in said)
    assert any("the piece system: the first cells now 'scale'(62, 8)" in line for line in said)


def test_real_mutations_of_the_examples_are_described_without_operator_codes():
    for name in ("trio_players_11_6_2.lsys", "eq_11_2_melody.lsys", "cell_sonata.cell", "cell_scale.cell"):
        model = load(REPO / "grammars" / name)
        for k in range(5):
            mutant = mutate(model, random.Random(k))
            said = describe_change(model, mutant.model)
            assert said and all(not _CODE.search(line) for line in said), (name, k, said)
            assert all(len(line) < 200 for line in said), (name, k, said)
