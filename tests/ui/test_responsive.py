"""ui/responsive.py: while a studio window is open no automatic full garbage collection can stop every
thread (young generations still run), a full one runs when a piece is ready (and frees cycles an earlier
freeze kept), the GIL changes hands after 1 ms; the last window to close puts the process's settings back."""

import gc
import sys
import weakref

from ui.responsive import SWITCH_INTERVAL_S, GcPolicy


class Node:
    def __init__(self):
        self.me = self  # a reference cycle: only the cyclic collector frees it


def test_the_policy_holds_while_a_window_is_open_and_is_undone_by_the_last(qapp):
    before = gc.get_threshold(), sys.getswitchinterval()
    first, second = GcPolicy(), GcPolicy()
    try:
        assert gc.get_threshold()[:2] == before[0][:2] and gc.get_threshold()[2] >= 2 ** 30
        assert sys.getswitchinterval() == SWITCH_INTERVAL_S and gc.isenabled()
        frozen = Node()
        kept = weakref.ref(frozen)
        gc.freeze()  # as an earlier piece_ready did: the cycle became permanent
        del frozen
        gc.collect()
        assert kept() is not None  # a freeze keeps it from the collector
        young = weakref.ref(Node())
        first.piece_ready()
        assert kept() is None and young() is None  # freed by the studio's own full collection
        assert first.full_collections == 1 and gc.get_freeze_count() > 0
        first.close()
        assert gc.get_threshold()[2] >= 2 ** 30  # another window is still open
    finally:
        first.close()
        second.close()
    assert (gc.get_threshold(), sys.getswitchinterval()) == before
    assert gc.get_freeze_count() == 0
