"""The immutable model of a ``.cell`` program (thesis 9.2-9.3): systems, modules, state, rules, geom.

The parser builds it, the tree editor edits it (by making a new one), the engine
(:mod:`lsys_studio.develop.cells`) compiles it. :meth:`CellProgram.to_text` prints any model back
as a program that parses to the same model; :meth:`CellProgram.structure` is that model without
source positions, so two models can be compared for meaning.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

from lsys_studio.errors import Diagnostic
from lsys_studio.lang.expr import Binary, Call, Expr, Num, Str, Unary, Var, expr_text
from lsys_studio.lang.functions import DEFAULT_SEED
from lsys_studio.lang.program import ProgramKind, program_title
from lsys_studio.music.live import LiveBinding

__all__ = [
    "TYPES", "POOL_KINDS", "NEIGHBOURHOODS", "SETTINGS", "MIN_SPACING", "DEFAULT_POOL_LIMIT", "DEFAULT_MAX_CELLS",
    "Param", "Decl", "Init", "Forward", "PoolSpec", "CellRef", "Pattern", "Context", "Calc", "Rule",
    "GeomCmd", "ModuleDef", "SystemDef", "CellProgram", "structure", "ROOT",
]

ROOT = "root"
#: Declared types and their canonical spelling (``int`` is ``integer``).
TYPES = {"integer": "integer", "int": "integer", "real": "real", "vector": "vector", "string": "string"}
POOL_KINDS = ("list", "grid", "spatial")
NEIGHBOURHOODS = ("vonneumann", "moore")
#: ``set NAME = value;`` at the top level: the world settings a program may choose (and their defaults).
SETTINGS = {
    "timestep": 1 / 16,  # beats per tick
    "seed": float(DEFAULT_SEED),  # the random generator's seed
    "resolution": 1 / 64,  # spacing of the samples that look for a predicate flipping inside a tick
    "control": 1 / 32,  # spacing of the samples of a continuously changing controller
    "bpm": 120.0,  # tempo at the start
    "beats": 0.0,  # length of the piece (0: until it stops changing, or as long as asked)
    "pickup": 0.0,  # beats of a pickup (upbeat) bar before the first 4/4 bar (0: none)
}
#: The finest ``timestep``, ``resolution`` and ``control`` (beats): finer settings only multiply the work
#: (``1e-300`` asked for 10^300 samples); 1/1024 beat is 0.5 ms at 120 bpm, below what MIDI can time.
MIN_SPACING = 1 / 1024
DEFAULT_POOL_LIMIT = 100_000  # cells a pool may hold unless its system (or an enclosing one) sets a limit
DEFAULT_MAX_CELLS = 400_000  # cells the whole world may hold
BRACKETS = ("[", "]", "(", ")")


def _pos():
    return field(default=0, compare=False)


@dataclass(frozen=True, slots=True)
class Param:
    """A public state variable written in a header: ``real d``."""

    type: str
    name: str
    line: int = _pos()
    column: int = _pos()


@dataclass(frozen=True, slots=True)
class Decl:
    """A typed state variable declared in a body, with its value at birth: ``real x = 2.0;``."""

    type: str
    name: str
    init: Expr | None = None
    line: int = _pos()
    column: int = _pos()


@dataclass(frozen=True, slots=True)
class Init:
    """An initialisation statement run at birth: ``a = b = 4.0;`` sets a and b."""

    targets: tuple[str, ...]
    expr: Expr
    line: int = _pos()
    column: int = _pos()


@dataclass(frozen=True, slots=True)
class Forward:
    """A forward declaration ``module A(real x);`` or ``system s;`` (checked against the definition)."""

    kind: str  # "module" | "system"
    name: str
    params: tuple[Param, ...] | None = None
    line: int = _pos()
    column: int = _pos()


@dataclass(frozen=True, slots=True)
class PoolSpec:
    """``pool grid(W, H) moore wrap limit(N);``: the pool's kind, size arguments and options."""

    kind: str = "list"
    args: tuple[Expr, ...] = ()
    neighbourhood: str | None = None
    wrap: bool = False
    limit: Expr | None = None
    line: int = _pos()
    column: int = _pos()


