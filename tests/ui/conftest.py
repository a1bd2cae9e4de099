"""Helpers for the GUI tests: a real JACK receiver, a window on the Xvfb screen, waiting on the engine.

Everything is real: the window runs under Xvfb (fixture ``xvfb_display`` through pytest-qt's ``qapp``),
MIDI goes through a dummy-driver JACK server (``jack_server``) into a receiving port of this process.
"""

from __future__ import annotations

import itertools
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import mido
import pytest
from support.jack_fixtures import tries_allowed
from support.paths import REPO

REPO = REPO
DATA = Path(__file__).resolve().parent / "data"
GRAMMARS = REPO / "grammars"
_names = itertools.count()


def example_piece() -> Path:
    """The sonata example once it exists in grammars/, until then the (11.2) melody."""
    for name in ("cell_sonata.cell", "sonata.cell"):
        if (GRAMMARS / name).is_file():
            return GRAMMARS / name
    return GRAMMARS / "default.lsys"


@dataclass
class Receiver:
    """A JACK MIDI input port that records what arrives (stamp ns, mido message)."""

    port: object
    client: str
    received: list = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def _got(self, data: bytes, t_ns: int) -> None:
        with self.lock:
            self.received.append((t_ns, mido.Message.from_bytes(list(data))))

    def messages(self) -> list[mido.Message]:
        with self.lock:
            return [m for _t, m in self.received]

    def note_ons(self) -> list[mido.Message]:
        return [m for m in self.messages() if m.type == "note_on" and m.velocity > 0]

    def note_offs(self) -> list[mido.Message]:
        return [m for m in self.messages() if m.type == "note_off" or (m.type == "note_on" and m.velocity == 0)]

    def clear(self) -> None:
        with self.lock:
            self.received.clear()


#: Every qtbot wait may take this many times the timeout its test wrote: a wait that succeeds costs no more,
#: and one that only failed because a busy machine (the suite beside other work) was slow says nothing.
PATIENCE = 4


@pytest.fixture(autouse=True)
def _patient_waits(qtbot, monkeypatch):
    for name in ("waitUntil", "waitSignal", "waitSignals", "waitExposed", "waitActive", "waitCallback"):
        original = getattr(qtbot, name)

        def patient(*args, _original=original, timeout=5_000, **kwargs):
            return _original(*args, timeout=timeout * PATIENCE if timeout and timeout > 0 else timeout, **kwargs)

        monkeypatch.setattr(qtbot, name, patient)


#: The windows ``make_window`` opened and nobody has closed yet.
_OPEN_WINDOWS: list = []


def _close_windows() -> None:
    """Close every window ``make_window`` opened (marked clean first: a dirty one would ask to save)."""
    from PySide6.QtCore import QCoreApplication, QEvent

    while _OPEN_WINDOWS:
        window = _OPEN_WINDOWS.pop()
        window.document.undo_stack.setClean()
        window.close()
        window.deleteLater()
    QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)  # no GL context outlives its X server


@pytest.fixture
def receiver(jack_server):
    from lsys_studio.devices.midi_ports import MidiInput

    client = f"lsys-gui-rx-{os.getpid()}-{next(_names)}"
    rx = Receiver(None, client)
    rx.port = MidiInput(virtual=True, callback=rx._got, client_name=client)
    try:
        yield rx
    finally:
        # A test names make_window first, so pytest would close this receiver while the window still plays into
        # it: closing a JACK port amid another client's port changes met libjack's port-list race (a segfault
        # in a suite run at load 3, cf. jackaudio/jack2#216). The windows go first, then the receiver.
        _close_windows()
        rx.port.close()


@pytest.fixture
def make_window(qtbot, tmp_path, jack_server):
    """``make_window(path, output=receiver)`` -> a shown MainWindow with its piece developed."""
    from ui.main_window import MainWindow
    from ui.settings import Settings

    def make(path: Path | None = None, receiver: Receiver | None = None, settings_dir: Path | None = None,
             output: str | None = None, develop_timeout: int = 20_000, **kwargs):
        settings = Settings((settings_dir or tmp_path / "config") / "settings.ini")
        settings.output_port = receiver.client if receiver is not None else (output or "")
        window = MainWindow(settings, path, offer_recovery=False, **kwargs)
        # not qtbot.addWidget: pytest-qt would close it before our teardown marks it clean, and a dirty
        # window asks whether to save (a modal question nobody answers)
        window.show()
        qtbot.waitExposed(window)
        _OPEN_WINDOWS.append(window)
        Gui(qtbot).wait_developed(window, develop_timeout)
        if receiver is not None:
            qtbot.waitUntil(lambda: receiver.client in window.bridge.output_name, timeout=10_000)
        return window

    yield make
    _close_windows()


