"""Music theory the player and the exporters share: note names, duration constants and keys.

Note names follow the thesis notation (11.6.2): letters A–G (case is the player's business), ``#`` sharp,
``&`` flat, ``@`` natural and an optional register digit, with C4 = MIDI 60. Durations are in beats
(quarter note = 1.0), named as in Appendix B. Keys are counted in sharps (negative = flats) like MIDI.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = [
    "WN", "HN", "QN", "EN", "SN", "TN", "XN",
    "DURATIONS", "DURATION_TABLE",
    "dotted", "triplet", "tuplet",
    "NoteName", "parse_note_name", "note_to_midi", "midi_to_name", "pitch_class_name",
    "DEFAULT_REGISTER", "MIDDLE_C",
    "MAJOR", "MINOR", "MODES", "Key",
]

# --- durations (Appendix B), in beats -------------------------------------------------------------

WN = 4.0
HN = 2.0
QN = 1.0
EN = 0.5
SN = 0.25
TN = 0.125
XN = 0.0625

#: Appendix B's global duration identifiers, longest first.
DURATIONS: dict[str, float] = {"WN": WN, "HN": HN, "QN": QN, "EN": EN, "SN": SN, "TN": TN, "XN": XN}

#: The indexed duration table of Figure 11-5: index 0 = whole note … 6 = sixty-fourth note.
DURATION_TABLE: tuple[float, ...] = tuple(DURATIONS.values())


def dotted(duration_beats: float, dots: int = 1) -> float:
    """A duration with ``dots`` augmentation dots (one dot adds half, two add three quarters)."""
    if dots < 0:
        raise ValueError(f"dots must be >= 0, not {dots}")
    return duration_beats * (2.0 - 0.5 ** dots)


def tuplet(duration_beats: float, actual: int, normal: int) -> float:
    """A duration inside an ``actual``:``normal`` tuplet (``actual`` notes in the time of ``normal``)."""
    if actual <= 0 or normal <= 0:
        raise ValueError(f"tuplet ratio must be positive, not {actual}:{normal}")
    return duration_beats * normal / actual


def triplet(duration_beats: float) -> float:
    """A triplet duration: three in the time of two."""
    return tuplet(duration_beats, 3, 2)


# --- note names -----------------------------------------------------------------------------------

MIDDLE_C = 60
DEFAULT_REGISTER = 4
_LETTER_PC = {"C": 0, "D": 2, "E": 4, "F": 5, "G": 7, "A": 9, "B": 11}
_ACCIDENTAL_ALTER = {"#": 1, "&": -1, "@": 0}
_NOTE_RE = re.compile(r"([A-Ga-g])([#&]+|@)?([0-9])?\Z")


@dataclass(frozen=True, slots=True)
class NoteName:
    """A parsed note name: letter (upper case), accidental text (``"#"``, ``"&&"``, ``"@"`` or ``""``),
    register (``None`` when the name gave none) and whether the letter was written in upper case."""

    letter: str
    accidental: str = ""
    register: int | None = None
    upper: bool = True

    @property
    def alter(self) -> int:
        """Semitones the accidental adds (a natural or no accidental adds 0)."""
        return sum(_ACCIDENTAL_ALTER[c] for c in self.accidental)

    @property
    def step(self) -> int:
        """Diatonic step of the letter: C = 0 … B = 6."""
        return "CDEFGAB".index(self.letter)

    def pitch(self, register: int = DEFAULT_REGISTER, key: Key | None = None) -> int:
        """MIDI pitch; the name's own register wins over ``register``. With a ``key``, a letter without
        accidental takes the key signature's accidental (``@`` forces the natural)."""
        reg = self.register if self.register is not None else register
        alter = self.alter
        if key is not None and not self.accidental:
            alter = key.signature_alter(self.letter)
        value = (reg + 1) * 12 + _LETTER_PC[self.letter] + alter
        if not 0 <= value <= 127:
            raise ValueError(f"note {self} in register {reg} is outside MIDI range 0-127")
        return value

    def __str__(self) -> str:
        reg = "" if self.register is None else str(self.register)
        return f"{self.letter if self.upper else self.letter.lower()}{self.accidental}{reg}"


