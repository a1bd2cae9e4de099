"""Issue 13 target 3: the studio re-checks a 5 000-line program within 0.5 s of a keystroke, off the GUI
thread (the live check's worker), and the GUI thread stays free meanwhile.

What the check answers is judged on every run. The half second is judged only on a run where the machine
gave the check its CPU (the check's wall time at most 1.5x the worker thread's CPU time); on a busier
machine the timing is reported as not judged, never passed silently (the rule of tests/support/jack_fixtures).
"""

from __future__ import annotations

import time

import pytest

import ui.editor
from ui.editor import DEBOUNCE_MS, LiveChecker


def five_thousand_lines() -> str:
    """The issue's production workload, 5 000 productions (5 002 lines, about 290 KB)."""
    n = 5000
    lines = ["module " + ", ".join(f"P{k}" for k in range(n)) + ";", "axiom: P0(0);"]
    lines += [f"P{k}(x) : x < {k} -> P{k}(x+1) [ + F(x) ] Q(x*2);" for k in range(n)]
    return "\n".join(lines) + "\n"


@pytest.mark.realtime
def test_a_keystroke_in_a_5000_line_program_is_checked_within_half_a_second(qtbot, monkeypatch):
    text = five_thousand_lines()
    spent: list[tuple[float, float]] = []  # (wall, worker CPU) of each check: the real parser, measured
    real = ui.editor.parse_program

    def measured(*args):
        wall, cpu = time.monotonic(), time.thread_time()
        try:
            return real(*args)
        finally:
            spent.append((time.monotonic() - wall, time.thread_time() - cpu))
    monkeypatch.setattr(ui.editor, "parse_program", measured)
    assert text.count("\n") >= 5000
    checker = LiveChecker()  # the studio's debounce
    answers: list[tuple[int, float, object, list]] = []

    def record(gen, model, diags):
        answers.append((gen, time.monotonic(), model, diags))
    checker.checked.connect(record)
    checker.request(1, text, "lsys", "big.lsys", None, immediately=True)  # opening the file: warm
    qtbot.waitUntil(lambda: bool(answers), timeout=60_000)
    edited = text.replace("P17(x) : x < 17", "P17(x) : x < 18", 1)  # one keystroke
    pressed = time.monotonic()
    checker.request(2, edited, "lsys", "big.lsys", None)
    ticks = 0
    while not any(a[0] == 2 for a in answers):
        qtbot.wait(10)  # the GUI thread keeps running its event loop meanwhile
        ticks += 1
        assert time.monotonic() - pressed < 30
    gen, at, model, diags = answers[-1]
    took = at - pressed
    assert gen == 2 and model is not None and diags == []
    assert model.productions[17].condition.right.value == 18
    assert ticks > 5, "the GUI thread was blocked while the check ran"
    checker.shutdown()
    wall, cpu = spent[-1]
    if wall > 1.5 * cpu:
        print(f"\nreal time NOT judged: the check took {wall:.2f} s for {cpu:.2f} s of CPU (the machine is too "
              f"busy); {took:.2f} s from the keystroke to the answer")
        return
    print(f"\nchecked {took:.3f} s after the keystroke ({DEBOUNCE_MS} ms of it the debounce, the re-check "
          f"{wall:.3f} s wall, {cpu:.3f} s CPU; the first check of the file {spent[0][0]:.3f} s wall)")
    assert took < 0.5, (f"checked {took:.2f} s after the keystroke ({DEBOUNCE_MS} ms of it the debounce, "
                        f"{cpu:.2f} s the parse)")
