"""Thesis 11.5.3: the stochastic D0L-system of Figure 11-1's Markov matrix, rendered and read back from the
MIDI file, walks the chain with the matrix's transition frequencies."""

from __future__ import annotations

from collections import Counter

from support.paths import REPO

from lsys_studio.cli.render import render_file

GRAMMARS_DIR = REPO / "grammars"

# Figure 11-1: rows = current note, columns = next note; empty cells are 0.
MATRIX = {
    "C": {"D": 2 / 3, "E": 1 / 3},
    "D": {"C": 3 / 10, "D": 3 / 10, "E": 4 / 10},
    "E": {"D": 5 / 11, "E": 5 / 11, "G": 1 / 11},
    "G": {"E": 1 / 2, "G": 1 / 2},
}
NAMES = {60: "C", 62: "D", 64: "E", 65: "F", 67: "G"}
STEPS = 100_000  # one note per step; the rarest row (G, about 8% of the notes) then has ~8000 samples


def test_markov_grammar_reproduces_the_transition_matrix_of_figure_11_1(tmp_path, midi_notes):
    midi = tmp_path / "markov.mid"
    summary = render_file(GRAMMARS_DIR / "markov_11_5_3.lsys", midi=str(midi), steps=STEPS)
    notes = midi_notes(midi)
    assert len(notes) == STEPS + 1 == summary.notes
    assert [n[0] for n in notes[:5]] == [0.0, 1.0, 2.0, 3.0, 4.0]  # one quarter note per derivation step
    sequence = [NAMES[n[2]] for n in notes]
    assert sequence[0] == "E"  # the axiom
    pairs = Counter(zip(sequence, sequence[1:], strict=False))
    rows = Counter(sequence[:-1])
    for current in "CDEFG":
        for following in "CDEFG":
            expected = MATRIX.get(current, {}).get(following, 0.0)
            observed = pairs[current, following] / rows[current] if rows[current] else 0.0
            assert abs(observed - expected) <= 0.02, (current, following, observed, expected, rows[current])
    assert rows["F"] == 0 and min(rows[c] for c in "CDEG") > 5000
