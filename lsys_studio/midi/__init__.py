"""MIDI for the engine: message layouts, ports (ALSA or JACK), the real-time scheduler, MTC and MIDI clock.

Goes through mido with the python-rtmidi backend; the pure parts (codecs, chaser, follower) take
injected clocks so they are tested without ports.
"""

from lsys_studio.midi.clock import PPQ, ClockFollower, ClockGenerator, FollowPosition
from lsys_studio.midi.mtc import ChasePosition, ChaseState, MtcChaser, MtcGenerator

__all__ = [
    "PPQ",
    "ChasePosition",
    "ChaseState",
    "ClockFollower",
    "ClockGenerator",
    "FollowPosition",
    "MtcChaser",
    "MtcGenerator",
]
