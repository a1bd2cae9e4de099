"""The studio process set up so the GUI thread answers within 50 ms while other threads work (one place).

Python runs one thread at a time (the GIL). Measured while the studio plays (issue 17, 21), two things kept
the GUI thread waiting for it, beside the machine's own load:

* **the cyclic garbage collector**: a full (generation 2) collection scans every object tracked since the
  last ``gc.freeze()`` in one C call that never lets another thread run. A 128 x 128 reaction-diffusion
  world is 65 000 objects, and the Conductor's seek snapshots hold a copy of it every 16 beats, so a full
  pass over the 300 000 - 570 000 objects of a played grid held the GIL 110-330 ms, on whatever thread
  allocated last (mostly the Conductor's, as it copies a snapshot at Play). Automatic full collections
  are therefore off in the studio (young generations still run: they scan only recent objects); the
  studio collects in full itself when a piece has been developed (the window is redrawn then anyway),
  before freezing what is alive, and as a safety valve when much garbage may have piled up (old worlds
  left by seeks and loop wraps are freed only by a full collection).
* **the switch interval**: a thread that wants the GIL waits until the holder has run for
  ``sys.getswitchinterval()`` (5 ms by default). The GUI thread takes it again for every event it hands
  to Python, so beside a thread computing in Python (the Conductor copying a world, the render thread
  preparing a scene) each repaint waited up to 5 ms many times over. The studio uses 0.5 ms.
"""

from __future__ import annotations

import gc
import sys

from PySide6.QtCore import QObject, QTimer

__all__ = ["GcPolicy", "SWITCH_INTERVAL_S", "VALVE_GEN1_PASSES"]

SWITCH_INTERVAL_S = 0.0005  # how long a thread keeps the GIL when another asks for it
VALVE_GEN1_PASSES = 200  # young collections since the last full one (~1.4 M objects) before one is forced
VALVE_CHECK_MS = 2_000
_NEVER = 2 ** 30  # a generation-2 threshold no count reaches


class GcPolicy(QObject):
    """Owns the process's garbage collection and GIL switch interval while a studio window is open.

    ``piece_ready()`` when a development is shown (a full collection, then everything alive is frozen: long
    lived, never scanned again; reference counting still frees it); ``close()`` puts the defaults back."""

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.full_collections = 0  # those this window ran (piece ready, valve)
        if not _open:  # the first window: keep the process's own settings for when the last one closes
            _saved[:] = [gc.get_threshold(), sys.getswitchinterval()]
            gc.set_threshold(_saved[0][0], _saved[0][1], _NEVER)
            gc.enable()
            sys.setswitchinterval(SWITCH_INTERVAL_S)
        _open.add(self)
        self._valve = QTimer(self)
        self._valve.setInterval(VALVE_CHECK_MS)
        self._valve.timeout.connect(self._check_valve)
        self._valve.start()

    def piece_ready(self) -> None:
        """A new development is on show: collect the garbage of the old one (what the last freeze kept
        too), then freeze what lives."""
        gc.unfreeze()
        gc.collect()
        gc.freeze()
        self.full_collections += 1

    def _check_valve(self) -> None:
        if gc.get_count()[2] >= VALVE_GEN1_PASSES:
            gc.collect()  # rare: a long play of a big grid that seeks or loops (each wrap drops a world)
            self.full_collections += 1

    def close(self) -> None:
        """The window closes; the last one puts the process's collector and switch interval back."""
        self._valve.stop()
        if self not in _open:
            return
        _open.discard(self)
        if not _open:
            gc.unfreeze()
            gc.set_threshold(*_saved[0])
            sys.setswitchinterval(_saved[1])


_open: set[GcPolicy] = set()  # the policies of the windows open now
_saved: list = []  # (gc thresholds, switch interval) from before the first window
