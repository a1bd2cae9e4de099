"""``live NAME = SOURCE(...);`` in both languages: a name bound to a live MIDI input (thesis 11.8).

    live tension = cc(1, default 0.5, min 0, max 1);   // controller 1 (the mod wheel), any channel
    live bend    = bend(channel 1, min -2, max 2);      // pitch bend on channel 1, -2 .. 2
    live press   = pressure();                          // channel pressure, 0 .. 1
    live loud    = velocity(min 40, max 127);           // the velocity of the notes played
    live call    = notes(channel 1);                    // the notes played: the "played before" context

Arguments are constant expressions (``set`` names may be used); ``default`` is the value before anything
arrives and whenever nothing is connected (offline renders); it defaults to ``min`` (0), ``max`` to 1.
One grammar rule (``live_stmt`` in lsys.lark and cell.lark), one builder here: :func:`live_binding`.
"""

from __future__ import annotations

from collections.abc import Mapping

from lark import Token, Tree

from lsys_studio.lang.expr import check_expr, fold_constant, from_tree, suggest
from lsys_studio.lang.source import Source
from lsys_studio.music.live import LIVE_SOURCES, LiveBinding

__all__ = ["live_binding", "check_live_names"]

_KEYS = ("default", "min", "max", "channel")


def live_binding(tree: Tree, src: Source, settings: Mapping[str, float]) -> LiveBinding:
    """The binding of one ``live_stmt`` tree (checked; a located error for anything wrong)."""
    tokens = [c for c in tree.children if isinstance(c, Token)]
    name_tok = next(t for t in tokens if t.type == "NAME")
    call_tok = next(t for t in tokens if t.type == "CALL_OPEN")
    source = str(call_tok)[:-1]
    if source not in LIVE_SOURCES:
        raise src.error(f"'{source}' is not a live input{suggest(source, LIVE_SOURCES)} (live inputs: "
                        f"{', '.join(f'{k}() {v}' for k, v in LIVE_SOURCES.items())})",
                        call_tok.line, call_tok.column, len(source))
    positional: list[tuple[float, Tree]] = []
    keys: dict[str, float] = {}
    for arg in (c for c in tree.children if isinstance(c, Tree) and c.data in ("live_kw", "live_pos")):
        key = str(arg.children[0]) if arg.data == "live_kw" else None
        e = from_tree(arg.children[-1])
        check_expr(e, src, settings, f" in 'live {name_tok}'")
        value = fold_constant(e, src, f"live {name_tok}", settings)
        if key is None:
            if keys:
                raise src.error("a number without a name after named arguments (write e.g. 'default 0.5')",
                                e.line, e.column)
            positional.append((value, e))
            continue
        if key in keys:
            raise src.error(f"'{key}' given twice", arg.meta.line, arg.meta.column, len(key))
        keys[key] = value
    wanted = 1 if source == "cc" else 0
    if len(positional) != wanted:
        where = positional[wanted][1] if len(positional) > wanted else None
        line, col = (where.line, where.column) if where is not None else (call_tok.line, call_tok.column)
        raise src.error(f"{source}() takes {'a controller number' if wanted else 'no number'} "
                        f"{'and ' if wanted else ''}named arguments ({', '.join(_KEYS)}): "
                        f"e.g. {'cc(1, default 0.5)' if wanted else source + '(channel 1)'}", line, col)
    number = None
    if source == "cc":
        value, e = positional[0]
        if not (float(value).is_integer() and 0 <= value <= 127):
            raise src.error(f"a controller number is a whole number from 0 to 127, not {value:g}", e.line, e.column)
        number = int(value)
    channel = keys.get("channel")
    if channel is not None and not (float(channel).is_integer() and 1 <= channel <= 16):
        raise src.error(f"a MIDI channel is a whole number from 1 to 16, not {channel:g}", name_tok.line,
                        name_tok.column, len(name_tok))
    if source == "notes" and set(keys) - {"channel"}:
        raise src.error("notes() takes only a channel (the notes are the 'played before' context, not a value)",
                        call_tok.line, call_tok.column, len(source))
    low, high = keys.get("min", 0.0), keys.get("max", 1.0)
    return LiveBinding(str(name_tok), source, number, None if channel is None else int(channel),
                       keys.get("default", low), low, high, name_tok.line, name_tok.column)


def check_live_names(bindings: list[LiveBinding], src: Source, taken: Mapping[str, object], what: str) -> None:
    """Each bound name once, and none that the program already uses for something else (``what``)."""
    seen: dict[str, LiveBinding] = {}
    for b in bindings:
        if b.name in seen:
            raise src.error(f"'{b.name}' is bound twice (first on line {seen[b.name].line})", b.line, b.column,
                            len(b.name))
        if b.name in taken:
            raise src.error(f"'{b.name}' is already {what}: a live name needs a name of its own", b.line, b.column,
                            len(b.name))
        seen[b.name] = b
