"""Turtle interpretation: a word becomes geometry (thesis chapter 6; 8.2.1 and 8.3 for timed systems).

The state of 6.3 is position, the H/L/U frame (a unit quaternion), the transformation T applied to
instanced geometry, colour and alpha, drawing radius and level of detail; '[' and ']' save and
restore all of it. Commands and their defaults come from :mod:`.turtle_commands`; ``equiv`` aliases
are honoured. The word is interpreted without a per-module Python loop: per-code action tables turn
its codes into arrays, and :mod:`.turtle_tree` composes them along each module's branch path.
The frame starts with H = +y (up), L = -x and U = +z, so a plant grows up the screen of a viewer
looking down -z. :mod:`.turtle_reference` is the plain per-module version of the same semantics.
"""

from __future__ import annotations

import itertools
from collections.abc import Hashable, Mapping, MutableMapping, Sequence
from dataclasses import dataclass, fields, replace

import numpy as np

from lsys_studio.errors import Diagnostic, LSysError, SourceError
from lsys_studio.geometry import Cylinders, Geometry, Lines, Primitives, TurtlePath
from lsys_studio.geometry.turtle_commands import (
    ACTIONS,
    COMMANDS,
    PRIMITIVES,
    SETTINGS,
    TurtleCommand,
    default_value,
)
from lsys_studio.interpret.turtle_math import (
    INITIAL_FRAME,
    Q0,
    Q0_INV,
    cos_sin_degrees,
    hsv_to_rgb,
    quat_to_frames,
    shear_matrix,
    world_frames,
)
from lsys_studio.interpret.turtle_tree import BracketTree, PathValues, UnbalancedBracket, mat3_mul, quat_mul

__all__ = ["Turtle", "TurtleSettings", "TurtleError", "resolve_command", "check_program", "word_codes",
           "INITIAL_FRAME"]

ACTION_ID = {name: i + 1 for i, name in enumerate(ACTIONS)}  # 0: not a turtle command
MAX_PARAMS = max(c.arity for c in COMMANDS.values())
_IDENTITY3 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


class TurtleError(LSysError, ValueError):
    """A word the turtle cannot interpret (too many parameters, a value that is not a number...)."""


@dataclass(frozen=True, slots=True)
class TurtleSettings:
    """The global defaults of 6.1: ``length`` l, ``angle`` delta in degrees, starting width and lod."""

    length: float = SETTINGS["length"][0]
    angle: float = SETTINGS["angle"][0]
    width: float = SETTINGS["width"][0]
    lod: float = SETTINGS["lod"][0]

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, int | float) or not np.isfinite(v):
                raise TurtleError(f"turtle setting '{f.name}' must be a finite number, not {v!r}")
        if not 0.0 <= self.lod <= 1.0:
            raise TurtleError(f"turtle setting 'lod' must be in 0..1, not {self.lod:g}")
        if self.width < 0:
            raise TurtleError(f"turtle setting 'width' must be 0 or more, not {self.width:g}")

    @classmethod
    def from_program(cls, settings: Mapping[str, float], **overrides: float | None) -> TurtleSettings:
        """Settings named in a program's ``set`` statements, then any non-None ``overrides``."""
        values = {k: float(settings[k]) for k in SETTINGS if k in settings}
        values.update({k: float(v) for k, v in overrides.items() if v is not None})
        return cls(**values)


def resolve_command(name: str, equivalents: Mapping[str, str] | None = None) -> TurtleCommand | None:
    """The turtle command a module name stands for, following ``equiv`` aliases (None: no command)."""
    seen = set()
    while name not in COMMANDS and equivalents and name in equivalents and name not in seen:
        seen.add(name)
        name = equivalents[name]
    return COMMANDS.get(name)


def word_codes(word) -> np.ndarray:
    """The word's module codes as an integer array (one byte per module for small alphabets)."""
    if len(word.alphabet) < 256:
        return np.frombuffer(word.codes.encode("latin-1"), np.uint8)
    return np.frombuffer(word.codes.encode("utf-32-le", "surrogatepass"), np.uint32)


