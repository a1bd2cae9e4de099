"""Fixtures for the Conductor tests (tests/playback, tests/cli): test pieces, a MIDI receiver model, the
``live`` helpers and ``jack_retry``; the JACK peers come from :mod:`support.jack_fixtures`.
"""

from __future__ import annotations

import importlib.util
import time
from collections import Counter
from pathlib import Path

import mido
import pytest

from support.jack_fixtures import tries_allowed
from support.paths import REPO

REPO = REPO
GRAMMARS = REPO / "grammars"


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module



#: A stochastic walk of quarter notes at 240 bpm for 150 s: long enough for a jump to 01:02:00:00 from a
#: start at 01:00:01:00, and random, so a relocation that lost the generator's state would be heard.
WALK = ("set bpm = 240; set steps = 200;\naxiom: C D E;\nC -> D : 1/2; C -> E : 1/2;\nD -> E : 1/2; D -> F : 1/2;\n"
        "E -> F; F -> G : 1/3; F -> C : 2/3; G -> A; A -> B; B -> C;\n")

#: The same walk in sixteenths at 960 bpm: 64 notes a second, 150 beats in 9.4 s.
FAST = WALK.replace("set bpm = 240;", "set bpm = 960;").replace("axiom: C D E;", "axiom: SN C D E;")

#: Tempo changes inside the piece (the player's bpm command): events land at the seconds the file says.
TEMPO_CHANGES = "set steps = 3;\naxiom: C D bpm(240) E F bpm(60) G;\nC -> C D;\n"



def model(text_or_path):
    from lsys_studio import load

    return load(text_or_path if not isinstance(text_or_path, Path) else str(text_or_path))


def development(text_or_path, **options):
    from lsys_studio.interpret.select import development_for

    return development_for(model(text_or_path), **options)


def offline(text_or_path, **options):
    """The offline render (the Conductor's free-run path) of a program."""
    from lsys_studio.playback.conductor import Conductor

    return Conductor(development(text_or_path, **options)).render()


class Recorder:
    """A Sender for the scheduler that keeps (monotonic ns, message): a receiver without a port."""

    def __init__(self) -> None:
        self.got: list[tuple[int, mido.Message]] = []

    def send(self, message: mido.Message) -> bool:
        self.got.append((time.monotonic_ns(), message))
        return True

    def messages(self) -> list[mido.Message]:
        return [m for _, m in self.got]


def sounding(messages) -> int:
    """How many notes a synthesiser that heard ``messages`` would still be playing."""
    held: Counter = Counter()
    for m in messages:
        if m.type == "note_on" and m.velocity:
            held[(m.channel, m.note)] += 1
        elif m.type in ("note_on", "note_off"):
            held[(m.channel, m.note)] = max(0, held[(m.channel, m.note)] - 1)
        elif m.type == "control_change" and m.control == 123:
            held = Counter({k: n for k, n in held.items() if k[0] != m.channel})
    return sum(held.values())


def received(report) -> list[tuple[int, mido.Message]]:
    """A receiver peer's JSON as (ns, message)."""
    return [(t, mido.Message.from_bytes(bytes.fromhex(h))) for t, h in report]


def note_ons(pairs):
    return [(t, m) for t, m in pairs if m.type == "note_on" and m.velocity]


def chase(jack_peers, name: str, plan: list[dict], piece: str, sync: str = "mtc", **options):
    """Play ``piece`` into a receiver peer, chasing (``sync`` mtc or clock) a DAW peer that plays ``plan``; the DAW's
    report, what the receiver got as (ns, message), the Conductor's notifications as (ns, kind, payload),
    and whether its worker was still alive at the end."""
    import json

    from lsys_studio.devices.midi_ports import MidiInput, MidiOutput
    from lsys_studio.playback.conductor import Conductor

    seen = []
    with jack_peers.peer("receive", f"{name}-recv") as recv, \
            jack_peers.peer("daw", f"{name}-daw", json.dumps(plan)) as daw:
        out = MidiOutput(f"{name}-recv:in")
        c = Conductor(development(piece), output=out, midi_input=MidiInput, **options)
        c.add_observer(lambda kind, payload: seen.append((time.monotonic_ns(), kind, payload)))
        c.prepare()
        c.set_sync(sync, f"{name}-daw:mtc")
        c.play()
        c.sync()
        daw.stdin.write("go\n")
        daw.stdin.flush()
        report = json.loads(daw.stdout.readline())
        time.sleep(0.8)  # free-wheel, then stop
        alive = c._thread.is_alive()
        c.close()
        out.close()
        return report, received(jack_peers.finish(recv)), seen, alive


class Live:
    WALK, FAST, TEMPO_CHANGES, GRAMMARS = WALK, FAST, TEMPO_CHANGES, GRAMMARS
    Recorder = Recorder
    model = staticmethod(model)
    development = staticmethod(development)
    offline = staticmethod(offline)
    sounding = staticmethod(sounding)
    received = staticmethod(received)
    note_ons = staticmethod(note_ons)
    chase = staticmethod(chase)


@pytest.fixture(scope="session")
def live() -> type[Live]:
    return Live


@pytest.fixture
def jack_retry(jack_server):
    """``jack_retry(run, check, tries=3)``: ``run()`` until ``check(result, missed)`` returns None (the
    result is returned). A failed check is retried only if JACK clients missed cycles during the run: a
    missed cycle loses its MIDI whatever LSys Studio does, so such a run says nothing about it."""

    def missed() -> int:
        return jack_server.xruns()

    def attempt(run, check, tries: int = 3):
        tries = tries_allowed(tries)
        for i in range(tries):
            before = missed()
            result = run()
            lost = missed() - before
            problem = check(result, lost)
            if problem is None:
                return result
            if not lost or i == tries - 1:
                pytest.fail(f"{problem} ({lost} JACK cycles missed)", pytrace=False)
        raise AssertionError("unreachable")

    return attempt
