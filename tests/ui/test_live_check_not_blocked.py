"""Issue 20 §4: a slow live check (a huge text) no longer blocks every later check in the studio: on main
the single worker made the next check wait for it (36 s behind a macro bomb)."""

from __future__ import annotations

import time

from ui.editor import LiveChecker


def test_a_slow_check_does_not_hold_up_the_next_and_its_answer_is_dropped(qtbot):
    checker = LiveChecker(debounce_ms=0)
    answers: list[tuple[int, float]] = []
    checker.checked.connect(lambda gen, model, diags: answers.append((gen, time.monotonic())))
    slow = "axiom: " + "F " * 150_000 + ";\n"  # seconds of parsing, however bounded
    started = time.monotonic()
    checker.request(1, slow, "lsys", "slow.lsys", None, immediately=True)
    checker.request(2, "axiom: C E G;\n", "lsys", "quick.lsys", None, immediately=True)
    qtbot.waitUntil(lambda: any(g == 2 for g, _ in answers), timeout=20_000)
    quick_at = next(t for g, t in answers if g == 2) - started
    assert not checker.pending()  # the answer wanted has come, whatever the old check still does
    qtbot.wait(200)
    assert [g for g, _ in answers] == [2], "a superseded check's answer must be dropped"
    assert quick_at < 5, f"the quick check waited {quick_at:.1f} s behind the slow one"
    checker.shutdown()


def test_cancel_drops_the_running_check(qtbot):
    checker = LiveChecker(debounce_ms=0)
    answers = []
    checker.checked.connect(lambda gen, model, diags: answers.append(gen))
    checker.request(7, "axiom: " + "F " * 150_000 + ";\n", "lsys", "a.lsys", None, immediately=True)
    checker.cancel()
    assert not checker.pending()
    qtbot.wait(1500)
    assert answers == [] and not checker.pending()
    checker.request(8, "axiom: C;\n", "lsys", "a.lsys", None, immediately=True)
    qtbot.waitUntil(lambda: answers == [8], timeout=10_000)
    checker.shutdown()
