"""The composition statements of the ``.lsys`` language (thesis 11.6.2), checked into the model.

``lsystem NAME { ... }`` defines a named L-system (it sees the file's ``module``, ``set`` and ``seed``);
``player NAME [: SYSTEM], option value, ...;`` voices one (the file's main L-system when no SYSTEM is
named); ``interpret all|final;`` chooses between playing every derivation word in turn and only the
last; ``meter 3/4;`` sets the time signature. The master tempo is ``set bpm = 96;``, the number of steps
``set steps = 5;`` and the length of each step ``set step_beats = 4;``.
"""

from __future__ import annotations

import difflib

from lark import Token, Tree

from lsys_studio.errors import LSysError
from lsys_studio.lang.expr import Str, check_expr, evaluate, from_tree
from lsys_studio.lang.lsystem_model import PlayerSpec
from lsys_studio.music.gm import GM_PROGRAMS, program_number

__all__ = ["build_composition", "player_options", "option_pairs", "PLAYER_OPTIONS", "BLOCK_ONLY_TOP_LEVEL"]

#: Player options: (kind, low, high) with kind "int", "float", "program" (a GM name or number 1-128) or "flag"
#: (0 or 1: off or on).
PLAYER_OPTIONS: dict[str, tuple[str, float, float]] = {
    "channel": ("int", 1, 16),
    "program": ("program", 1, 128),
    "transpose": ("int", -127, 127),
    "velocity": ("float", 0, 1),
    "volume": ("float", 0, 1),
    "pan": ("float", 0, 1),
    "mute": ("flag", 0, 1),  # 1: the player is silent (as the Players panel's Mute): kept when the file reloads
    "solo": ("flag", 0, 1),  # 1: only soloed players sound (as the Players panel's Solo)
}
#: Statements that only make sense at the top level of a file.
BLOCK_ONLY_TOP_LEVEL = ("lsystem_stmt", "player_stmt", "interpret_stmt", "meter_stmt")
_WORD = {"lsystem_stmt": "lsystem", "player_stmt": "player", "interpret_stmt": "interpret", "meter_stmt": "meter"}


def _suggest(name: str, options) -> str:
    close = difflib.get_close_matches(name, list(options), n=1)
    return f"; did you mean '{close[0]}'?" if close else ""


def _value(src, e, settings: dict[str, float], option: str):
    """A player option's value: a string, or a number from an expression over the file's settings."""
    if isinstance(e, Str):
        return e.value
    check_expr(e, src, settings, " in a player statement")
    try:
        value = evaluate(e, settings)
    except (ZeroDivisionError, OverflowError, ValueError, LSysError) as exc:
        raise src.error(f"cannot evaluate player option '{option}': {exc}", e.line, e.column) from None
    return value if isinstance(value, str) else float(value)


def player_options(src, pairs, settings: dict[str, float]) -> dict[str, object]:
    """The PlayerSpec fields of ``pairs`` ((option token, expression tree), ...) checked against
    PLAYER_OPTIONS: the one reading of player options, for ``.lsys`` and ``.cell`` players alike."""
    fields: dict[str, object] = {}
    for opt_tok, expr_tree in pairs:
        option = str(opt_tok)
        if option not in PLAYER_OPTIONS:
            raise src.error(f"unknown player option '{option}'{_suggest(option, PLAYER_OPTIONS)} (options: "
                            f"{', '.join(PLAYER_OPTIONS)})", opt_tok.line, opt_tok.column, len(option))
        if option in fields:
            raise src.error(f"player option '{option}' is given twice", opt_tok.line, opt_tok.column,
                            len(option))
        e = from_tree(expr_tree)
        value = _value(src, e, settings, option)
        kind, low, high = PLAYER_OPTIONS[option]
        if kind == "program" and isinstance(value, str):
            try:
                fields[option] = program_number(value)
            except ValueError:
                names = [n for n, _cls in GM_PROGRAMS]
                raise src.error(f"unknown General MIDI program \"{value}\"{_suggest(value, names)} (write a GM "
                                f"name such as \"Flute\" or a number 1-128)", e.line, e.column) from None
            continue
        if isinstance(value, str):
            raise src.error(f"player option '{option}' takes a number, not a string", e.line, e.column)
        if kind == "flag" and value not in (0, 1):
            raise src.error(f"player option '{option}' is 1 (on) or 0 (off), not {value:g}", e.line, e.column)
        if kind in ("int", "program") and not float(value).is_integer():
            raise src.error(f"player option '{option}' must be a whole number, not {value:g}", e.line, e.column)
        if not low <= value <= high:
            raise src.error(f"player option '{option}' must be in {low:g}..{high:g}, not {value:g}",
                            e.line, e.column)
        fields[option] = int(value) - 1 if kind == "program" else (
            int(value) if kind == "int" else (bool(value) if kind == "flag" else value))
    return fields


