"""Figures 11-11 and 11-12 (thesis 11.7.2.2): the printed sample run of the chord modules is a run of
``grammars/cell_chord_progression.cell``, and the up/down arpeggio has the thesis's 14-step cycle."""

from __future__ import annotations

from pathlib import Path

import pytest

import lsys_studio
from lsys_studio.develop.cells import CellWorld, Interpreter

PROGRAM = Path(__file__).resolve().parents[2] / "grammars" / "cell_chord_progression.cell"
CHORDS = {"tonic", "supertonic", "mediant", "subdominant", "dominant", "submediant", "seventh", "om"}

# The sample sequence printed under Figure 11-11, each step as the cells born together (om and its chord).
SAMPLE_RUN = [
    ["tonic(4)"], ["mediant(8)"], ["om(4,1)", "dominant(4)"], ["submediant(4)"], ["supertonic(4)"],
    ["seventh(2)"], ["om(4,-1)", "dominant(4)"], ["om(2,1)", "tonic(2)"], ["submediant(1)"],
    ["supertonic(1)"], ["submediant(1)"],
]
# Seeds whose draws make the program's random choices those of the sample run (found by searching the
# seeds' draws; the chance of the run is 1 in 7*4*4*4*5*4*4*7*4*5 = 1 in 5 017 600).
SAMPLE_SEEDS = [5088492, 8259905]


class Births(Interpreter):
    """Every cell born, with its birth time, as ``name(params)``."""

    def start(self, world):
        self.births = []

    def born(self, cell, t):
        name = cell.name.split("::")[-1]
        params = ",".join(f"{p:g}" for p in cell.params())
        self.births.append((t, name, f"{name}({params})" if params else name))

    def died(self, cell, t):
        pass


def births(seed: int, beats: float) -> list[tuple[float, str, str]]:
    rec = Births()
    world = CellWorld(lsys_studio.load(PROGRAM), seed=seed, interpreters=[rec])
    world.develop(beats)
    return rec.births


def chord_steps(seed: int, beats: float) -> list[list[str]]:
    """The chord modules born, grouped by birth time (a register marker is born with its chord)."""
    steps: dict[float, list[str]] = {}
    for t, name, text in births(seed, beats):
        if name in CHORDS:
            steps.setdefault(t, []).append(text)
    return [steps[t] for t in sorted(steps)]


@pytest.mark.parametrize("seed", SAMPLE_SEEDS)
def test_the_sample_run_under_figure_11_11_is_reproduced_exactly(seed):
    steps = chord_steps(seed, 35)
    assert steps[:len(SAMPLE_RUN)] == SAMPLE_RUN


def test_the_sample_run_durations_follow_the_chords_own_rules():
    """Each chord lasts its d beats: the run's chords start at 0, 4, 12, 16, 20, 24, 26, 30, 32, 33, 34."""
    times = sorted({t for t, name, _ in births(SAMPLE_SEEDS[0], 35) if name in CHORDS})
    assert times[:11] == [0, 4, 12, 16, 20, 24, 26, 30, 32, 33, 34]


def test_other_seeds_make_other_progressions():
    """The run is one of many: the choices are random, so two other seeds do not both repeat it."""
    assert chord_steps(1, 35)[:len(SAMPLE_RUN)] != chord_steps(2, 35)[:len(SAMPLE_RUN)]


def test_the_arpeggio_of_figure_11_12_cycles_1_to_7_and_back_to_0():
    """``arpeggio_d`` goes down while n > 0 and turns at n <= 0 (the thesis's bounds): a 14-step cycle."""
    arps = [text for _t, name, text in births(1, 8) if name.startswith("arpeggio")]
    ups = [f"arpeggio_u({n})" for n in range(1, 8)]
    downs = [f"arpeggio_d({n})" for n in range(6, -1, -1)]
    assert arps[:28] == (ups + downs) * 2
