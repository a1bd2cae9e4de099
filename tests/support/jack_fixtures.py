"""Fixtures for the real-JACK MIDI tests: the peer processes and a way to discount CPU-starved runs.

``jack_peer.py`` (the peers, their encoder and the helpers that drive them) is also a script the peers run
as, so it is loaded by path and handed out as the ``jack_peers`` fixture.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def jack_peers():
    """The ``jack_peer`` module: ``peer(...)``, ``finish(proc)``, ``chase_daw(...)``, and the DAW's encoder."""
    spec = importlib.util.spec_from_file_location("jack_peer", Path(__file__).with_name("jack_peer.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def attempt_cleanly(jack_server):
    """``attempt_cleanly(fn, tries=4)``: run ``fn()`` until no JACK client missed a cycle; (result, missed).

    A missed cycle (jackd logs an XRun: a client not finished, or the driver late) loses that cycle's MIDI whatever the
    code under test does: on a CPU-starved machine such a run says nothing about LSys Studio.
    """

    def missed() -> int:
        return jack_server.xruns()

    def attempt(fn, tries: int = 4):
        for i in range(tries):
            before = missed()
            result = fn()
            lost = missed() - before
            if lost == 0 or i == tries - 1:
                return result, lost
        raise AssertionError("unreachable")

    return attempt