def option_pairs(children) -> list[tuple[Token, Tree]]:
    """(option name token, value tree) pairs of a player statement's ``, NAME expr`` tail."""
    rest = [c for c in children if not (isinstance(c, Token) and c.type in ("COMMA", "SEMI"))]
    return list(zip(rest[0::2], rest[1::2], strict=True))


def _player(b, st: Tree, settings: dict[str, float]) -> PlayerSpec:
    children = st.children
    name_tok, system_tok = children[0], children[1]
    fields = player_options(b.src, option_pairs(children[2:]), settings)
    return PlayerSpec(str(name_tok), str(system_tok) if system_tok is not None else None,
                      line=name_tok.line, column=name_tok.column, **fields)


def _meter(b, st: Tree) -> tuple[int, int]:
    num_tok, den_tok = (c for c in st.children if isinstance(c, Token) and c.type.endswith("NUMBER"))
    values = []
    for tok, ok, what in ((num_tok, lambda v: 1 <= v <= 64, "a whole number of beats 1-64"),
                          (den_tok, lambda v: v in (1, 2, 4, 8, 16, 32, 64), "a power of two 1-64")):
        v = float(tok)
        if not v.is_integer() or not ok(int(v)):
            raise b.src.error(f"a meter's {'numerator' if tok is num_tok else 'denominator'} must be {what}, "
                              f"not {tok}", tok.line, tok.column, len(tok))
        values.append(int(v))
    return values[0], values[1]


def build_composition(b, stmts, settings: dict[str, float], seed: int | None) -> dict:
    """Fields of the LSystem model for the composition statements among ``stmts`` (builder ``b``)."""
    systems: dict[str, object] = {}
    players: list[PlayerSpec] = []
    interpret, meter = "all", None
    for st in stmts:
        kind = st.data
        if kind not in BLOCK_ONLY_TOP_LEVEL:
            continue
        if b.block is not None:
            raise b.src.error(f"'{_WORD[kind]}' statements belong at the top level of the file, not inside "
                              f"lsystem '{b.block}'", st.meta.line, st.meta.column, len(_WORD[kind]))
        if kind == "lsystem_stmt":
            name_tok = st.children[0]
            if str(name_tok) in systems:
                raise b.src.error(f"a second lsystem named '{name_tok}'", name_tok.line, name_tok.column,
                                  len(name_tok))
            sub = type(b)(b.src)  # a builder of the same kind for the block's own statements
            sub.declared = list(b.declared)
            sub.warnings = b.warnings
            sub.base_settings = dict(settings)
            sub.base_seed = seed
            sub.block = name_tok
            sub.live = b.live
            systems[str(name_tok)] = sub.build(Tree("start", [c for c in st.children[1:] if isinstance(c, Tree)]))
        elif kind == "player_stmt":
            players.append(_player(b, st, settings))
        elif kind == "interpret_stmt":
            interpret = str(st.children[0])
        elif kind == "meter_stmt":
            meter = _meter(b, st)
    has_main = any(st.data == "axiom_stmt" for st in stmts)
    seen: dict[str, PlayerSpec] = {}
    for p in players:
        if p.name in seen:
            raise b.src.error(f"a second player named '{p.name}' (the first is on line {seen[p.name].line})",
                              p.line, p.column, len(p.name))
        seen[p.name] = p
        if p.system is not None and p.system not in systems:
            known = ", ".join(systems) or "none"
            raise b.src.error(f"player '{p.name}' plays lsystem '{p.system}', which is not defined"
                              f"{_suggest(p.system, systems)} (lsystems: {known})", p.line, p.column, len(p.name))
        if p.system is None and not has_main:
            raise b.src.error(f"player '{p.name}' plays the file's main L-system, but the file has no top-level "
                              f"axiom; name an lsystem block: 'player {p.name}: {next(iter(systems), 'melody')}'",
                              p.line, p.column, len(p.name))
    return {"systems": tuple(systems.items()), "players": tuple(players), "interpret": interpret, "meter": meter}
