"""The studio's one worker helper: jobs run off the GUI thread one at a time, in order; each result (or the
exception a job raised) comes back as ``done`` on the GUI thread, and ``jobs`` counts what is still out."""

from __future__ import annotations

import threading

from lsys_studio.errors import UsageError


def test_jobs_run_in_order_in_one_other_thread_and_report_on_the_gui_thread(qtbot):
    from ui.worker import Worker

    worker = Worker("test-worker")
    got: list = []
    worker.done.connect(lambda name, result: got.append((name, result, threading.current_thread().name)))
    ran: list[str] = []
    for k in range(3):
        worker.submit(f"job{k}", lambda k=k: ran.append(threading.current_thread().name) or k * k)
    worker.submit("bad", lambda: (_ for _ in ()).throw(UsageError("no such rule")))
    assert worker.jobs == 4
    qtbot.waitUntil(lambda: len(got) == 4, timeout=5_000)
    assert [(n, r) for n, r, _t in got[:3]] == [("job0", 0), ("job1", 1), ("job2", 4)]
    assert isinstance(got[3][1], UsageError) and str(got[3][1]) == "no such rule"  # handed back, not raised
    assert {t for *_r, t in got} == {threading.main_thread().name} and len(set(ran)) == 1
    assert ran[0].startswith("test-worker") and worker.jobs == 0
    worker.shutdown(wait=True)
    assert worker.submit("late", lambda: 1) is None and worker.jobs == 0  # after shutdown: refused quietly


def test_shared_workers_use_one_thread_per_name(qtbot):
    from ui.worker import Worker

    a, b = Worker("test-shared", shared=True), Worker("test-shared", shared=True)
    names: list[str] = []
    for w in (a, b):
        w.submit("where", lambda: names.append(threading.current_thread().name))
        w.wait(5)
    assert len(names) == 2 and names[0] == names[1]
