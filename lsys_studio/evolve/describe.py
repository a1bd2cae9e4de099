"""What a mutation did, in a composer's words (issue 17 e): the parent and the child program compared as
music — "lead: the 3rd rule now moves up a fifth (was a fourth)", "tempo 96 → 112", "a new rule for the
bass" — instead of the operator codes of the log (K.4, D.2 ...), which stay in the lineage file.

Both languages are compared the same way: settings, then each voice's rules (an ``.lsys`` production, a
``.cell`` module's rules and geom), their successors read through the player's command table.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence

from lsys_studio.lang.cell_model import CellProgram, ModuleDef, SystemDef
from lsys_studio.lang.expr import Binary, Call, Expr, Unary, children, evaluate, expr_text
from lsys_studio.lang.lsystem_model import LSystem
from lsys_studio.music.commands import BY_NAME

__all__ = ["describe_change", "interval_name", "ordinal"]

_SETTING_WORDS = {"bpm": "tempo", "steps": "steps of growth", "beats": "length (beats)", "seed": "random seed",
                  "pickup": "pickup (beats)", "timestep": "time step (beats)"}
_INTERVALS = ("a unison", "a semitone", "a tone", "a minor third", "a major third", "a fourth", "a tritone",
              "a fifth", "a minor sixth", "a major sixth", "a minor seventh", "a major seventh", "an octave")
_DEGREES = {1: "a unison", 2: "a second", 3: "a third", 4: "a fourth", 5: "a fifth", 6: "a sixth",
            7: "a seventh", 8: "an octave"}
_DURATION_WORDS = {"WN": "whole notes", "HN": "half notes", "QN": "quarter notes", "EN": "eighth notes",
                   "SN": "sixteenth notes", "TN": "thirty-second notes", "XN": "sixty-fourth notes"}
_MAX_LINES = 6  # a long crossover is summed up in its first few changes
_SHORT = 28  # characters of an expression quoted whole; a longer one is quoted where it changed


def ordinal(n: int) -> str:
    """1 -> "1st", 2 -> "2nd", 3 -> "3rd", 11 -> "11th"."""
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def interval_name(semitones: float) -> str:
    """"up a fifth", "down a tone", "up 2 octaves and a third" (a chromatic interval in semitones)."""
    if semitones != int(semitones):
        return f"{'up' if semitones > 0 else 'down'} {abs(semitones):g} semitones"
    s = int(semitones)
    if s == 0:
        return "to the same pitch"
    octaves, rest = divmod(abs(s), 12)
    if rest == 0:
        words = "an octave" if octaves == 1 else f"{octaves} octaves"
    else:
        span = "an octave" if octaves == 1 else f"{octaves} octaves"
        words = _INTERVALS[rest] if not octaves else f"{span} and {_INTERVALS[rest]}"
    return f"{'up' if s > 0 else 'down'} {words}"


def _value(e: Expr | None) -> float | None:
    """The value of a constant expression (None when it depends on the module's parameters)."""
    if e is None:
        return None
    try:
        return float(evaluate(e, {}))
    except Exception:  # a variable or a call that needs the development: not a constant
        return None


def _number(e: Expr | None) -> str:
    v = _value(e)
    if v is not None:
        return f"{v:g}"
    if e is None:
        return ""
    text = expr_text(e)
    return text if len(text) <= _SHORT else "a longer expression"


def _text(e: Expr | None) -> str:
    return expr_text(e) if e is not None else ""


def _shape(e: Expr) -> tuple:
    """A node without its children and position: what must match for two nodes to be "the same place"."""
    if isinstance(e, Binary | Unary):
        return (type(e), e.op)
    if isinstance(e, Call):
        return (Call, e.name, len(e.args))
    return (type(e), _text(e))


def _expr_change(a: Expr | None, b: Expr | None) -> str:
    """"x > 2 → x > 3" for short expressions; for long ones (a macro expanded) the smallest part that
    changed: "… 0 == 0 → 0 > 0 …"."""
    ta, tb = _text(a), _text(b)
    if a is None or b is None or (len(ta) <= _SHORT and len(tb) <= _SHORT):
        return f"{tb or 'always'} (was {ta or 'always'})"
    while _shape(a) == _shape(b):
        diff = [(x, y) for x, y in zip(children(a), children(b), strict=True) if _text(x) != _text(y)]
        if len(diff) != 1:
            break
        a, b = diff[0]
    return f"… {_short(_text(b))} … (was … {_short(_text(a))} …)"


def _short(text: str) -> str:
    return text if len(text) <= 2 * _SHORT else text[:2 * _SHORT - 1] + "…"


# ---------------------------------------------------------------- one module of a successor or geom, in words

def _phrase(name: str, args: Sequence[Expr] | None) -> str:
    """What one module says to the player, in words ("moves up a fifth", "plays a note", "a 'B'")."""
    args = tuple(args or ())
    if name in ("incN",) and args:
        v = _value(args[0])
        if len(args) > 1:  # a diatonic interval in the key
            if v is not None and float(v).is_integer() and abs(v) >= 1:
                words = _DEGREES.get(int(abs(v)), f"{int(abs(v))} steps")
                return f"moves {'up' if v > 0 else 'down'} {words} in the key"
            return f"moves by {_number(args[0])} steps of the key"
        return f"moves {interval_name(v)}" if v is not None else f"moves by {_number(args[0])} semitones"
    if name in ("+", "-"):
        return f"moves a semitone {'up' if name == '+' else 'down'}"
    if name == "incR" and args:
        v = _value(args[0])
        return f"moves {interval_name(12 * v)}" if v is not None else f"moves by {_number(args[0])} octaves"
    if name == "absN" and args:
        v = _value(args[0])
        if v is not None and 0 <= v <= 127 and float(v).is_integer():
            from_c = ("C", "C#", "D", "Eb", "E", "F", "F#", "G", "Ab", "A", "Bb", "B")[int(v) % 12]
            return f"jumps to {from_c}{int(v) // 12 - 1}"
        return f"jumps to pitch {_number(args[0])}"
    if name in ("N", "."):
        return "plays a note"
    if name == ",":
        return "rests"
    if name in _DURATION_WORDS:
        return f"in {_DURATION_WORDS[name]}"
    if name == "dur" and args:
        return f"in notes of {_number(args[0])} beats"
    if name == "velN" and args:
        return f"at velocity {_number(args[0])}"
    if name == "bpm" and args:
        return f"sets the tempo to {_number(args[0])}"
    if name == "bpmTo" and args:
        return f"moves the tempo to {_number(args[0])}"
    if name in ("vol", "pan", "expr") and args:
        return {"vol": "sets the volume to", "pan": "pans to", "expr": "sets the expression to"}[name] + \
            f" {_number(args[0])}"
    if name == "pc" and args:
        return f"changes instrument to program {_number(args[0])}"
    if name in ("key", "keyR") and args:
        return f"{'sets the key to' if name == 'key' else 'moves the key by'} {_number(args[0])}"
    if name in ("stac", "ten", "acc", "slur"):
        return {"stac": "staccato", "ten": "tenuto", "acc": "accented", "slur": "slurred"}[name]
    if len(name) <= 3 and name[:1] in "ABCDEFG" and name[1:2] in ("", "#", "&", "@", *"0123456789"):
        return f"{'plays' if name[0].isupper() else 'moves to'} {name[0].upper()}{name[1:]}"
    if name in BY_NAME:
        return f"{name}({', '.join(_number(a) for a in args)})" if args else name
    return f"'{name}'" + (f"({', '.join(_number(a) for a in args)})" if args else "")


def _is_music(name: str) -> bool:
    return name in BY_NAME or name in (",", ".", "+", "-") or (name[:1] in "ABCDEFG" and len(name) <= 3)


def _sequence_change(before: Sequence[tuple[str, tuple]], after: Sequence[tuple[str, tuple]]) -> list[str]:
    """How a successor (or geom) changed, one phrase per difference: "now moves up a fifth (was a fourth)",
    "plays a note more", "grows a 'B' instead of an 'A'"."""
    key = [(n, tuple(expr_text(a) for a in (args or ()))) for n, args in before]
    key2 = [(n, tuple(expr_text(a) for a in (args or ()))) for n, args in after]
    out: list[str] = []
    for op, i1, i2, j1, j2 in difflib.SequenceMatcher(None, key, key2, autojunk=False).get_opcodes():
        if op == "equal":
            continue
        old, new = before[i1:i2], after[j1:j2]
        if op == "replace" and len(old) == len(new) and all(a[0] == b[0] for a, b in zip(old, new, strict=True)):
            for (name, a), (_n, b) in zip(old, new, strict=True):
                pa, pb = _phrase(name, a), _phrase(name, b)
                if pa != pb:
                    out.append(f"now {pb} (was {_was(pa, pb)})")
                else:  # both too long to quote: say where the expression changed
                    k = next((i for i, (x, y) in enumerate(zip(a, b, strict=False)) if _text(x) != _text(y)), 0)
                    out.append(f"{pb.split(' by ')[0] if ' by ' in pb else pb}: {_expr_change(a[k], b[k])}")
            continue
        if op in ("replace", "delete"):
            out.extend(_lost(old, bool(new)))
        if op in ("replace", "insert"):
            out.extend(_gained(new))
    return out


def _was(old: str, new: str) -> str:
    """The part of the old phrase that differs ("moves up a fourth" beside "moves up a fifth": "a fourth")."""
    if "(" in old or "'" in old:  # a module with arguments: quoted whole
        return old
    a, b = old.split(), new.split()
    k = 0
    while k < min(len(a), len(b)) - 1 and a[k] == b[k]:
        k += 1
    while k and a[k - 1] in ("a", "an", "the"):  # "a fourth", not "fourth"
        k -= 1
    return " ".join(a[k:])


def _counted(items: Sequence[tuple[str, tuple]]) -> list[tuple[str, int]]:
    phrases: dict[str, int] = {}
    for name, args in items:
        p = _phrase(name, args) if _is_music(name) else f"grows a {_phrase(name, args)}"
        phrases[p] = phrases.get(p, 0) + 1
    return list(phrases.items())


def _lost(items, replaced: bool) -> list[str]:
    return [f"no longer {p}" + (f" ({n} times)" if n > 1 else "") for p, n in _counted(items)]


def _gained(items) -> list[str]:
    return [f"now also {p}" + (f" ({n} times)" if n > 1 else "") for p, n in _counted(items)]


# ---------------------------------------------------------------- .lsys

def _lsys_voices(model: LSystem) -> dict[str | None, str]:
    """Which players play each system (None: the file's main one): "lead", "bass and drums"."""
    out: dict[str | None, list[str]] = {}
    for p in model.players:
        out.setdefault(p.system, []).append(p.name)
    return {k: " and ".join(v) for k, v in out.items()}


def _systems(model: LSystem) -> list[tuple[str | None, LSystem]]:
    return [(None, model), *model.systems]


def _production_label(p) -> str:
    return p.strict.name + (f"({', '.join(p.strict.params)})" if p.strict.params else "")


def _successor(p) -> list[tuple[str, tuple]]:
    return [(m.name, tuple(m.args or ())) for m in p.successor]


def _lsys_changes(a: LSystem, b: LSystem) -> list[str]:
    voices = {**_lsys_voices(a), **_lsys_voices(b)}
    lines: list[str] = []
    b_systems = dict(_systems(b))
    for name, sa in _systems(a):
        sb = b_systems.get(name)
        if sb is None:
            continue
        voice = voices.get(name) or (f"lsystem {name}" if name else "the piece")
        if name is None and len(voices) == 1 and None not in voices:
            voice = "the piece"
        lines += [f"{voice}: the opening {c}" for c in _sequence_change(
            [(m.name, tuple(m.args or ())) for m in sa.axiom], [(m.name, tuple(m.args or ())) for m in sb.axiom])]
        lines += _rules_changes(voice, list(sa.productions), list(sb.productions))
    return lines


def _rules_changes(voice: str, pa: list, pb: list) -> list[str]:
    lines: list[str] = []
    texts_a, texts_b = [p.to_text() for p in pa], [p.to_text() for p in pb]
    for op, i1, i2, j1, j2 in difflib.SequenceMatcher(None, texts_a, texts_b, autojunk=False).get_opcodes():
        if op == "equal":
            continue
        if op == "replace" and i2 - i1 == j2 - j1:
            for k in range(i2 - i1):
                lines += _one_rule(voice, i1 + k + 1, pa[i1 + k], pb[j1 + k])
            continue
        if op in ("replace", "delete"):
            lines += [f"{voice}: the {ordinal(i + 1)} rule ({_production_label(pa[i])}) is gone" for i in range(i1, i2)]
        if op in ("replace", "insert"):
            lines += [f"a new rule for {voice}: {_production_label(pb[j])} "
                      f"{'when ' + expr_text(pb[j].condition) + ' ' if pb[j].condition is not None else ''}"
                      f"grows into {_summary(_successor(pb[j]))}" for j in range(j1, j2)]
    return lines


def _summary(items: Sequence[tuple[str, tuple]]) -> str:
    parts = [p + (f" ×{n}" if n > 1 else "") for p, n in _counted(items)]
    return ", ".join(parts[:4]) + (" ..." if len(parts) > 4 else "") if parts else "nothing (it dies)"


def _one_rule(voice: str, index: int, a, b) -> list[str]:
    where = f"{voice}: the {ordinal(index)} rule ({_production_label(b)})"
    out = []
    if (a.weight or 1.0) != (b.weight or 1.0):
        more = (b.weight or 1.0) > (a.weight or 1.0)
        out.append(f"{where} is chosen {'more' if more else 'less'} often (weight {a.weight or 1:g} → {b.weight or 1:g})")
    if _text(a.condition) != _text(b.condition):
        out.append(f"{where} now applies when {_expr_change(a.condition, b.condition)}")
    if a.terminal_age != b.terminal_age:
        out.append(f"{where}: its module now lives {b.terminal_age or 0:g} beats (was {a.terminal_age or 0:g})")
    out += [f"{where} {c}" for c in _sequence_change(_successor(a), _successor(b))]
    ages_a = [m.age for m in a.successor]
    ages_b = [m.age for m in b.successor]
    if len(ages_a) == len(ages_b) and ages_a != ages_b:
        out.append(f"{where}: its modules are born at other ages")
    return out or [f"{where} changed"]


# ---------------------------------------------------------------- .cell

def _definitions(d: SystemDef, path: str = "") -> Iterable[tuple[str, ModuleDef | SystemDef]]:
    for x in d.definitions:
        here = f"{path}::{x.name}" if path else x.name
        yield here, x
        if isinstance(x, SystemDef):
            yield from _definitions(x, here)


def _cell_voice(program: CellProgram, path: str, d) -> str:
    for p in program.players:
        if any(path.endswith(c) or path.split("::")[-1] == c.split("::")[-1] for c in p.cells):
            return p.name
    kind = "system" if isinstance(d, SystemDef) else "module"
    return f"the {d.name} {'cells' if kind == 'module' else 'system'}"


def _geom(d) -> list[tuple[str, tuple]]:
    return [(g.name, tuple(g.args or ())) for g in d.geom]


def _cells(refs) -> list[tuple[str, tuple]]:
    return [(r.name, tuple(r.args or ())) for r in (refs or ())]


def _cell_changes(a: CellProgram, b: CellProgram) -> list[str]:
    lines: list[str] = []
    defs_b = dict(_definitions(b.root))
    for path, da in _definitions(a.root):
        db = defs_b.get(path)
        if db is None or db == da:
            continue
        voice = _cell_voice(b, path, db)
        lines += [f"{voice}: each cell {c}" for c in _sequence_change(_geom(da), _geom(db))]
        if isinstance(da, SystemDef) and isinstance(db, SystemDef):
            lines += [f"{voice}: the first cells {c}" for c in _sequence_change(_cells(da.axiom), _cells(db.axiom))]
        if isinstance(da, ModuleDef) and isinstance(db, ModuleDef):
            for i, (ra, rb) in enumerate(zip(da.rules, db.rules, strict=False), 1):
                where = f"{voice}: the {ordinal(i)} rule"
                if _text(ra.predicate) != _text(rb.predicate):
                    lines.append(f"{where} now fires when {_expr_change(ra.predicate, rb.predicate)}")
                lines += [f"{where} {c}" for c in _sequence_change(_cells(ra.successor), _cells(rb.successor))]
                for ca, cb in zip(ra.calcs, rb.calcs, strict=False):
                    if _text(ca.expr) != _text(cb.expr):
                        lines.append(f"{where} sets {cb.target} to {_expr_change(ca.expr, cb.expr)}")
            if len(db.rules) > len(da.rules):
                lines.append(f"a new rule for {voice}")
            elif len(db.rules) < len(da.rules):
                lines.append(f"{voice} loses {len(da.rules) - len(db.rules)} rule(s)")
        for xa, xb in zip(da.body, db.body, strict=False):
            old = getattr(xa, "init", None) if hasattr(xa, "init") else getattr(xa, "expr", None)
            new = getattr(xb, "init", None) if hasattr(xb, "init") else getattr(xb, "expr", None)
            if _text(old) != _text(new):
                name = getattr(xa, "name", None) or ", ".join(getattr(xa, "targets", ()))
                lines.append(f"{voice}: {name} starts at {_expr_change(old, new)}")
    return lines


# ---------------------------------------------------------------- both

def _settings_changes(a, b) -> list[str]:
    sa, sb = dict(a.settings), dict(b.settings)
    out = []
    for key in sorted(set(sa) | set(sb), key=lambda k: (k != "bpm", k)):
        if sa.get(key) != sb.get(key):
            word = _SETTING_WORDS.get(key, key)
            old = f"{sa[key]:g}" if key in sa else "default"
            new = f"{sb[key]:g}" if key in sb else "default"
            out.append(f"{word} {old} → {new}")
    return out


_PLAYER_FIELDS = (("channel", "channel"), ("program", "instrument (GM program)"), ("transpose", "transposition"),
                  ("velocity", "velocity"), ("volume", "volume"), ("pan", "pan"))


def _player_changes(a: Sequence, b: Sequence) -> list[str]:
    """Changes to the players' options (positions in the text do not count)."""
    out = []
    old = {p.name: p for p in a}
    for p in b:
        q = old.get(p.name)
        if q is None:
            out.append(f"a new player {p.name}")
            continue
        for attr, word in _PLAYER_FIELDS:
            x, y = getattr(q, attr), getattr(p, attr)
            if x != y:
                out.append(f"{p.name}: {word} {x if x is not None else 'default'} → {y if y is not None else 'default'}")
    return out


def describe_change(parent, child) -> tuple[str, ...]:
    """The musical differences between a parent and a child program (same language), most telling first;
    a few lines at most (a summary line says how many more)."""
    lines = _settings_changes(parent, child)
    if isinstance(parent, LSystem) and isinstance(child, LSystem):
        lines += _lsys_changes(parent, child)
        lines += _player_changes(parent.players, child.players)
    elif isinstance(parent, CellProgram) and isinstance(child, CellProgram):
        lines += _cell_changes(parent, child)
    lines = list(dict.fromkeys(lines))
    if len(lines) > _MAX_LINES:
        lines = [*lines[:_MAX_LINES - 1], f"and {len(lines) - _MAX_LINES + 1} more changes"]
    return tuple(lines) or ("no change that changes the music's text",)

