"""SMPTE timecode (ANSI/SMPTE 12M) at 24, 25, 29.97 drop-frame, 29.97 non-drop and 30 fps.

Integer frame arithmetic, so drop-frame labels are exact: at 29.97 df the labels ;00 and ;01 are
skipped at the start of every minute except each tenth. Seconds are *real* seconds (a 29.97 frame
lasts 1001/30000 s), the time base a DAW's timeline and MIDI Time Code run on. Timecode is a 24-hour
clock: frame counts wrap at 24 hours.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from enum import Enum
from fractions import Fraction

from lsys_studio.timing.tempo import Number, TimingError, as_fraction

__all__ = [
    "SUBFRAMES_PER_FRAME",
    "FrameRate",
    "Timecode",
    "frames_to_hmsf",
    "hmsf_to_frames",
    "parse_timecode",
]

SUBFRAMES_PER_FRAME = 100


class FrameRate(Enum):
    """A timecode rate: ``nominal`` frames per labelled second, ``fps`` real frames per second, ``drop``."""

    FPS_24 = ("24", 24, Fraction(24), False)
    FPS_25 = ("25", 25, Fraction(25), False)
    FPS_2997_DF = ("29.97df", 30, Fraction(30000, 1001), True)
    FPS_2997_NDF = ("29.97", 30, Fraction(30000, 1001), False)
    FPS_30 = ("30", 30, Fraction(30), False)

    def __init__(self, label: str, nominal: int, fps: Fraction, drop: bool) -> None:
        self.label = label
        self.nominal = nominal
        self.fps = fps
        self.drop = drop

    @property
    def frame_seconds(self) -> Fraction:
        """Real duration of one frame in seconds."""
        return 1 / self.fps

    @property
    def frames_per_day(self) -> int:
        """Frames in 24 hours of labels (the wrap-around point)."""
        return _DAY[self]

    @classmethod
    def parse(cls, text: str | int | float) -> FrameRate:
        """Rate from a user string: ``24``, ``25``, ``29.97df`` (or ``df``, ``29.97d``), ``29.97``, ``30``."""
        key = str(text).strip().lower().replace(" ", "").replace("-", "").replace("_", "")
        key = key.replace("2997", "29.97").replace("ndf", "").replace("nd", "")
        aliases = {"df": "29.97df", "29.97d": "29.97df", "29.97drop": "29.97df", "24.0": "24", "25.0": "25",
                   "30.0": "30"}
        key = aliases.get(key, key)
        for rate in cls:
            if rate.label == key:
                return rate
        labels = ", ".join(r.label for r in cls)
        raise TimingError(f"unknown frame rate {text!r}; choose one of {labels}")

    def __str__(self) -> str:
        return self.label


def hmsf_to_frames(hours: int, minutes: int, seconds: int, frames: int, rate: FrameRate) -> int:
    """Frame count since 00:00:00:00 of a timecode label (drop-frame labels skip frames)."""
    n = ((hours * 60 + minutes) * 60 + seconds) * rate.nominal + frames
    if rate.drop:
        total_minutes = hours * 60 + minutes
        n -= 2 * (total_minutes - total_minutes // 10)
    return n


def frames_to_hmsf(count: int, rate: FrameRate) -> tuple[int, int, int, int]:
    """Timecode label ``(h, m, s, f)`` of a frame count, wrapped to 24 hours."""
    count %= _DAY[rate]
    if rate.drop:
        tens, rest = divmod(count, 17982)  # frames in ten drop-frame minutes
        count += 18 * tens + (2 * ((rest - 2) // 1798) if rest >= 2 else 0)
    nominal = rate.nominal
    seconds, frames = divmod(count, nominal)
    minutes, seconds = divmod(seconds, 60)
    hours, minutes = divmod(minutes, 60)
    return hours, minutes, seconds, frames


_DAY = {rate: hmsf_to_frames(24, 0, 0, 0, rate) for rate in FrameRate}


@dataclass(frozen=True, slots=True)
class Timecode:
    """One SMPTE label ``hh:mm:ss:ff.sf`` at a frame rate (100 subframes per frame)."""

    hours: int
    minutes: int
    seconds: int
    frames: int
    subframes: int = 0
    rate: FrameRate = FrameRate.FPS_25

    def __post_init__(self) -> None:
        if not (0 <= self.hours < 24 and 0 <= self.minutes < 60 and 0 <= self.seconds < 60
                and 0 <= self.frames < self.rate.nominal and 0 <= self.subframes < SUBFRAMES_PER_FRAME):
            raise TimingError(f"timecode {self._text(True)} is out of range at {self.rate} fps")
        if self.rate.drop and self.seconds == 0 and self.frames < 2 and self.minutes % 10:
            raise TimingError(f"timecode {self._text(True)} does not exist in drop-frame (frames 0 and 1 "
                             "are skipped at each minute not divisible by ten)")

    # --- conversions -------------------------------------------------------------------------------
    @classmethod
    def from_frames(cls, count: int, rate: FrameRate = FrameRate.FPS_25, subframes: int = 0) -> Timecode:
        """The label of frame ``count`` (wrapped to 24 hours)."""
        return cls(*frames_to_hmsf(count, rate), subframes, rate)

    @classmethod
    def from_seconds(cls, seconds: Number, rate: FrameRate = FrameRate.FPS_25) -> Timecode:
        """The label current at real ``seconds`` (floored to the subframe)."""
        subframes = math.floor(as_fraction(seconds) * rate.fps * SUBFRAMES_PER_FRAME)
        count, sub = divmod(subframes, SUBFRAMES_PER_FRAME)
        return cls.from_frames(count, rate, sub)

    @property
    def frame_count(self) -> int:
        """Frames since 00:00:00:00."""
        return hmsf_to_frames(self.hours, self.minutes, self.seconds, self.frames, self.rate)

    def to_seconds(self) -> Fraction:
        """Exact real seconds since 00:00:00:00, subframes included."""
        return (self.frame_count + Fraction(self.subframes, SUBFRAMES_PER_FRAME)) / self.rate.fps

    def with_rate(self, rate: FrameRate) -> Timecode:
        """The label at ``rate`` of the same real time."""
        return Timecode.from_seconds(self.to_seconds(), rate)

    # --- arithmetic ----------------------------------------------------------------------------------
    def __add__(self, frames: int) -> Timecode:
        if not isinstance(frames, int):
            return NotImplemented
        return Timecode.from_frames(self.frame_count + frames, self.rate, self.subframes)

    def __sub__(self, other: int | Timecode) -> Timecode | int:
        if isinstance(other, Timecode):
            if other.rate is not self.rate:
                raise TimingError("cannot subtract timecodes at different frame rates")
            return self.frame_count - other.frame_count
        if isinstance(other, int):
            return self + (-other)
        return NotImplemented

    def _key(self) -> tuple[int, int]:
        return self.frame_count, self.subframes

    def __lt__(self, other: Timecode) -> bool:
        return self._key() < other._key()

    def __le__(self, other: Timecode) -> bool:
        return self._key() <= other._key()

    # --- display -------------------------------------------------------------------------------------
    def _text(self, subframes: bool) -> str:
        sep = ";" if self.rate.drop else ":"
        text = f"{self.hours:02d}:{self.minutes:02d}:{self.seconds:02d}{sep}{self.frames:02d}"
        return f"{text}.{self.subframes:02d}" if subframes else text

    def format(self, subframes: bool | None = None) -> str:
        """``hh:mm:ss:ff`` (``;ff`` in drop-frame), ``.sf`` appended when asked or when non-zero."""
        return self._text(self.subframes != 0 if subframes is None else subframes)

    def __str__(self) -> str:
        return self.format()


_TC = re.compile(r"\s*(\d{1,2})[:;](\d{1,2})[:;](\d{1,2})([:;])(\d{1,2})(?:\.(\d{1,2}))?\s*")


def parse_timecode(text: str, rate: FrameRate | str | None = None) -> Timecode:
    """Timecode from ``hh:mm:ss:ff[.sf]``; ``;`` before the frames means drop-frame.

    Without ``rate``, ``;`` selects 29.97 df and ``:`` selects 25 fps. A ``;`` with a non-drop ``rate``
    is an error, so a drop-frame label is never read at the wrong rate.
    """
    match = _TC.fullmatch(text)
    if not match:
        raise TimingError(f"not a timecode: {text!r} (expected hh:mm:ss:ff, or hh:mm:ss;ff for drop-frame)")
    h, m, s, sep, f, sf = match.groups()
    drop_sign = sep == ";"
    if rate is None:
        fr = FrameRate.FPS_2997_DF if drop_sign else FrameRate.FPS_25
    else:
        fr = rate if isinstance(rate, FrameRate) else FrameRate.parse(rate)
        if drop_sign and not fr.drop:
            raise TimingError(f"{text!r} is a drop-frame label (';') but the rate is {fr}")
    return Timecode(int(h), int(m), int(s), int(f), int(sf or 0), fr)
