"""MIDI for the engine: message layouts, ports (ALSA or JACK), the real-time scheduler, MTC and MIDI clock,
and the sync links the Conductor drives (MTC and clock masters, clock chase).

Goes through mido with the python-rtmidi backend; the pure parts (codecs, chaser, follower) take
injected clocks so they are tested without ports.
"""

from lsys_studio.midi.clock import PPQ, ClockFollower, ClockGenerator, FollowPosition
from lsys_studio.midi.mtc import ChasePosition, ChaseState, MtcChaser, MtcGenerator
from lsys_studio.midi.scheduler import Scheduler
from lsys_studio.midi.sync import ClockChase, ClockMaster, MtcMaster, SyncLinks

__all__ = [
    "PPQ",
    "ChasePosition",
    "ChaseState",
    "ClockChase",
    "ClockFollower",
    "ClockGenerator",
    "ClockMaster",
    "FollowPosition",
    "MtcChaser",
    "MtcGenerator",
    "MtcMaster",
    "Scheduler",
    "SyncLinks",
]