@dataclass(frozen=True, slots=True)
class CellRef:
    """A cell written in an axiom or successor: a (possibly scoped) name and arguments.

    ``name`` is ``me`` for the current cell (with ``args`` it is a new instance of the same
    module), or one of ``[ ] ( )``.
    """

    name: str
    args: tuple[Expr, ...] | None = None
    line: int = _pos()
    column: int = _pos()


@dataclass(frozen=True, slots=True)
class Pattern:
    """A cell in a context: a name and the names bound to its public state (``me`` for the cell)."""

    name: str
    params: tuple[str, ...] | None = None
    line: int = _pos()
    column: int = _pos()


@dataclass(frozen=True, slots=True)
class Context:
    """``A(y) me B(z)`` (one row) or ``(A)(B me C)(D)`` (rows of a two-dimensional context)."""

    rows: tuple[tuple[Pattern, ...], ...]
    dims: int = 1

    @property
    def me_row(self) -> int:
        return next(i for i, row in enumerate(self.rows) if any(p.name == "me" for p in row))

    def offsets(self) -> list[tuple[int, int, Pattern]]:
        """(dx, dy, pattern) of every neighbour; rows are centred on ``me``, y grows downwards."""
        out = []
        m = self.me_row
        for r, row in enumerate(self.rows):
            dy = r - m if self.dims == 2 else 0
            if r == m:
                k = next(i for i, p in enumerate(row) if p.name == "me")
                out.extend((i - k, dy, p) for i, p in enumerate(row) if i != k)
            else:
                half = (len(row) - 1) // 2
                out.extend((i - half, dy, p) for i, p in enumerate(row))
        return out

    def patterns(self) -> list[Pattern]:
        return [p for row in self.rows for p in row if p.name != "me"]


@dataclass(frozen=True, slots=True)
class Calc:
    """A state calculation: ``x = e`` (order 0), ``rate x = e`` (1), ``rate rate x = e`` (2)."""

    target: str
    expr: Expr
    order: int = 0
    line: int = _pos()
    column: int = _pos()


@dataclass(frozen=True, slots=True)
class Rule:
    """``context : predicate : calcs, -> successor ;`` (Figure 9-15). ``successor`` None: no action."""

    predicate: Expr | None
    calcs: tuple[Calc, ...] = ()
    successor: tuple[CellRef, ...] | None = None
    context: Context | None = None
    line: int = _pos()
    column: int = _pos()


@dataclass(frozen=True, slots=True)
class GeomCmd:
    """One interpretation command of a geom list (player or turtle), or ``[ ] ( )``."""

    name: str
    args: tuple[Expr, ...] | None = None
    line: int = _pos()
    column: int = _pos()


@dataclass(frozen=True, slots=True)
class ModuleDef:
    """A master cell: public ``params``, private ``body`` (declarations and initialisations, in
    order), ``rules`` and ``geom``."""

    name: str
    params: tuple[Param, ...] = ()
    body: tuple[Decl | Init, ...] = ()
    rules: tuple[Rule, ...] = ()
    geom: tuple[GeomCmd, ...] = ()
    line: int = _pos()
    column: int = _pos()
    has_parens: bool = True
    span: tuple = field(default=(), compare=False, repr=False)  # (line, col, end line, end col) in the original

    kind = "module"


@dataclass(frozen=True, slots=True)
class SystemDef:
    """A system cell: public ``params``, ``items`` in source order (declarations, initialisations,
    nested modules and systems, forward declarations, the pool), an optional ``geom`` and its ``axiom``."""

    name: str
    params: tuple[Param, ...] = ()
    items: tuple = ()
    geom: tuple[GeomCmd, ...] = ()
    axiom: tuple[CellRef, ...] = ()
    line: int = _pos()
    column: int = _pos()
    has_parens: bool = True
    span: tuple = field(default=(), compare=False, repr=False)  # (line, col, end line, end col) in the original

    kind = "system"

    @property
    def modules(self) -> tuple[ModuleDef, ...]:
        return tuple(i for i in self.items if isinstance(i, ModuleDef))

    @property
    def systems(self) -> tuple[SystemDef, ...]:
        return tuple(i for i in self.items if isinstance(i, SystemDef))

    @property
    def definitions(self) -> tuple[ModuleDef | SystemDef, ...]:
        return tuple(i for i in self.items if isinstance(i, ModuleDef | SystemDef))

    @property
    def body(self) -> tuple[Decl | Init, ...]:
        return tuple(i for i in self.items if isinstance(i, Decl | Init))

    @property
    def pool(self) -> PoolSpec | None:
        return next((i for i in self.items if isinstance(i, PoolSpec)), None)

    def find(self, name: str) -> ModuleDef | SystemDef | None:
        return next((d for d in self.definitions if d.name == name), None)


