"""Ableton Link as a chaser and a master, on a real Link session object (LinkPython-extern) of this process
alone: piece beats from the session's bar line, its tempo as the speed, its start/stop; the master's tempo,
start and stop reach the session state."""

from __future__ import annotations

import time

from lsys_studio.devices.link_session import open_link
from lsys_studio.midi.link import LinkChase, LinkMaster, link_offset_ns
from lsys_studio.midi.mtc import ChaseState
from lsys_studio.timing.tempo import TempoMap


def _start(session, bpm: float, beat: float = 0.0) -> None:
    state = session.captureAppSessionState()
    now = session.clock().micros()
    state.setTempo(bpm, now)
    state.setIsPlayingAndRequestBeatAtTime(True, now, beat, 4.0)
    session.commitAppSessionState(state)


def test_link_clock_is_mapped_onto_the_monotonic_clock():
    session = open_link(120, enabled=False)
    a, b = link_offset_ns(session), link_offset_ns(session)
    assert abs(a - b) < 2_000_000  # the same mapping twice (Link's clock and ours tick together)


def test_chaser_follows_start_tempo_and_stop():
    session = open_link(120, enabled=False)
    chase = LinkChase(session, TempoMap([(0, 60)]))  # the piece at 60 bpm: the session's 120 plays it twice as fast
    assert chase.position()[0] == ChaseState.STOPPED
    _start(session, 120)
    epoch = chase.epoch
    state, seconds, speed = chase.position()
    assert state == ChaseState.LOCKED and chase.epoch == epoch + 1
    assert abs(speed - 2.0) < 1e-9
    t = time.monotonic_ns()
    playing, beats, bpm = chase.beats(t)
    later = chase.beats(t + 500_000_000)[1]
    assert playing and bpm == 120 and abs((later - beats) - 1.0) < 2e-3  # one beat per half second (to 1 ms, however loaded)
    assert abs(chase.position(t)[1] - beats) < 1e-3  # at 60 bpm, piece seconds are piece beats
    state = session.captureAppSessionState()
    state.setTempo(90, session.clock().micros())
    session.commitAppSessionState(state)
    assert abs(chase.position()[2] - 1.5) < 1e-9
    state = session.captureAppSessionState()
    state.setIsPlaying(False, session.clock().micros())
    session.commitAppSessionState(state)
    assert chase.position()[0] == ChaseState.STOPPED and chase.epoch == epoch + 2


def test_piece_beat_zero_is_the_bar_line_where_the_session_started():
    session = open_link(120, enabled=False)
    _start(session, 120, beat=0.0)
    chase = LinkChase(session, TempoMap([(0, 120)]))
    state = session.captureAppSessionState()
    began = state.beatAtTime(state.timeForIsPlaying(), 4.0)
    _playing, beats, _ = chase.beats()
    now = session.captureAppSessionState().beatAtTime(session.clock().micros(), 4.0)
    assert abs((now - beats) % 4.0) < 1e-3 or abs((now - beats) % 4.0 - 4.0) < 1e-3  # origin on a bar line
    assert began <= now - beats <= began + 8.0  # that bar, or the next when it was too near
    assert beats < 0  # a count-in: the piece's first beat is still ahead


def test_master_sets_tempo_start_and_stop():
    session = open_link(120, enabled=False)
    master = LinkMaster(session)
    at = time.monotonic_ns() + 10_000_000
    master.start(0, 97, at)
    state = session.captureAppSessionState()
    assert state.isPlaying() and abs(state.tempo() - 97) < 1e-9
    master.post(140, at + 1_000_000)
    assert abs(session.captureAppSessionState().tempo() - 140) < 1e-9
    master.stop()
    assert not session.captureAppSessionState().isPlaying() and not master.rolling