class Gui:
    """Helpers the GUI tests share (a fixture: pytest's importlib mode lets tests import no module)."""

    data = DATA
    grammars = GRAMMARS

    def __init__(self, qtbot, jack_server=None) -> None:
        self.qtbot, self.jack_server = qtbot, jack_server
        self.last_missed = 0  # JACK cycles missed during the last play_and_collect

    @staticmethod
    def example_piece() -> Path:
        return example_piece()

    def wait_developed(self, window, timeout: int = 20_000) -> None:
        """Until the editor's text is parsed and the engine has developed and rendered it."""
        try:
            self.qtbot.waitUntil(lambda: window.bridge.performance is not None and not window.bridge.busy()
                                 and not window.checker.pending(), timeout=timeout)
        except Exception as exc:  # say what the window was waiting for
            raise AssertionError(f"not developed: performance={window.bridge.performance is not None} "
                                 f"engine jobs={window.bridge.engine.jobs} checking={window.checker.pending()} "
                                 f"messages={window.messages.rows()}") from exc

    def wait_settled(self, window, timeout: int = 20_000) -> None:
        """Until the latest text is checked and the engine has developed it."""
        self.qtbot.waitUntil(lambda: not window.checker.pending() and not window.bridge.busy(), timeout=timeout)

    def wait_idle(self, quiet_s: float = 0.004, span_ms: int = 25, timeout_s: float = 30.0) -> float:
        """Until the GUI thread is idle: two ``span_ms`` stretches of its event loop in a row in which it
        worked (thread CPU time) under ``quiet_s``. The GUI-thread CPU seconds that took.
        A developed piece is laid out and painted lazily, in the event loop's next turns (the docks sized for
        the 3D view, the roll's lanes shown or hidden, two whole-window paints: 62 and 73 ms of GUI CPU at load 9): a
        watchdog started at once charges that to what it watches (issue 17: the loop's 114-465 ms "at Play")."""
        start, deadline, quiet = time.thread_time(), time.monotonic() + timeout_s, 0
        while quiet < 2:
            if time.monotonic() > deadline:
                raise AssertionError(f"the GUI thread never went idle in {timeout_s:.0f} s")
            before = time.thread_time()
            self.qtbot.wait(span_ms)
            quiet = quiet + 1 if time.thread_time() - before < quiet_s else 0
        return time.thread_time() - start

    def play_and_collect(self, window, receiver: Receiver, end_beats: float, timeout_s: float = 30,
                         tries: int = 3) -> list:
        """Play from the start to ``end_beats`` into ``receiver``; the note-ons received. A play during which
        JACK missed cycles can lose MIDI at the receiver whatever the studio did, so it is played again (up to
        ``tries`` times); the last play's notes are returned when JACK never kept time."""
        for _ in range(tries_allowed(tries)):
            before = self.jack_server.xruns() if self.jack_server is not None else 0
            got = self._play_once(window, receiver, end_beats, timeout_s)
            self.last_missed = self.jack_server.xruns() - before if self.jack_server is not None else 0
            if self.last_missed == 0:
                return got
        return got

    def _play_once(self, window, receiver: Receiver, end_beats: float, timeout_s: float) -> list:
        receiver.clear()
        window.bridge.set_range(0.0, end_beats)
        window.bridge.locate(0.0)
        window.bridge.play()
        self.qtbot.waitUntil(lambda: window.bridge.state == "playing", timeout=5_000)
        self.qtbot.waitUntil(lambda: window.bridge.state == "stopped", timeout=int(timeout_s * 1000))
        self.qtbot.wait(300)  # the last note-offs leave after the last tick
        return receiver.note_ons()

    def click_note(self, roll, start_beats: float, pitch: int, *, span: float = 6.0):
        """Click the note drawn at ``start_beats``/``pitch`` half a beat in, as a hand does (the view is
        moved to show it, ``span`` beats wide); the clicked note."""
        from PySide6.QtCore import QPointF, Qt

        roll.follow = False
        roll.notes_plot.setXRange(max(0, start_beats - span / 3), start_beats + 2 * span / 3, padding=0)
        roll.notes_plot.setYRange(pitch - 6, pitch + 6, padding=0)
        self.qtbot.wait(100)
        vb = roll.notes_plot.getViewBox()
        view_pos = roll.view.mapFromScene(vb.mapViewToScene(QPointF(start_beats + 0.5, pitch)))
        with self.qtbot.waitSignal(roll.noteClicked, timeout=3_000) as clicked:
            self.qtbot.mouseClick(roll.view.viewport(), Qt.MouseButton.LeftButton, pos=view_pos)
        return clicked.args[0]

    @staticmethod
    def expected_notes(window, start_beats: float, end_beats: float) -> list:
        """The offline render's notes starting in [start, end), in order."""
        from lsys_studio.music.events import Note

        return sorted((e for e in window.bridge.performance.events if isinstance(e, Note)
                       and start_beats - 1e-9 <= e.start_beats < end_beats - 1e-9),
                      key=lambda n: n.start_beats)


