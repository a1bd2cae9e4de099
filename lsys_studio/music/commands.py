"""The player's command set, defined once: Appendix B's music modules, the notation of 11.6.2 and the
duration commands of 11.7.1 (Figure 11-5). The player dispatches on it, the ``.lsys`` parser knows its
multi-letter names, clamping uses its ranges and the language reference is generated from its docs.

Each parameter has the default Appendix B gives (used when the module is written without it) and the
range the player clamps to (with a warning naming the place in the program).
"""

from __future__ import annotations

from dataclasses import dataclass

from lsys_studio.music.events import DEFAULT_BPM, MAX_BPM, MIN_BPM
from lsys_studio.music.theory import DURATIONS

__all__ = ["Param", "Command", "COMMANDS", "STACCATO_GATE", "ACCENT_VELOCITY", "BY_NAME", "NOTE_ROW", "MULTI_LETTER_NAMES", "DURATION_COMMANDS",
           "reference_markdown"]


@dataclass(frozen=True, slots=True)
class Param:
    """A command parameter: its name, its default (None: "the player's current value") and clamp range."""

    name: str
    default: float | None
    low: float | None = None
    high: float | None = None
    integer: bool = False  # rounded to a whole number before use
    optional: bool = False  # left out (not defaulted) when not written: selects a form (incN(x) vs incN(x, n))


@dataclass(frozen=True, slots=True)
class Command:
    """One row of the table. ``variadic``: the last parameter repeats (sysex bytes)."""

    name: str
    params: tuple[Param, ...]
    doc: str
    group: str
    thesis: str
    variadic: bool = False

    @property
    def signature(self) -> str:
        if not self.params:
            return self.name
        names = [p.name for p in self.params]
        if self.variadic:
            names.append("...")
        return f"{self.name}({', '.join(names)})"

    @property
    def max_args(self) -> int | None:
        return None if self.variadic else len(self.params)


def _p(name: str, default: float | None, low: float | None = None, high: float | None = None,
       integer: bool = False, optional: bool = False) -> Param:
    return Param(name, default, low, high, integer, optional)


#: What the articulation commands do to MIDI: staccato's gate and an accent's extra velocity.
STACCATO_GATE = 0.5
ACCENT_VELOCITY = 20

_INDEX = _p("i", None, 0, 6, integer=True)
_COUNT = _p("n", 1, 0, 1024, integer=True)