@dataclass(frozen=True)
class CellProgram:
    """A parsed ``.cell`` program: the implicit ``root`` system holds the top-level items; ``top``
    names the system chosen to become the root's axiom (None: the last one defined). ``top`` is a
    choice made when loading (``--system``), so the printer does not write it."""

    kind: ClassVar[ProgramKind] = "cell"  # the Program kind (not a field)

    root: SystemDef
    top: str | None = None
    settings: tuple[tuple[str, float], ...] = ()
    name: str = "<string>"
    folder: Path | None = None
    warnings: tuple[Diagnostic, ...] = ()
    source_text: str = ""
    players: tuple = ()  # PlayerSpec of each 'player' statement, in order (none: one default player)
    live: tuple[LiveBinding, ...] = ()  # names bound to live MIDI inputs ('live' statements, thesis 11.8)

    @property
    def live_defaults(self) -> dict[str, float]:
        """The names bound to live values and their defaults (every expression may read them)."""
        return {b.name: b.default for b in self.live if b.source != "notes"}

    # ---- the Program protocol (lsys_studio.lang.program)
    @property
    def settings_dict(self) -> dict[str, float]:
        return dict(self.settings)

    @property
    def title(self) -> str:
        """The piece's title, from the file name (:func:`~lsys_studio.lang.program.program_title`)."""
        return program_title(self.name)

    @property
    def steps(self) -> int:
        """0: a cell world develops in beats (``set beats``), not in derivation steps."""
        return 0

    def setting(self, name: str) -> float:
        return self.settings_dict.get(name, SETTINGS[name])

    @property
    def top_name(self) -> str | None:
        """The system run as the root's axiom: ``top`` if chosen, else the last system defined."""
        if self.top is not None:
            return self.top
        systems = self.root.systems
        return systems[-1].name if systems else None

    def top_system(self) -> SystemDef | None:
        name = self.top_name
        return self.root.find(name) if name else None

    def walk(self):
        """Every definition with its scope path: (("root", "s1"), ModuleDef A), ..."""
        stack = [((ROOT,), self.root)]
        while stack:
            path, system = stack.pop()
            for d in system.definitions:
                yield path, d
                if isinstance(d, SystemDef):
                    stack.append(((*path, d.name), d))

    def structure(self) -> tuple:
        """The model without positions or file details: equal structures mean the same program."""
        players = tuple((p.name, p.cells, p.channel, p.program, p.transpose, p.velocity, p.volume, p.pan)
                        for p in self.players)
        return structure((self.root, self.top, self.settings, players))

    def same_as(self, other: CellProgram) -> bool:
        return self.structure() == other.structure()

    def to_text(self) -> str:
        """The program as text; parsing it gives a model with the same :meth:`structure`."""
        out: list[str] = []
        for key, value in self.settings:
            out.append(f"set {key} = {_num(value)};")
        out.extend(p.to_text() for p in self.players)
        out.extend(b.text() for b in self.live)
        for item in self.root.items:
            out.extend(_item_text(item, 0))
        if self.root.geom:
            raise ValueError("the root system has no geom list")
        return "\n".join(out) + "\n"


# ---------------------------------------------------------------- structure (positions removed)