class _Tables:
    """Per-code lookup tables for one alphabet."""

    def __init__(self, names: Sequence[str], settings: TurtleSettings, equivalents: Mapping[str, str] | None):
        k = len(names)
        self.action = np.zeros(k, np.int8)
        self.axis = np.full(k, -1, np.int8)
        self.sign = np.zeros(k, np.float64)
        self.arity = np.zeros(k, np.int64)
        self.defaults = np.zeros((k, MAX_PARAMS), np.float64)
        self.scale_axes = np.zeros((k, 3), np.float64)
        self.prim = np.full(k, -1, np.int8)
        self.refs: list[tuple[int, int, int]] = []  # (code, param, referenced param)
        self.commands: list[TurtleCommand | None] = []
        for code, name in enumerate(names):
            cmd = resolve_command(name, equivalents)
            self.commands.append(cmd)
            if cmd is None:
                continue
            self.action[code] = ACTION_ID[cmd.action]
            self.axis[code], self.sign[code] = cmd.axis, cmd.sign
            self.arity[code] = cmd.arity
            self.scale_axes[code] = cmd.scale_axes
            if cmd.action == "primitive":
                self.prim[code] = PRIMITIVES.index(cmd.name)
            pnames = [p.name for p in cmd.params]
            for j, p in enumerate(cmd.params):
                v = default_value(p.default, settings.length, settings.angle)
                if v is None:  # another parameter's value: its default here, its given value when given
                    r = pnames.index(p.default)
                    self.refs.append((code, j, r))
                    self.defaults[code, j] = self.defaults[code, r]
                else:
                    self.defaults[code, j] = v


class _Elements:
    """The turtle-relevant modules of a word: word positions, codes, actions and parameters.

    ``params`` is None when the word gives no parameters (and no scale): values then come from the
    per-code default table, so no (n, 4) array is built for the common case."""

    def __init__(self, module, code, action, params, tables: _Tables, defaulted=None):
        self.module, self.code, self.action, self.params, self.tables = module, code, action, params, tables
        #: which elements take their first parameter's unscaled default (None: all of them)
        self.defaulted = defaulted
        self.counts = np.bincount(action, minlength=len(ACTIONS) + 1)

    def __len__(self) -> int:
        return len(self.action)

    def where(self, *actions: str) -> np.ndarray:
        ids = [ACTION_ID[a] for a in actions if self.counts[ACTION_ID[a]]]
        if not ids:
            return np.zeros(0, np.int64)
        if sum(self.counts[i] for i in ids) == len(self.action):
            return np.arange(len(self.action))
        return np.flatnonzero(np.isin(self.action, ids) if len(ids) > 1 else self.action == ids[0])

    def p(self, idx: np.ndarray, j: int = 0) -> np.ndarray:
        """Parameter ``j`` of the elements ``idx``."""
        if self.params is None:
            return self.tables.defaults[self.code[idx], j]
        return self.params[idx, j]

    def p3(self, idx: np.ndarray) -> np.ndarray:
        return np.stack([self.p(idx, j) for j in range(3)], axis=1)