def parse_note_name(text: str) -> NoteName:
    """Parse ``C#4``, ``e&``, ``B@3``, ``C``; raise ValueError for anything else."""
    m = _NOTE_RE.match(text)
    if m is None:
        raise ValueError(f"not a note name: {text!r} (expected a letter A-G, optional # & @, optional 0-9)")
    letter, acc, reg = m.groups()
    return NoteName(letter.upper(), acc or "", None if reg is None else int(reg), letter.isupper())


def note_to_midi(text: str, register: int = DEFAULT_REGISTER, key: Key | None = None) -> int:
    """MIDI pitch of a note name (``"C4"`` = 60; a name without digit uses ``register``)."""
    return parse_note_name(text).pitch(register, key)


_SHARP_NAMES = ("C", "C#", "D", "D#", "E", "F", "F#", "G", "G#", "A", "A#", "B")
_FLAT_NAMES = ("C", "D&", "D", "E&", "E", "F", "G&", "G", "A&", "A", "B&", "B")


def pitch_class_name(pc: int, prefer_flats: bool = False) -> str:
    """Thesis-notation name of a pitch class 0–11 (``&`` for flats)."""
    return (_FLAT_NAMES if prefer_flats else _SHARP_NAMES)[pc % 12]


def midi_to_name(pitch: int, prefer_flats: bool = False) -> str:
    """Thesis-notation name with register: 60 -> ``"C4"``, 61 -> ``"C#4"`` (or ``"D&4"``)."""
    if not 0 <= pitch <= 127:
        raise ValueError(f"MIDI pitch {pitch} outside 0-127")
    return f"{pitch_class_name(pitch, prefer_flats)}{pitch // 12 - 1}"


# --- keys -----------------------------------------------------------------------------------------

MAJOR = "major"
MINOR = "minor"
MODES = (MAJOR, MINOR)
_SCALES = {MAJOR: (0, 2, 4, 5, 7, 9, 11), MINOR: (0, 2, 3, 5, 7, 8, 10)}
_SHARP_ORDER = "FCGDAEB"
#: Tonic letter+accidental of major keys by sharps count -7..7; relative minor is a minor third below.
_MAJOR_TONICS = ("C&", "G&", "D&", "A&", "E&", "B&", "F", "C", "G", "D", "A", "E", "B", "F#", "C#")
_MINOR_TONICS = ("A&", "E&", "B&", "F", "C", "G", "D", "A", "E", "B", "F#", "C#", "G#", "D#", "A#")