COMMANDS: tuple[Command, ...] = (
    # --- notation (11.6.2), with the note parameter of Figure 11-5
    Command("A-G", (_INDEX,),
            "A note name: a letter A-G, then `#` sharp, `&` flat or `@` natural, then an optional register "
            "digit 0-9 (C4 = MIDI 60). Upper case sets the pitch and plays it, lower case only sets it. A "
            "letter without accidental follows the current key signature (`@` forces the natural). A written "
            "register becomes the current register. The optional parameter `i` plays this note for entry "
            "`i` of the duration table (0 = WN ... 6 = XN) without changing the current duration.",
            "notation", "11.6.2, 11.7.1"),
    Command(".", (_INDEX,), "Play the current pitch for the current duration (or table entry `i`).",
            "notation", "11.6.2"),
    Command(",", (_INDEX,), "Rest for the current duration (or table entry `i`).", "notation", "11.6.2"),
    Command("+", (), "Raise the current pitch by a semitone.", "notation", "11.6.2"),
    Command("-", (), "Lower the current pitch by a semitone.", "notation", "11.6.2"),
    Command("[", (), "Push the whole player state (pitch, register, key, duration, velocities, channel, "
            "program, controllers) on the stack. Time is not part of the state: it runs on.",
            "notation", "11.6.2"),
    Command("]", (), "Pop the state pushed by the matching `[`; controllers that differ are sent again so "
            "the instrument matches the restored state.", "notation", "11.6.2"),
    Command("(", (), "Start a chord: notes up to the matching `)` start together.", "notation", "11.6.2"),
    Command(")", (), "End a chord: time moves on by its longest note or rest, so `(C E G)` and "
            "`c (. + + + + . + + + .)` are both a C major triad lasting the current duration.",
            "notation", "11.6.2"),
    # --- Appendix B: pitch
    Command("absN", (_p("x", 1, 0, 127, integer=True),),
            "Set the current pitch to MIDI note `x` (absolute pitch; 60 = C4); the register follows.",
            "pitch", "Appendix B"),
    Command("incN", (_p("x", 1, -127, 127), _p("n", 0, -2, 2, integer=True, optional=True)),
            "`incN(x)`: move the current pitch by `x` semitones. `incN(x, n)`: move it by the diatonic "
            "interval `x` in the current key (3 = a third up, -2 = a second down), `n` = 1 augmented, "
            "0 natural, -1 diminished: `incN(3, 0)` is a third, `incN(3, -1)` a diminished third.",
            "pitch", "Appendix B"),
    Command("N", (_p("v", None, 0, 1), _p("rv", None, 0, 1)),
            "Play the current pitch with attack velocity `v` and release velocity `rv` (normalised 0-1; "
            "default: the current `velN` and `velR`).", "pitch", "Appendix B"),
    Command("velN", (_p("x", 1, 0, 1),),
            "Set the note-on velocity (normalised 0-1, sent as 1-127).", "velocity", "Appendix B"),
    Command("velR", (_p("x", 1, 0, 1),),
            "Set the release (note-off) velocity (normalised 0-1, sent as 0-127).", "velocity", "Appendix B"),
    Command("R", (_p("x", 1, 0, 9, integer=True),),
            "Set the register to `x` (0-9); the current pitch moves into it.", "register", "Appendix B"),
    Command("incR", (_p("x", 1, -9, 9, integer=True),),
            "Move the register (and the current pitch) by `x` octaves.", "register", "Appendix B"),
    Command("NR", (_p("x", 1, 0, 127, integer=True),),
            "Set the current pitch to `x` semitones above C of the current register.", "register",
            "Appendix B"),
    Command("key", (_p("n", 0, -7, 7, integer=True),),
            "Set the key signature to `n` sharps (negative: flats), as MIDI counts it.", "key", "Appendix B"),
    Command("keyR", (_p("n", 0, -14, 14, integer=True),),
            "Move the key signature `n` steps round the circle of fifths.", "key", "Appendix B"),
    # --- Appendix B: channel, timbre and controllers
    Command("chan", (_p("n", 1, 1, 16, integer=True),), "Set the MIDI channel (1-16).", "channel",
            "Appendix B"),
    Command("vol", (_p("x", 1, 0, 1),), "Set MIDI volume (controller 7) to `x` (normalised).", "controller",
            "Appendix B"),
    Command("pan", (_p("x", 0.5, 0, 1),), "Set MIDI pan (controller 10): 0 left, 0.5 centre, 1 right.",
            "controller", "Appendix B"),
    Command("expr", (_p("x", 0, 0, 1),), "Set MIDI expression (controller 11) to `x` (normalised).",
            "controller", "Appendix B"),
    Command("cc", (_p("n", 1, 0, 127, integer=True), _p("v", 0, 0, 1)),
            "Set continuous controller `n` to `v` (normalised): `cc(7, 0.5)` is `vol(0.5)`, "
            "`cc(10, 0.5)` is `pan(0.5)`.", "controller", "Appendix B"),
    Command("pc", (_p("n", 1, 1, 128, integer=True),),
            "Program change to General-MIDI program `n` (1-128, 1 = Acoustic Grand Piano) on the current "
            "channel.", "channel", "Appendix B"),
    Command("pb", (_p("n", 0.5, 0, 1),), "Set pitch bend to `n` (normalised: 0 down, 0.5 centre, 1 up).",
            "controller", "Appendix B"),
    Command("at", (_p("n", 0, 0, 1),), "Polyphonic aftertouch `n` (normalised) on the current pitch and "
            "channel.", "controller", "Appendix B"),
    Command("bpm", (_p("x", DEFAULT_BPM, MIN_BPM, MAX_BPM),), "Set the master tempo to `x` beats (quarter notes) per "
            "minute.", "tempo", "Appendix B"),
    Command("bpmTo", (_p("x", DEFAULT_BPM, MIN_BPM, MAX_BPM), _p("b", 4, 1 / 16, 1024)),
            "Move the tempo from where it is to `x` bpm over the next `b` beats (accelerando or "
            "ritardando), evenly in beats; time does not move on. MIDI files hold it as a tempo step every "
            "1/16 beat, each as long as the smooth curve takes; the score shows \"accel.\" or \"rit.\" "
            "and the new tempo where it arrives.", "tempo", "new"),
    Command("sysex", (_p("b", None, 0, 127, integer=True),), "Send a system exclusive message with the "
            "given data bytes (without F0 and F7).", "system", "Appendix B", variadic=True),
    # --- durations: Appendix B's constants as modules, and Figure 11-5's table and modifiers (11.7.1)
    Command("WN", (), "Set the current duration to a whole note (4 beats).", "duration", "Appendix B"),
    Command("HN", (), "Set the current duration to a half note (2 beats).", "duration", "Appendix B"),
    Command("QN", (), "Set the current duration to a quarter note (1 beat).", "duration", "Appendix B"),
    Command("EN", (), "Set the current duration to an eighth note (1/2 beat).", "duration", "Appendix B"),
    Command("SN", (), "Set the current duration to a sixteenth note (1/4 beat).", "duration", "Appendix B"),
    Command("TN", (), "Set the current duration to a thirty-second note (1/8 beat).", "duration",
            "Appendix B"),
    Command("XN", (), "Set the current duration to a sixty-fourth note (1/16 beat).", "duration",
            "Appendix B"),
    Command("dur", (_p("x", 1, 1 / 64, 64),), "Set the current duration to `x` beats (an expression such "
            "as `dur(QN * 3/2)` works: the duration names are constants in expressions too).", "duration",
            "11.7.1"),
    Command("durI", (_p("i", 2, 0, 6, integer=True),), "Set the current duration from the indexed duration "
            "table of Figure 11-5: 0 = WN, 1 = HN, 2 = QN, 3 = EN, 4 = SN, 5 = TN, 6 = XN.", "duration",
            "11.7.1"),
    Command("dot", (_COUNT,), "Dot the next `n` notes (or rests or chords): each lasts half as long again.",
            "duration", "11.7.1"),
    Command("trip", (_p("n", 3, 0, 1024, integer=True),), "Make the next `n` notes (or rests or chords) "
            "triplets: each lasts two thirds of its duration.", "duration", "11.7.1"),
    Command("tie", (_p("n", 2, 2, 1024, integer=True),), "Tie the next `n` notes (or chords) into one: the "
            "first one's pitches sound for the sum of their durations.", "duration", "11.7.1"),
    # --- articulation: how much of its written value a note sounds, and its marks in the score
    Command("gate", (_p("x", 1, 0.05, 1),), "Set the gate: every following note sounds for the fraction "
            "`x` of its written duration (1 = full length, the default; 0.8 = slightly detached). The "
            "score keeps the written value.", "articulation", "new"),
    Command("stac", (_COUNT,), f"Staccato on the next `n` notes (or chords): each sounds for "
            f"{STACCATO_GATE:g} of its written value and is marked with a dot.", "articulation", "new"),
    Command("ten", (_COUNT,), "Tenuto on the next `n` notes (or chords): each sounds its full written "
            "value whatever the gate, marked with a line.", "articulation", "new"),
    Command("acc", (_COUNT,), f"Accent the next `n` notes (or chords): velocity + {ACCENT_VELOCITY} (at "
            f"most 127), marked `>`; an accent is not a change of dynamic.", "articulation", "new"),
    Command("slur", (_p("n", 2, 2, 1024, integer=True),), "Play the next `n` notes (or chords) legato "
            "under one slur: each sounds its full written value (joined, whatever the gate).",
            "articulation", "new"),
)