class Turtle:
    """Interprets words as geometry; one turtle serves any number of words and alphabets."""

    def __init__(self, settings: TurtleSettings | None = None, equivalents: Mapping[str, str] | None = None):
        self.settings = settings or TurtleSettings()
        self.equivalents = dict(equivalents or {})
        self._tables: dict[tuple[str, ...], _Tables] = {}

    @classmethod
    def for_model(cls, model, **overrides: float | None) -> Turtle:
        """A turtle with a program's ``set length/angle/width/lod`` and ``equiv`` aliases."""
        return cls(TurtleSettings.from_program(model.settings_dict, **overrides), model.equivalents)

    def with_settings(self, **changes: float) -> Turtle:
        return Turtle(replace(self.settings, **changes), self.equivalents)

    def tables(self, alphabet) -> _Tables:
        key = tuple(alphabet.names)
        t = self._tables.get(key)
        if t is None:
            t = self._tables[key] = _Tables(key, self.settings, self.equivalents)
        return t

    # ---- interpretation
    def interpret(self, word, *, scale: np.ndarray | Sequence[float] | None = None,
                  ids: Sequence[Hashable] | None = None,
                  detached: MutableMapping[Hashable, tuple] | None = None, links: bool = False) -> Geometry:
        """The geometry of ``word``.

        ``scale`` (one factor per module) multiplies every parameter a module gives the turtle, its
        defaults included: the development functions of timed systems (8.2.1). ``ids`` (one stable
        identity per module) and ``detached`` (a dict kept between calls) make '%' work over time:
        the first reading of a '%' stores its (position, quaternion) under its id, later readings
        restore it (8.3). Without ``ids`` a '%' changes nothing, as on its first reading.
        ``links`` also fills ``path.parent`` and ``path.branched`` (what sonification needs).
        """
        el = self._elements(word, self.tables(word.alphabet), scale)
        if len(el) == 0:
            return Geometry.empty(self.settings)
        try:
            tree = BracketTree(el.action == ACTION_ID["push"], el.action == ACTION_ID["pop"])
        except UnbalancedBracket as exc:
            raise TurtleError(f"module {int(el.module[exc.index])} is a ']' that closes no '['") from None
        moves, prims, detach = el.where("draw", "move"), el.where("primitive"), el.where("detach")
        keys = [ids[int(i)] for i in el.module[detach]] if len(detach) and ids is not None and \
            detached is not None else []
        resets = None
        known = [i for i, k in enumerate(keys) if k in detached]
        if known:
            stored = [detached[keys[i]] for i in known]
            resets = (detach[known], np.array([s[0] for s in stored], float).reshape(-1, 3),
                      np.array([s[1] for s in stored], float).reshape(-1, 4))
        orient = self._orientation(el, tree, resets)
        heading, up = orient.heading_up(moves)
        positions = self._positions(tree, moves, el.p(moves)[:, None] * heading, resets, orient.planar)
        ends = np.stack(positions.after(moves), axis=1)
        starts = np.stack(positions.before(moves), axis=1)
        new = [i for i, k in enumerate(keys) if k not in detached]
        if new:
            at = detach[new]
            pos, q = np.stack(positions.after(at), axis=1), orient.quats(at)
            for j, i in enumerate(new):
                detached[keys[i]] = (tuple(float(x) for x in pos[j]), tuple(float(x) for x in q[j]))
        state = _DrawingState(el, tree, self.settings)
        draws = el.action[moves] == ACTION_ID["draw"]
        width = state.width(moves)
        color = state.color(moves)
        if width is None and bool(draws.all()):  # only lines: no selection to copy
            lines = Lines(starts, ends, color, el.module[moves])
            cylinders = Geometry.empty().cylinders
        else:
            w = np.full(len(moves), self.settings.width) if width is None else width
            line, cyl = np.flatnonzero(draws & (w <= 0)), np.flatnonzero(draws & (w > 0))
            lines = Lines(starts[line], ends[line], color[line], el.module[moves[line]])
            cm = moves[cyl]
            cylinders = Cylinders(starts[cyl], ends[cyl], w[cyl], orient.frames(cm), color[cyl], state.lod(cm),
                                  el.module[cm])
        primitives = Geometry.empty().primitives
        if len(prims):
            pose = np.zeros((len(prims), 4, 4))
            pose[:, :3, :3] = orient.frames(prims) @ state.transform(prims)
            pose[:, :3, 3] = np.stack(positions.after(prims), axis=1)
            pose[:, 3, 3] = 1.0
            primitives = Primitives(el.tables.prim[el.code[prims]].astype(np.uint8), pose, el.p3(prims),
                                    state.color(prims), state.lod(prims), el.module[prims])
        parent = branched = None
        if links:
            parent, branched = self._links(el, tree, moves)
        path = TurtlePath(starts, ends, draws, heading, up, el.module[moves], tree.level[moves].astype(np.int64),
                          parent, branched)
        return Geometry(lines, cylinders, primitives, path, self.settings)

    # ---- stages
    def _elements(self, word, tables: _Tables, scale) -> _Elements:
        codes = word_codes(word)
        act = tables.action[codes]
        if act.all():  # every module is a turtle command (a common case): no selection to copy
            rel, code = np.arange(len(act)), codes
        else:
            rel = np.flatnonzero(act)
            code, act = codes[rel], act[rel]
        if word.params is None and scale is None:
            return _Elements(rel, code, act, None, tables)
        params = tables.defaults[code]
        counts = np.zeros(len(rel), np.int64)
        if word.params is not None and len(rel):
            plist = [word.params[i] for i in rel.tolist()]
            has = np.fromiter((p is not None for p in plist), bool, len(plist))
            with_p = np.flatnonzero(has)
            given = [plist[i] for i in with_p.tolist()]
            lens = np.fromiter(map(len, given), np.int64, len(given))
            too_many = lens > tables.arity[code[with_p]]
            if too_many.any():
                j = int(with_p[np.argmax(too_many)])
                cmd = tables.commands[code[j]]
                name = word.alphabet.names[code[j]]
                raise TurtleError(f"module {int(rel[j])} '{name}' has {len(plist[j])} parameters; the turtle "
                                  f"command {cmd.signature()} takes at most {cmd.arity}")
            if len(given):
                flat = np.fromiter(itertools.chain.from_iterable(given), np.float64, int(lens.sum()))
                rows = np.repeat(with_p, lens)
                cols = np.arange(len(flat)) - np.repeat(np.cumsum(lens) - lens, lens)
                params[rows, cols] = flat
                counts[with_p] = lens
        for c, j, r in tables.refs:  # a default naming an earlier parameter takes its value
            sel = (code == c) & (counts <= j)
            params[sel, j] = params[sel, r]
        if scale is not None:
            params *= np.asarray(scale, np.float64)[rel][:, None]
        bad = ~np.isfinite(params).all(axis=1)  # defaults come from finite settings: given values or scales
        if bad.any():
            j = int(np.argmax(bad))
            raise TurtleError(f"module {int(rel[j])} '{word.alphabet.names[code[j]]}' gives the turtle a "
                              f"value that is not a finite number")
        return _Elements(rel, code, act, params, tables, (counts == 0) & (scale is None))

    def _orientation(self, el: _Elements, tree: BracketTree, resets) -> _Orientation:
        turns = el.where("turn")
        tc = el.code[turns]
        axis = el.tables.axis[tc]
        angle = el.p(turns) * el.tables.sign[tc]
        if resets is None and bool((axis == 2).all()):  # all turns about U: angles simply add
            return self._planar(el, tree, turns, tc, angle)
        half = np.radians(angle) / 2
        s, c = np.sin(half), np.cos(half)
        comps = [c] + [np.where(axis == a, s, 0.0) for a in range(3)]
        events, flags = turns, None
        if resets is not None:
            at, _pos, q = resets
            events = np.concatenate([turns, at])
            order = np.argsort(events, kind="stable")
            events = events[order]
            local = quat_mul(tuple(np.full(len(q), v) for v in Q0_INV), tuple(q.T))
            comps = [np.concatenate([cc, local[k]])[order] for k, cc in enumerate(comps)]
            flags = np.concatenate([np.zeros(len(turns), bool), np.ones(len(at), bool)])[order]
        # quaternions relative to the starting frame (kept exact: INITIAL_FRAME is applied to the result)
        unit = (1.0, 0.0, 0.0, 0.0)
        return _Orientation(tree.product(events, tuple(comps), quat_mul, unit, unit, flags), False)

    def _planar(self, el: _Elements, tree: BracketTree, turns, tc, angle) -> _Orientation:
        """Angles about U: default turns are counted in whole units of delta and of 180 degrees (exact
        sums, one rounding at the end), given or scaled angles are summed as they are."""
        sign = el.tables.sign[tc]
        default = np.ones(len(turns), bool) if el.defaulted is None else el.defaulted[turns]
        half = np.abs(sign) == 180.0
        units = {"delta": np.where(default & ~half, sign, 0.0), "half": np.where(default & half, 1.0, 0.0),
                 "given": np.where(default, 0.0, angle)}
        names = [k for k, v in units.items() if v.any()] or ["given"]
        delta = self.settings.angle
        exact = all(np.all(np.mod(units[k], 90.0) == 0) for k in names if k == "given") and \
            ("delta" not in names or delta % 90 == 0)
        scan = tree.sums(turns, tuple(units[k] for k in names), (0.0,) * len(names))
        return _Orientation(scan, True, exact, names, delta)

    def _positions(self, tree: BracketTree, moves, disp, resets, planar: bool) -> PathValues:
        k = 2 if planar and resets is None else 3  # planar turtles stay in z = 0
        comps = tuple(disp[:, i] for i in range(k))
        if resets is None:
            values = tree.sums(moves, comps, (0.0,) * k)
            return values if k == 3 else _Padded(values)
        at, stored, _q = resets
        events = np.concatenate([moves, at])
        order = np.argsort(events, kind="stable")
        comps = tuple(np.concatenate([c, stored[:, i]])[order] for i, c in enumerate(comps))
        flags = np.concatenate([np.zeros(len(moves), bool), np.ones(len(at), bool)])[order]
        return tree.sums(events[order], comps, (0.0, 0.0, 0.0), flags)

    def _links(self, el: _Elements, tree: BracketTree, moves) -> tuple[np.ndarray, np.ndarray]:
        """Each move's predecessor on its branch path, and whether a '[' lies between them."""
        if len(moves) == 0:
            return np.zeros(0, np.int64), np.zeros(0, bool)
        prev = tree.last(moves).before(moves)[0].astype(np.int64)
        opens_before = np.cumsum(el.action == ACTION_ID["push"])
        branched = (prev >= 0) & (opens_before[moves] > opens_before[moves[np.maximum(prev, 0)]])
        return prev, branched