@dataclass(frozen=True, slots=True)
class Key:
    """A key signature: ``sharps`` in -7..7 (negative = flats) and ``mode`` major or minor."""

    sharps: int = 0
    mode: str = MAJOR

    def __post_init__(self) -> None:
        if not -7 <= self.sharps <= 7:
            raise ValueError(f"key signature sharps must be in -7..7, not {self.sharps}")
        if self.mode not in MODES:
            raise ValueError(f"key mode must be 'major' or 'minor', not {self.mode!r}")

    @classmethod
    def from_tonic(cls, tonic: str, mode: str = MAJOR) -> Key:
        """The key whose tonic is named ``tonic`` (``"E&"``, ``"f#"``) in ``mode``."""
        name = parse_note_name(tonic)
        wanted = f"{name.letter}{name.accidental.replace('@', '')}"
        table = _MAJOR_TONICS if mode == MAJOR else _MINOR_TONICS
        if mode not in MODES:
            raise ValueError(f"key mode must be 'major' or 'minor', not {mode!r}")
        if wanted not in table:
            raise ValueError(f"no {mode} key signature with tonic {tonic!r}")
        return cls(table.index(wanted) - 7, mode)

    @property
    def tonic_name(self) -> str:
        """Tonic in thesis notation, e.g. ``"E&"``."""
        return (_MAJOR_TONICS if self.mode == MAJOR else _MINOR_TONICS)[self.sharps + 7]

    @property
    def tonic_pc(self) -> int:
        """Tonic pitch class 0–11."""
        return (7 * self.sharps + (0 if self.mode == MAJOR else 9)) % 12

    @property
    def scale(self) -> tuple[int, ...]:
        """The seven pitch classes of the (natural) scale, from the tonic."""
        return tuple((self.tonic_pc + s) % 12 for s in _SCALES[self.mode])

    def signature_alter(self, letter: str) -> int:
        """Semitones the key signature applies to a letter (F in G major -> +1)."""
        letter = letter.upper()
        if self.sharps > 0 and letter in _SHARP_ORDER[: self.sharps]:
            return 1
        if self.sharps < 0 and letter in _SHARP_ORDER[::-1][: -self.sharps]:
            return -1
        return 0

    def degree_pitch(self, degree: int, register: int = DEFAULT_REGISTER) -> int:
        """MIDI pitch of scale degree ``degree`` (1 = tonic; 8 = tonic an octave up; 0, -1 … go down)
        with the tonic in ``register``."""
        index = degree - 1
        octave, step = divmod(index, 7)
        return (register + 1 + octave) * 12 + self.tonic_pc + _SCALES[self.mode][step]

    def transpose(self, pitch: int, interval: int, alteration: int = 0) -> int:
        """Move ``pitch`` by a diatonic ``interval`` in this key (3 = up a third, -2 = down a second,
        1, 0 and -1 = unison) then by ``alteration`` semitones (1 augmented, -1 diminished).
        A pitch outside the scale keeps its chromatic offset from the scale note below it."""
        steps = interval - 1 if interval > 0 else (interval + 1 if interval < 0 else 0)
        rel = pitch - self.tonic_pc
        octave, pc = divmod(rel, 12)
        scale = _SCALES[self.mode]
        index = max(i for i, s in enumerate(scale) if s <= pc)
        chroma = pc - scale[index]
        o2, i2 = divmod(index + steps, 7)
        return self.tonic_pc + (octave + o2) * 12 + scale[i2] + chroma + alteration

    def relative(self, fifths: int) -> Key:
        """The key ``fifths`` steps round the circle of fifths (clamped to -7..7), same mode."""
        return Key(max(-7, min(7, self.sharps + fifths)), self.mode)


#: Event tokens of what sounds (thesis 11.6.3): a rest, and '.', a note whose pitch only the player knows.
REST = ("rest",)
UNKNOWN = ("note", None, None)
LETTER_PC = {"C": 0, "D": 2, "E": 4, "F": 5, "G": 7, "A": 9, "B": 11}


def sound_token(name: str, equivalents: dict[str, str] | None = None):
    """The event token of a module name: ``("note", pc, register)``, REST, UNKNOWN, or None (silent).

    A symbol made equivalent to a note sounds that note and keeps its own name as a fourth element:
    a pattern naming the symbol matches only that symbol, a pattern naming the note matches it too."""
    alias = None
    if equivalents and name in equivalents:
        alias, name = name, equivalents[name]
    if name == ",":
        return REST
    if name == ".":
        return UNKNOWN
    if name and name[0] in LETTER_PC:
        try:
            n = parse_note_name(name)
        except ValueError:
            return None
        tok = ("note", (LETTER_PC[n.letter] + n.alter) % 12, n.register)
        return tok if alias is None else (*tok, alias)
    return None


_B_FLAT = re.compile(r"^([A-Ga-g])b(-?[0-9])?$")


def flat_spelling(name: str) -> str | None:
    """The note a musician meant by ``Bb4`` or ``Eb`` (``B&4``, ``E&``): 'b' is not a flat in LSys Studio
    ('&' is); None when ``name`` is not written that way."""
    m = _B_FLAT.match(name)
    return f"{m.group(1)}&{m.group(2) or ''}" if m else None