#: Commands by the module name that invokes them (the note-name row is matched by pattern, not name).
BY_NAME: dict[str, Command] = {c.name: c for c in COMMANDS if c.name != "A-G"}
NOTE_ROW: Command = COMMANDS[0]

#: Command names longer than one character: the ``.lsys`` parser reads each as one module.
MULTI_LETTER_NAMES: frozenset[str] = frozenset(n for n in BY_NAME if len(n) > 1)

#: The duration-setting modules and their lengths in beats (the table lives in :mod:`lsys_studio.music.theory`).
DURATION_COMMANDS: dict[str, float] = dict(DURATIONS)

_GROUP_TITLES = {
    "notation": "Notation (11.6.2)", "pitch": "Pitch and playing", "velocity": "Velocity",
    "register": "Register", "key": "Key", "channel": "Channel and timbre", "controller": "Controllers",
    "tempo": "Tempo", "system": "System exclusive", "duration": "Durations (Appendix B, 11.7.1)",
    "articulation": "Articulation",
}


def _default_text(p: Param) -> str:
    if p.default is None:
        return "current" if p.name != "b" else "-"
    return f"{p.default:g}"


def reference_markdown() -> str:
    """The music-command section of the language reference, generated from :data:`COMMANDS`."""
    out = ["| module | defaults | range | meaning | thesis |", "|---|---|---|---|---|"]
    group = None
    for c in COMMANDS:
        if c.group != group:
            group = c.group
            out.append(f"| **{_GROUP_TITLES[group]}** | | | | |")
        defaults = ", ".join(f"{p.name} = {_default_text(p)}" for p in c.params) or "-"
        ranges = ", ".join(f"{p.name}: {p.low:g}..{p.high:g}" for p in c.params
                           if p.low is not None and p.high is not None) or "-"
        sig = c.signature.replace("|", "\\|")
        out.append(f"| `{sig}` | {defaults} | {ranges} | {c.doc.replace('|', chr(92) + '|')} | {c.thesis} |")
    return "\n".join(out) + "\n"