class _Padded:
    """Planar positions: the scan's x and y with z = 0."""

    def __init__(self, values: PathValues):
        self.values = values

    def after(self, elements):
        x, y = self.values.after(elements)
        return x, y, np.zeros(len(x))

    def before(self, elements):
        x, y = self.values.before(elements)
        return x, y, np.zeros(len(x))


class _Orientation:
    """The frame on every path: an angle about U when all turns are about U, else a quaternion."""

    def __init__(self, values: PathValues, planar: bool, right_angles: bool = False, units=(), delta=0.0):
        self.values, self.planar, self.right_angles = values, planar, right_angles
        self.units, self.delta = units, delta

    def theta(self, elements) -> np.ndarray:
        """Planar: the world angle of H (degrees, 90 = up) after each element."""
        theta = np.full(len(elements), 90.0)
        for name, got in zip(self.units, self.values.after(elements), strict=True):
            if name == "delta":
                theta += np.mod(got * self.delta, 360.0)
            elif name == "half":
                theta += np.mod(got, 2.0) * 180.0
            else:
                theta += got
        return theta

    def _raw(self, elements):
        if self.planar:
            theta = self.theta(elements)
            if self.right_angles:  # exact: quarter turns only
                k = np.rint(theta / 90.0).astype(np.int64) % 4
                return _QUARTER_COS[k], _QUARTER_SIN[k]
            return cos_sin_degrees(theta)
        got = self.values.after(elements)
        norm = np.sqrt(got[0] ** 2 + got[1] ** 2 + got[2] ** 2 + got[3] ** 2)
        return tuple(c / norm for c in got)

    def heading_up(self, elements) -> tuple[np.ndarray, np.ndarray]:
        raw = self._raw(elements)
        if self.planar:
            c, s = raw
            heading, up = np.zeros((len(c), 3)), np.zeros((len(c), 3))
            heading[:, 0], heading[:, 1], up[:, 2] = c, s, 1.0
            return heading, up
        w, x, y, z = raw  # columns H and U of INITIAL_FRAME @ R(q), written out
        heading, up = np.empty((len(w), 3)), np.empty((len(w), 3))
        heading[:, 0] = -2 * (x * y + w * z)
        heading[:, 1] = 1 - 2 * (y * y + z * z)
        heading[:, 2] = 2 * (x * z - w * y)
        up[:, 0] = -2 * (y * z - w * x)
        up[:, 1] = 2 * (x * z + w * y)
        up[:, 2] = 1 - 2 * (x * x + y * y)
        return heading, up

    def frames(self, elements) -> np.ndarray:
        raw = self._raw(elements)
        if not self.planar:
            return world_frames(quat_to_frames(raw))
        c, s = raw
        f = np.zeros((len(c), 3, 3))
        f[:, 0, 0], f[:, 1, 0], f[:, 0, 1], f[:, 1, 1], f[:, 2, 2] = c, s, -s, c, 1.0
        return f

    def quats(self, elements) -> np.ndarray:
        if not self.planar:
            q = self._raw(elements)
            return np.stack(quat_mul(tuple(np.full(len(q[0]), v) for v in Q0), q), axis=1)
        c, s = cos_sin_degrees(self.theta(elements) / 2)
        z = np.zeros(len(c))
        return np.stack([c, z, z, s], axis=1)


