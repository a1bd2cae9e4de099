"""The immutable model of an ``.lsys`` program: axiom, productions, directives (thesis 5.3, 6.1-6.2).

A model is what the parser produces and what editors, mutation operators and developments
consume. It never changes; an edit makes a new model. :meth:`LSystem.to_text` prints it back as
a program that parses to the same model.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import ClassVar

from lsys_studio.errors import Diagnostic
from lsys_studio.lang.expr import Expr, expr_text
from lsys_studio.lang.program import ProgramKind, program_steps, program_title
from lsys_studio.music.live import LiveBinding

__all__ = ["ModuleTemplate", "Pattern", "Production", "new_template", "new_pattern", "new_production", "LSystem", "PlayerSpec", "silenced_players", "DevelopmentFunction",
           "RESOLVE_STRATEGIES", "INTERPRET_MODES", "module_text"]

RESOLVE_STRATEGIES = ("first", "random", "specific", "specific-random")
#: ``set`` names LSys Studio itself reads (players, compositions, music context, the turtle); any other
#: name is a constant for expressions, and one no expression uses is warned about.
KNOWN_SETTINGS = ("steps", "bpm", "step_beats", "beats", "markers", "context_intervals", "rate", "length", "angle",
                  "width", "lod", "pickup")
#: What musicians write for them.
SETTING_SYNONYMS = {"tempo": "bpm", "bpms": "bpm", "speed": "bpm", "iterations": "steps", "generations": "steps",
                    "depth": "steps", "duration": "beats", "length_beats": "beats", "upbeat": "pickup",
                    "anacrusis": "pickup"}
#: How a composition plays its derivation: every word in turn (the concatenation of 11.5.2) or the last.
INTERPRET_MODES = ("all", "final")


@dataclass(frozen=True, slots=True)
class ModuleTemplate:
    """A module written in an axiom or successor: a name and parameter expressions."""

    name: str
    args: tuple[Expr, ...] | None = None  # None: written without parentheses
    line: int = 0
    column: int = 0
    age: Expr | None = None  # timed module (thesis 8.2): the birth-age expression of ``(A(x), age)``


@dataclass(frozen=True, slots=True)
class Pattern:
    """A module written in a predecessor or context: a name and formal parameter names."""

    name: str
    params: tuple[str, ...] | None = None
    line: int = 0
    column: int = 0

    @property
    def arity(self) -> int:
        return len(self.params) if self.params else 0


@dataclass(frozen=True, slots=True)
class Production:
    """``left < strict > right : condition -> successor : weight``.

    Timed (thesis 8.2): ``terminal_age`` is the beta of ``(A(i), beta) -> ...``. Musical context (11.6.3):
    ``before`` holds what must have been played just before, oldest first, one tuple of patterns per
    sounding event (a note, or a chord's notes); a non-empty ``chord`` makes the predecessor the chord
    group ``( ... )`` sounding now (``strict`` is then the ``(`` module).
    """

    strict: Pattern
    successor: tuple[ModuleTemplate, ...]
    left: tuple[Pattern, ...] = ()
    right: tuple[Pattern, ...] = ()
    condition: Expr | None = None
    weight: float | None = None
    line: int = 0
    column: int = 0
    terminal_age: float | None = None
    before: tuple[tuple[Pattern, ...], ...] = ()
    chord: tuple[Pattern, ...] = ()
    span: tuple = field(default=(), compare=False, repr=False)  # (line, col, end line, end col) in the original

    @property
    def is_music_context(self) -> bool:
        """Matched against what sounds now and what was played before (:mod:`lsys_studio.develop.context`)."""
        return bool(self.before or self.chord)

    @property
    def context_length(self) -> int:
        """m + n of an (m,n) production: how specific it is (resolution strategies 3 and 4)."""
        return len(self.left) + len(self.right)

    def formal_names(self) -> tuple[str, ...]:
        names: list[str] = []
        for p in (*self.left, self.strict, *self.right):
            names.extend(p.params or ())
        return tuple(names)

    def group_key(self) -> tuple:
        """Productions with the same key are alternatives of one stochastic choice."""
        key = (tuple((p.name, p.arity) for p in self.left), (self.strict.name, self.strict.arity),
               tuple((p.name, p.arity) for p in self.right),
               expr_text(self.condition) if self.condition is not None else None)
        if self.is_music_context:
            key += (tuple(tuple(p.name for p in ev) for ev in self.before), tuple(p.name for p in self.chord))
        return key

    def to_text(self) -> str:
        pred = _patterns_text((self.strict,))
        if self.chord:
            pred = _event_text(self.chord, True)
        if self.terminal_age is not None:
            pred = f"({pred}, {_number_text(self.terminal_age)})"
        if self.before:
            pred = " ".join(_event_text(ev, len(ev) > 1) for ev in self.before) + " | " + pred
        if self.left:
            pred = f"{_patterns_text(self.left)} < {pred}"
        if self.right:
            pred = f"{pred} > {_patterns_text(self.right)}"
        cond = f" : {expr_text(self.condition)}" if self.condition is not None else ""
        succ = word_text(self.successor)
        weight = f" : {self.weight!r}" if self.weight is not None else ""
        return f"{pred}{cond} -> {succ}{weight};".replace("->  ", "-> ").replace("-> ;", "->;")


# Constructors for the parser, which makes hundreds of thousands of these (a megabyte axiom: 300 000
# templates). A frozen dataclass's __init__ sets each field through object.__setattr__; a twin class with the
# same slots and a plain __init__ is filled at the interpreter's slot-store speed and then becomes the frozen
# class (the same layout, so CPython allows the __class__ change) before anyone sees it: an object equal,
# field for field, to what the dataclass's own __init__ makes.
class _TemplateTwin:
    __slots__ = ("name", "args", "line", "column", "age")

    def __init__(self, name, args, line, column):
        self.name = name
        self.args = args
        self.line = line
        self.column = column
        self.age = None


class _PatternTwin:
    __slots__ = ("name", "params", "line", "column")

    def __init__(self, name, params, line, column):
        self.name = name
        self.params = params
        self.line = line
        self.column = column


class _ProductionTwin:
    __slots__ = ("strict", "successor", "left", "right", "condition", "weight", "line", "column", "terminal_age",
                 "before", "chord", "span")

    def __init__(self, strict, successor, left, right, condition, weight, line, column, terminal_age, before,
                 chord, span):
        self.strict = strict
        self.successor = successor
        self.left = left
        self.right = right
        self.condition = condition
        self.weight = weight
        self.line = line
        self.column = column
        self.terminal_age = terminal_age
        self.before = before
        self.chord = chord
        self.span = span


for _cls, _twin in ((ModuleTemplate, _TemplateTwin), (Pattern, _PatternTwin), (Production, _ProductionTwin)):
    assert tuple(f.name for f in fields(_cls)) == _twin.__slots__, f"{_cls.__name__}'s fields changed"


def new_template(name: str, args, line: int, column: int, _twin=_TemplateTwin, _cls=ModuleTemplate) -> ModuleTemplate:
    """``ModuleTemplate(name, args, line, column)``, made fast (see the twins above)."""
    m = _twin(name, args, line, column)
    m.__class__ = _cls
    return m


def new_pattern(name: str, params, line: int, column: int, _twin=_PatternTwin, _cls=Pattern) -> Pattern:
    """``Pattern(name, params, line, column)``, made fast."""
    p = _twin(name, params, line, column)
    p.__class__ = _cls
    return p


def new_production(strict, successor, left, right, condition, weight, line, column, terminal_age, before, chord,
                   span, _twin=_ProductionTwin, _cls=Production) -> Production:
    """``Production(...)`` with every field given in order, made fast."""
    p = _twin(strict, successor, left, right, condition, weight, line, column, terminal_age, before, chord, span)
    p.__class__ = _cls
    return p


def module_text(name: str, args_text: list[str] | None) -> str:
    return name if args_text is None else f"{name}({', '.join(args_text)})"


def _patterns_text(patterns) -> str:
    return " ".join(module_text(p.name, list(p.params) if p.params is not None else None) for p in patterns)


def _event_text(patterns, chord: bool) -> str:
    text = _patterns_text(patterns)
    return f"({text})" if chord else text


def _number_text(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else repr(v)


def word_text(templates) -> str:
    out = []
    for t in templates:
        text = module_text(t.name, [expr_text(a) for a in t.args] if t.args is not None else None)
        out.append(f"({text}, {expr_text(t.age)})" if t.age is not None else text)
    return " ".join(out)


@dataclass(frozen=True, slots=True)
class DevelopmentFunction:
    """``g_A(x, age, T) = expr;`` (thesis 8.2.1, eq. 8.4-8.5): scales module A's parameters for interpretation.

    ``params`` name A's parameters, ``age`` its current age and ``terminal`` its terminal age."""

    symbol: str
    params: tuple[str, ...]
    age: str
    terminal: str
    expr: Expr
    line: int = 0
    column: int = 0

    def to_text(self) -> str:
        names = ", ".join((*self.params, self.age, self.terminal))
        return f"g_{self.symbol}({names}) = {expr_text(self.expr)};"


@dataclass(frozen=True, slots=True)
class PlayerSpec:
    """``player NAME [: SYSTEM], channel 2, program "Flute", transpose -12, ...;`` (thesis 11.6.2).

    ``system`` None: the file's main L-system. ``program`` is the MIDI byte 0-127 (GM number minus one);
    ``velocity``, ``volume`` and ``pan`` are normalised 0-1; None means "not set". In a ``.cell`` program
    (``player NAME: a b::c, ...;``) ``cells`` names the systems and modules the player plays (none: the
    default player, which plays every cell no other player is bound to)."""

    name: str
    system: str | None = None
    channel: int | None = None
    program: int | None = None
    transpose: int = 0
    velocity: float | None = None
    volume: float | None = None
    pan: float | None = None
    line: int = 0
    column: int = 0
    span: tuple = field(default=(), compare=False, repr=False)  # (line, col, end line, end col) in the original
    cells: tuple[str, ...] = ()
    mute: bool = False  # ``mute 1``: silent in playback and in the render (see :func:`silenced_players`)
    solo: bool = False  # ``solo 1``: while any player is soloed, only soloed players sound

    def to_text(self) -> str:
        bound = self.system or " ".join(self.cells)
        parts = [f"player {self.name}" + (f": {bound}" if bound else "")]
        for key in ("channel", "program", "transpose", "velocity", "volume", "pan"):
            value = getattr(self, key)
            if key == "program" and value is not None:
                value += 1
            if value is not None and not (key == "transpose" and value == 0):
                parts.append(f"{key} {value!r}")
        parts += [f"{key} 1" for key in ("mute", "solo") if getattr(self, key)]
        return ", ".join(parts) + ";"


def silenced_players(players: Iterable[PlayerSpec]) -> frozenset[str]:
    """The players a listener does not hear: while any is soloed, every player not soloed; else the muted
    ones (a soloed player that is also muted stays silent, as on a mixer). Playback and the render ask
    this one rule."""
    players = tuple(players)
    if any(p.solo for p in players):
        return frozenset(p.name for p in players if not p.solo or p.mute)
    return frozenset(p.name for p in players if p.mute)


@dataclass(frozen=True)
class LSystem:
    """A parsed ``.lsys`` program: data only; :mod:`lsys_studio.develop.engines` chooses what develops it."""

    kind: ClassVar[ProgramKind] = "lsys"  # the Program kind (not a field)

    axiom: tuple[ModuleTemplate, ...]
    productions: tuple[Production, ...] = ()
    declared: tuple[str, ...] = ()
    equiv: tuple[tuple[str, tuple[str, ...]], ...] = ()  # (base symbol, its equivalents)
    ignore: tuple[str, ...] = ()
    resolve: str = "first"
    seed: int | None = None
    settings: tuple[tuple[str, float], ...] = ()
    name: str = "<string>"
    folder: Path | None = None
    warnings: tuple[Diagnostic, ...] = field(default=(), compare=False)
    source_text: str = field(default="", compare=False, repr=False)
    size_limit: int = 10_000_000
    # ---- composition (thesis 11.6.2): named L-systems, players, interpretation mode, meter
    systems: tuple[tuple[str, LSystem], ...] = ()
    players: tuple[PlayerSpec, ...] = ()
    interpret: str = "all"
    meter: tuple[int, int] | None = None
    sections: tuple[str, ...] = ()  # 'sections: theme variation coda;' names derivation steps 0, 1, 2 ...
    # ---- timed and hierarchical L-systems (thesis 8.2, 11.5.5)
    development: tuple[DevelopmentFunction, ...] = ()
    formals: tuple[str, ...] = ()  # an 'lsystem B(x, y) { }' block's parameters, bound per instance
    subsystems: tuple[tuple[str, LSystem], ...] = ()  # blocks this system may instantiate in a successor
    # ---- where tree edits splice: an 'lsystem' block's span and the axiom statement's (see Production.span)
    span: tuple = field(default=(), compare=False, repr=False)
    axiom_span: tuple = field(default=(), compare=False, repr=False)
    # ---- names bound to live MIDI inputs ('live' statements, thesis 11.8; lsys_studio.music.live)
    live: tuple[LiveBinding, ...] = ()

    @property
    def live_defaults(self) -> dict[str, float]:
        """The names bound to live values (not the played notes) and their defaults."""
        return {b.name: b.default for b in self.live if b.source != "notes"}

    def system(self, name: str | None) -> LSystem:
        """The L-system a player names (None: this file's main one)."""
        if name is None:
            return self
        for key, value in self.systems:
            if key == name:
                return value
        raise KeyError(name)

    # ---- derived views (the Program protocol: lsys_studio.lang.program)
    @property
    def settings_dict(self) -> dict[str, float]:
        return dict(self.settings)

    @property
    def title(self) -> str:
        """The piece's title, from the file name (:func:`~lsys_studio.lang.program.program_title`)."""
        return program_title(self.name)

    @property
    def steps(self) -> int:
        """Derivation steps played unless a run asks for others: ``set steps``, else the blocks' largest, else 1."""
        return program_steps(self.settings, (block.settings for _name, block in self.systems))

    @property
    def equivalents(self) -> dict[str, str]:
        """Each equivalent symbol mapped to the base symbol whose interpretation it shares."""
        return {alias: base for base, aliases in self.equiv for alias in aliases}

    def with_changes(self, **changes) -> LSystem:
        return replace(self, **changes)

    @property
    def is_timed(self) -> bool:
        """Some module carries an age (thesis 8.2): developed in continuous time (``develop.engines.timed_system``)."""
        return any(p.terminal_age is not None for p in self.productions) or any(
            t.age is not None for t in self.axiom) or any(
            t.age is not None for p in self.productions for t in p.successor)

    @property
    def has_music_context(self) -> bool:
        """Some production matches the chord sounding now or what was played before (thesis 11.6.3)."""
        return any(p.is_music_context for p in self.productions)

    @property
    def is_hierarchical(self) -> bool:
        """Some successor or the axiom instantiates a whole L-system (thesis 11.5.5)."""
        names = {name for name, _ in self.subsystems}
        return bool(names) and (any(t.name in names for t in self.axiom) or any(
            t.name in names for p in self.productions for t in p.successor))

    # ---- printing
    def to_text(self) -> str:
        out: list[str] = []
        if self.seed is not None:
            out.append(f"seed {self.seed};")
        if self.declared:
            out.append(f"module {', '.join(self.declared)};")
        for base, aliases in self.equiv:
            out.append(f"equiv {base} {' '.join(aliases)};")
        if self.ignore:
            out.append(f"ignore {' '.join(self.ignore)};")
        if self.resolve != "first":
            out.append(f"resolve {self.resolve};")
        for key, value in self.settings:
            out.append(f"set {key} = {value!r};")
        out.extend(b.text() for b in self.live)
        if self.meter is not None:
            out.append(f"meter {self.meter[0]}/{self.meter[1]};")
        if self.interpret != "all":
            out.append(f"interpret {self.interpret};")
        if self.sections:
            out.append(f"sections: {' '.join(self.sections)};")
        if self.axiom or not self.systems:
            out.append(f"axiom: {word_text(self.axiom)};")
        out.extend(p.to_text() for p in self.productions)
        out.extend(g.to_text() for g in self.development)
        inherited = dict(self.settings)
        for key, block in self.systems:
            own = tuple((k, v) for k, v in block.settings if inherited.get(k, object()) != v)
            body = block.with_changes(settings=own, seed=None if block.seed == self.seed else block.seed).to_text()
            out.append(f"lsystem {key}{'(' + ', '.join(block.formals) + ')' if block.formals else ''} {{")
            out.extend(f"    {line}" for line in body.splitlines())
            out.append("}")
        out.extend(p.to_text() for p in self.players)
        return "\n".join(out) + "\n"