def structure(obj) -> object:
    """A nested tuple describing ``obj`` without line/column fields (expressions included)."""
    if isinstance(obj, Num | Str):
        return (type(obj).__name__, obj.value)
    if isinstance(obj, Var):
        return ("Var", obj.name)
    if isinstance(obj, Unary):
        return ("Unary", obj.op, structure(obj.operand))
    if isinstance(obj, Binary):
        return ("Binary", obj.op, structure(obj.left), structure(obj.right))
    if isinstance(obj, Call):
        return ("Call", obj.name, tuple(structure(a) for a in obj.args))
    if isinstance(obj, tuple | list):
        return tuple(structure(o) for o in obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return (type(obj).__name__,) + tuple(
            structure(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.compare)
    return obj


# ---------------------------------------------------------------- printer

def _num(v: float) -> str:
    return expr_text(Num(0, 0, float(v)))


def _args(args) -> str:
    return "(" + ", ".join(expr_text(a) for a in args) + ")"


def _params(params: tuple[Param, ...], has_parens: bool) -> str:
    if not params and not has_parens:
        return ""
    return "(" + ", ".join(f"{p.type} {p.name}" for p in params) + ")"


def cells_text(cells: tuple[CellRef, ...]) -> str:
    """An axiom or successor as text: ``I [ s2 ] me``."""
    parts = []
    for c in cells:
        parts.append(c.name if c.args is None else c.name + _args(c.args))
    return " ".join(parts)


def _pattern_text(p: Pattern) -> str:
    return p.name if p.params is None else f"{p.name}({', '.join(p.params)})"


def context_text(ctx: Context) -> str:
    rows = [" ".join(_pattern_text(p) for p in row) for row in ctx.rows]
    if ctx.dims == 1:
        return rows[0]
    return "".join(f"({r})" for r in rows)


def rule_text(rule: Rule) -> str:
    head = (context_text(rule.context) + " ") if rule.context is not None else ""
    pred = expr_text(rule.predicate) if rule.predicate is not None else ""
    actions = [("rate " * c.order) + f"{c.target} = {expr_text(c.expr)}" for c in rule.calcs]
    if rule.successor is not None:
        actions.append(("-> " + cells_text(rule.successor)).rstrip())
    return f"{head}: {pred} : {', '.join(actions)};"


def geom_text(geom: tuple[GeomCmd, ...]) -> str:
    parts = []
    for g in geom:
        parts.append(g.name if g.args is None else g.name + _args(g.args))
    return " ".join(parts) + ";"


def _decl_text(item) -> str:
    if isinstance(item, Decl):
        return f"{item.type} {item.name}" + (f" = {expr_text(item.init)}" if item.init is not None else "") + ";"
    return " = ".join(item.targets) + f" = {expr_text(item.expr)};"


def _pool_text(p: PoolSpec) -> str:
    parts = ["pool", p.kind + (_args(p.args) if p.args else "")]
    if p.neighbourhood:
        parts.append(p.neighbourhood)
    if p.wrap:
        parts.append("wrap")
    if p.limit is not None:
        parts.append(f"limit({expr_text(p.limit)})")
    return " ".join(parts) + ";"


def _item_text(item, depth: int) -> list[str]:
    ind = "    " * depth
    if isinstance(item, Decl | Init):
        return [ind + _decl_text(item)]
    if isinstance(item, PoolSpec):
        return [ind + _pool_text(item)]
    if isinstance(item, Forward):
        params = "" if item.params is None else _params(item.params, True)
        return [f"{ind}{item.kind} {item.name}{params};"]
    if isinstance(item, ModuleDef):
        out = [f"{ind}module {item.name}{_params(item.params, item.has_parens)} {{"]
        out.extend(ind + "    " + _decl_text(b) for b in item.body)
        if item.rules:
            out.append(ind + "  rules:")
            out.extend(ind + "    " + rule_text(r) for r in item.rules)
        if item.geom:
            out.append(ind + "  geom:")
            out.append(ind + "    " + geom_text(item.geom))
        out.append(ind + "}")
        return out
    if isinstance(item, SystemDef):
        out = [f"{ind}system {item.name}{_params(item.params, item.has_parens)} {{"]
        for sub in item.items:
            out.extend(_item_text(sub, depth + 1))
        if item.geom:
            out.append(ind + "  geom:")
            out.append(ind + "    " + geom_text(item.geom))
        out.append(f"{ind}}} {cells_text(item.axiom)};".replace(" ;", ";"))
        return out
    raise TypeError(f"cannot print {item!r}")