_QUARTER_COS = np.array([1.0, 0.0, -1.0, 0.0])
_QUARTER_SIN = np.array([0.0, 1.0, 0.0, -1.0])


class _DrawingState:
    """Width, level of detail, colour and transformation on any element's path ('last setter wins')."""

    def __init__(self, el: _Elements, tree: BracketTree, settings: TurtleSettings):
        self.el, self.tree, self.settings = el, tree, settings
        self._scans: dict[str, tuple] = {}

    def _last(self, name: str, actions: tuple[str, ...], values_of, initial, elements) -> np.ndarray | None:
        """None when no module sets this (the initial value everywhere)."""
        if name not in self._scans:
            ev = self.el.where(*actions)
            self._scans[name] = (self.tree.last(ev), values_of(ev)) if len(ev) else (None, None)
        scan, values = self._scans[name]
        if scan is None:
            return None
        init = np.asarray(initial, float)
        got = scan.after(elements)[0].astype(np.int64)
        out = np.empty((len(elements), *init.shape))
        have = got >= 0
        out[have] = values[got[have]]
        out[~have] = init
        return out

    def width(self, elements) -> np.ndarray | None:
        return self._last("width", ("width",), lambda ev: np.maximum(self.el.p(ev), 0.0), self.settings.width,
                          elements)

    def lod(self, elements) -> np.ndarray:
        got = self._last("lod", ("lod",), lambda ev: np.clip(self.el.p(ev), 0.0, 1.0), self.settings.lod,
                         elements)
        return np.full(len(elements), self.settings.lod) if got is None else got

    def color(self, elements) -> np.ndarray:
        rgb = self._last("rgb", ("rgb", "hsv"), self._rgb, np.ones(3), elements)
        alpha = self._last("alpha", ("alpha",), lambda ev: np.clip(self.el.p(ev), 0.0, 1.0), 1.0, elements)
        out = np.ones((len(elements), 4), np.float32)
        if rgb is not None:
            out[:, :3] = rgb
        if alpha is not None:
            out[:, 3] = alpha
        return out

    def _rgb(self, ev) -> np.ndarray:
        p = self.el.p3(ev)
        rgb = np.clip(p, 0.0, 1.0)
        is_hsv = self.el.action[ev] == ACTION_ID["hsv"]
        if is_hsv.any():
            q = p[is_hsv]
            rgb[is_hsv] = np.stack(hsv_to_rgb(q[:, 0], q[:, 1], q[:, 2]), axis=1)
        return rgb

    def transform(self, elements) -> np.ndarray:
        el = self.el
        ev = el.where("scale", "shear", "reset")
        if len(ev) == 0 or len(elements) == 0:
            return np.broadcast_to(np.eye(3), (len(elements), 3, 3))
        mats = np.broadcast_to(np.eye(3), (len(ev), 3, 3)).copy()
        act, p0 = el.action[ev], el.p(ev)
        sc = act == ACTION_ID["scale"]
        if sc.any():
            axes = el.tables.scale_axes[el.code[ev[sc]]]
            mats[sc] = (1.0 + axes * (p0[sc, None] - 1.0))[:, :, None] * np.eye(3)
        for i in np.flatnonzero(act == ACTION_ID["shear"]).tolist():
            e = ev[i:i + 1]
            mats[i] = shear_matrix(el.p(e, 0)[0], [el.p(e, j)[0] for j in (1, 2, 3)])
        comps = tuple(mats[:, i, k].copy() for i in range(3) for k in range(3))
        got = self.tree.product(ev, comps, mat3_mul, _IDENTITY3, _IDENTITY3,
                                act == ACTION_ID["reset"]).after(elements)
        return np.stack(got, axis=1).reshape(-1, 3, 3)


