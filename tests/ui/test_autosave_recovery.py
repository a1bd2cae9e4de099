"""Autosave saves during steady typing and the recovery survives kill -9 (issue 20, part 2).

A separate process edits a real :class:`ui.document.Document` the way the editor does (one ``set_text``
per keystroke, every 0.3 s) and is killed with SIGKILL while typing; this process then asks
:class:`ui.document.Recovery` what it offers. The owner test keeps a live process holding a recovery file,
and gives a dead owner's file a live PID (as PID 1 in a container, or a reused PID)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
TYPIST = """
import sys
from PySide6.QtCore import QTimer
from PySide6.QtGui import QGuiApplication
from ui.document import Document
from ui.settings import Settings

app = QGuiApplication(["typist"])
settings = Settings(sys.argv[1])
settings.autosave_seconds = float(sys.argv[2])
doc = Document(settings)
doc.new("lsys", "axiom: C;\\n")
count = 0

def key():
    global count
    count += 1
    doc.set_text(doc.text + "x")
    print(count, flush=True)

timer = QTimer(interval=int(float(sys.argv[3]) * 1000))
timer.timeout.connect(key)
timer.start()
print("ready", flush=True)
app.exec()
"""


def typist(config: Path, autosave_s: float, every_s: float) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO), QT_QPA_PLATFORM="offscreen")
    proc = subprocess.Popen([sys.executable, "-c", TYPIST, str(config / "settings.ini"), str(autosave_s),
                             str(every_s)], stdout=subprocess.PIPE, text=True, env=env)
    assert proc.stdout.readline().strip() == "ready"
    return proc


def recovery(config: Path):
    from ui.document import Recovery

    return Recovery(config / "recovery")


def test_steady_typing_is_autosaved_and_offered_after_kill_9(tmp_path):
    autosave_s, every_s, typing_s = 2.0, 0.3, 10.0
    proc = typist(tmp_path, autosave_s, every_s)
    typed: list[tuple[float, int]] = []  # (when this process read it, keystrokes so far)
    start = time.monotonic()
    try:
        while time.monotonic() - start < typing_s:
            typed.append((time.monotonic(), int(proc.stdout.readline())))
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    killed = time.monotonic()
    assert typed[-1][1] >= 20, typed[-1]  # it really typed steadily (about 33 keys)
    edits = recovery(tmp_path).pending()
    assert len(edits) == 1, "nothing was autosaved while typing"
    text = edits[0].text
    assert text.startswith("axiom: C;\n") and set(text[len("axiom: C;\n"):]) == {"x"}
    saved = len(text) - len("axiom: C;\n")
    # at most autosave_s after the first unsaved change: every key typed that long before the kill is in
    # (one more second for this machine's load)
    due = max((n for t, n in typed if t < killed - autosave_s - 1.0), default=0)
    assert saved >= due > 0, (saved, due)


OWNER = """
import sys, time
from pathlib import Path
from ui.document import Recovery
r = Recovery(Path(sys.argv[1]))
r.write(None, "lsys", "axiom: D;\\n")
r.wait()
print("saved", flush=True)
time.sleep(60)
"""


def test_the_lock_not_the_pid_tells_whether_the_owner_lives(tmp_path):
    folder = tmp_path / "recovery"
    proc = subprocess.Popen([sys.executable, "-c", OWNER, str(folder)], stdout=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONPATH=str(REPO)))
    try:
        assert proc.stdout.readline().strip() == "saved"
        assert recovery(tmp_path).pending() == []  # its owner is still running
    finally:
        proc.kill()
        proc.wait(10)
    (edit,) = recovery(tmp_path).pending()
    assert edit.text == "axiom: D;\n"
    for pid in (1, os.getpid()):  # a live process now has the PID the file names
        data = json.loads(edit.file.read_text())
        edit.file.write_text(json.dumps(dict(data, pid=pid)))
        assert [e.text for e in recovery(tmp_path).pending()] == ["axiom: D;\n"], pid
    recovery(tmp_path).discard(edit)
    assert list(folder.iterdir()) == []