@pytest.fixture
def gui(qtbot, jack_server) -> Gui:
    return Gui(qtbot, jack_server)




def _run_queue_wait(pid: int | str = "self") -> float:
    """Seconds the threads of a process (this one by default) have spent runnable but not running
    (waiting for a CPU the machine gave to other work), summed, from /proc/PID/task/*/schedstat."""
    total = 0
    for stat in Path(f"/proc/{pid}/task").glob("*/schedstat"):
        try:
            total += int(stat.read_text().split()[1])
        except (OSError, IndexError, ValueError):  # a thread that just ended
            continue
    return total / 1e9


@pytest.fixture
def run_queue_wait():
    """``run_queue_wait(pid="self")``: seconds a process's threads have waited for a CPU so far."""
    return _run_queue_wait


def _x_server() -> int | None:
    """The pid of the Xvfb this test run started (the GUI thread waits for it when it paints)."""
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
            name, rest = text.split(")", 1)[0].split("(", 1)[1], text.rsplit(")", 1)[1]
        except (OSError, IndexError):
            continue
        if name == "Xvfb" and int(rest.split()[1]) == os.getpid():
            return int(stat.parent.name)
    return None


class _QueueWaits:
    """:func:`_run_queue_wait` for a watchdog that asks 200 times a second, on the GUI thread it watches: each
    thread's schedstat file stays open and is read again in place (globbing and opening them every beat cost the
    GUI thread 1.4 ms of CPU per beat, over a quarter of a CPU at 5 ms beats)."""

    def __init__(self, *pids: int | str) -> None:
        self.tasks = [f"/proc/{pid}/task" for pid in pids]
        self.files: dict[str, int] = {}

    def __call__(self) -> float:
        total = 0
        for tasks in self.tasks:
            for tid in os.listdir(tasks):
                key = f"{tasks}/{tid}"
                try:
                    fd = self.files.get(key)
                    if fd is None:
                        fd = self.files[key] = os.open(f"{key}/schedstat", os.O_RDONLY)
                    total += int(os.pread(fd, 128, 0).split()[1])
                except (OSError, IndexError, ValueError):  # a thread that just ended
                    fd = self.files.pop(key, None)
                    if fd is not None:
                        os.close(fd)
        return total / 1e9

    def close(self) -> None:
        for fd in self.files.values():
            os.close(fd)
        self.files.clear()


@pytest.fixture
def machine_wait(qapp):
    """``machine_wait()``: seconds this process's threads and the X server this run started have waited for a
    CPU so far (the GUI thread waits for the X server when it paints: a starved X server is the machine's load
    too, not the window's)."""
    x_server = _x_server()
    assert x_server is not None, "no Xvfb started by this test run"
    waits = _QueueWaits("self", x_server)
    yield waits
    waits.close()

