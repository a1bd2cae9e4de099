"""Time for the engine: tempo map (beats <-> seconds), SMPTE timecode, and the tickers that drive playback.

Musical time is exact (``Fraction`` beats); real time is integer nanoseconds on a monotonic clock.
"""

from lsys_studio.timing.tempo import (
    DEFAULT_BPM,
    NS_PER_SECOND,
    TICKS_PER_BEAT,
    Meter,
    TempoChange,
    TempoMap,
    TimeSignature,
    as_fraction,
    format_bbt,
    ns_to_seconds,
    parse_bbt,
    seconds_to_ns,
)

__all__ = [
    "DEFAULT_BPM",
    "NS_PER_SECOND",
    "TICKS_PER_BEAT",
    "Meter",
    "TempoChange",
    "TempoMap",
    "TimeSignature",
    "as_fraction",
    "format_bbt",
    "ns_to_seconds",
    "parse_bbt",
    "seconds_to_ns",
]