def check_program(model) -> list[Diagnostic]:
    """Warnings about turtle use in a program: undeclared multi-letter commands, too many parameters.

    Too many parameters for a command is an error (raised as :class:`SourceError`).
    """
    equivalents = model.equivalents
    templates = [t for t in model.axiom]
    for p in model.productions:
        templates.extend(p.successor)
    src_lines = (model.source_text or "").splitlines()
    errors, warnings = [], []

    def diag(msg, t, length, severity):
        line = src_lines[t.line - 1] if 0 < t.line <= len(src_lines) else ""
        return Diagnostic(msg, model.name, t.line, t.column, line, length, severity)

    multi = {n for n in COMMANDS if len(n) > 1}
    i = 0
    while i < len(templates):
        t = templates[i]
        cmd = resolve_command(t.name, equivalents)
        if cmd is not None and t.args is not None and len(t.args) > cmd.arity:
            errors.append(diag(f"the turtle command {cmd.signature()} takes at most {cmd.arity} "
                               f"parameter{'s' if cmd.arity != 1 else ''}, not {len(t.args)}", t,
                               len(t.name), "error"))
        j, text = i, t.name
        while (j + 1 < len(templates) and templates[j + 1].line == t.line
               and templates[j + 1].column == templates[j].column + len(templates[j].name)
               and len(templates[j].name) == 1 and templates[j + 1].name.isalnum()):
            j += 1
            text += templates[j].name
            if text in multi:
                warnings.append(diag(f"'{text}' reads as {j - i + 1} modules ({' '.join(text)}); to use the "
                                     f"turtle command {text} write it apart from its neighbours, e.g. 'F {text} F'", t, len(text),
                                     "warning"))
                break
        i += 1
    if errors:
        raise SourceError(errors)
    return warnings
