"""Time for the engine: tempo map (beats <-> seconds), SMPTE timecode, and the tickers that drive playback.

Musical time is exact (``Fraction`` beats); real time is integer nanoseconds on a monotonic clock.
"""

from lsys_studio.timing.smpte import (
    SUBFRAMES_PER_FRAME,
    FrameRate,
    Timecode,
    frames_to_hmsf,
    hmsf_to_frames,
    parse_timecode,
)
from lsys_studio.timing.tempo import (
    DEFAULT_BPM,
    NS_PER_SECOND,
    TICKS_PER_BEAT,
    TempoChange,
    TempoMap,
    TimingError,
    as_fraction,
    ns_to_seconds,
    seconds_to_ns,
)
from lsys_studio.timing.tickers import (
    Clock,
    DelayLockedLoop,
    FreeRunTicker,
    ManualClock,
    MonotonicClock,
    MtcTicker,
    RealTimeTicker,
    Tick,
    Ticker,
)

__all__ = [
    "DEFAULT_BPM",
    "NS_PER_SECOND",
    "SUBFRAMES_PER_FRAME",
    "TICKS_PER_BEAT",
    "Clock",
    "DelayLockedLoop",
    "FrameRate",
    "FreeRunTicker",
    "ManualClock",
    "MonotonicClock",
    "MtcTicker",
    "RealTimeTicker",
    "TempoChange",
    "TempoMap",
    "Tick",
    "Ticker",
    "Timecode",
    "TimingError",
    "as_fraction",
    "frames_to_hmsf",
    "hmsf_to_frames",
    "ns_to_seconds",
    "parse_timecode",
    "seconds_to_ns",
]
