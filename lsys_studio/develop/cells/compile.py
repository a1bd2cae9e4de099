"""Master cells (thesis 9.2.1): a checked model compiled into what instances run.

Each module or system becomes a :class:`Master` with numbered state slots, generated Python
functions for its birth, rules (predicates, state calculations, ``rate`` right-hand sides, action
arguments) and geom arguments. The code is generated from the validated AST only (see
:mod:`lsys_studio.lang.expr`): slots are ``s[i]``, enclosing systems' state ``E[k][i]``, context
cells' state ``C[m][i]``, derivatives ``D[i]``. Each predicate is also classified by what makes it
change: nothing between updates, the clock (``age``, ``time``: its flips are computed), the
``rate`` equations (flips located on the solution), or only at ticks (``==`` on a changing value).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field

from lsys_studio.develop.cells.rule_codegen import (
    Gen,
    Names,
    affine,
    comparisons,
    deps,
    is_played_note,
    note_of,
    py,
    value_code,
    walk,
)
from lsys_studio.errors import Diagnostic, EvaluationError
from lsys_studio.geometry import turtle_commands as turtle
from lsys_studio.lang.cell_check import COMPONENTS, TRUTH, Resolver, lower, lower_vector, scope_vars
from lsys_studio.lang.cell_model import ROOT, CellProgram, CellRef, Decl, GeomCmd, ModuleDef, Rule, SystemDef
from lsys_studio.lang.expr import Binary, Call, Expr, Var, evaluate, live_code
from lsys_studio.lang.functions import Env
from lsys_studio.music import commands as music

__all__ = ["Master", "CommandMaster", "CompiledRule", "Succ", "Comparison", "CompiledProgram", "compile_program",
           "ETA", "evaluation_error"]

#: Predicates that change continuously are read just after the instant (their right limit), so that
#: ``age > 1`` holds at age 1: the instant its value changes is where the rule acts.
ETA = 1e-9
_REL = ("<", ">", "<=", ">=")


def evaluation_error(program: CellProgram, what: str, line: int, column: int, exc: BaseException,
                     t: float) -> EvaluationError:
    """A failure while developing, located at the expression that failed."""
    reason = "division by zero" if isinstance(exc, ZeroDivisionError) else str(exc)
    lines = program.source_text.splitlines()
    src = lines[line - 1] if 0 < line <= len(lines) else ""
    return EvaluationError(Diagnostic(f"{reason} in {what} (at {t:.6g} beats)", program.name, max(1, line),
                                      max(1, column), src))


@dataclass(eq=False)
class Comparison:
    """One relational part ``lhs op rhs`` of a predicate, as g = lhs - rhs (its sign changes where the
    comparison may flip); ``affine``: g is a straight line in age and time."""

    g: object
    affine: bool


@dataclass(eq=False)
class Succ:
    """One cell of an axiom or successor: kind "me" (the cell stays), "new" (a master), "cmd"
    (a player/turtle command or bracket); ``args(s, age, t, dt, E, C, D, K)`` gives its parameters."""

    kind: str
    master: object = None
    args: object = None
    dx: int = 0
    dy: int = 0
    line: int = 0
    column: int = 0


@dataclass(eq=False)
class CompiledRule:
    index: int
    line: int
    column: int
    context: tuple | None  # ((dx, dy, master, dims), ...) and the context's dimension
    dims: int
    pred: object
    kind: str  # "true" | "false" | "discrete" | "clock" | "ode" | "tick"
    comparisons: tuple[Comparison, ...]
    assigns: tuple  # ((slots, fn, integer?), ...) state calculations of order 0
    rates: tuple  # ((slots, order, fn, uses D), ...)
    successor: tuple[Succ, ...] | None
    keeps_me: bool
    grid_placement: bool = False
    impure: bool = False


@dataclass(eq=False)
class Master:
    """A compiled module or system: the master cell its instances refer to."""

    path: tuple[str, ...]
    defn: ModuleDef | SystemDef
    slots: dict[str, int] = field(default_factory=dict)
    types: dict[str, str] = field(default_factory=dict)
    param_slots: list[tuple[str, list[int]]] = field(default_factory=list)
    nslots: int = 0
    outer: tuple[tuple[str, ...], ...] = ()
    init: object = None
    rules: tuple[CompiledRule, ...] = ()
    geom: tuple = ()  # ((name, fn | None, line, column), ...)
    axiom: tuple[Succ, ...] = ()
    pool: object = None  # PoolSpec with compiled fns (systems)
    pool_fns: tuple = ()
    limit_fn: object = None
    needs_ticks: bool = False
    has_context: bool = False
    has_rates: bool = False
    continuous_geom: bool = False
    sounding: bool = False
    turtle_geom: bool = False
    music_geom: bool = False
    reads_live: bool = False  # a rule or the geom reads a live name (never run as numpy arrays)
    key: float = 0.0
    position: tuple[int, int, int] | None = None
    order2: dict[int, int] = field(default_factory=dict)  # slot of x -> slot holding dx/dt
    blank: list = field(default_factory=list)  # the state before birth: 0 (or "" for strings)
    flat_params: tuple = ()  # (slot, is integer) for each argument value, vectors taking three

    is_command = False

    @property
    def is_system(self) -> bool:
        return isinstance(self.defn, SystemDef)

    @property
    def name(self) -> str:
        return self.defn.name

    @property
    def display(self) -> str:
        return "::".join(self.path[1:]) if len(self.path) > 1 else self.path[0]

    def __deepcopy__(self, memo):
        return self


@dataclass(eq=False)
class CommandMaster:
    """A player or turtle command (or a bracket) standing in a pool as a cell: no rules, no state but
    its arguments."""

    name: str
    is_command = True
    is_system = False
    rules: tuple = ()
    needs_ticks = False
    has_context = False
    has_rates = False
    continuous_geom = False
    sounding = False
    turtle_geom = False
    music_geom = True
    path: tuple = ()

    @property
    def display(self) -> str:
        return self.name

    def __deepcopy__(self, memo):
        return self


@dataclass(eq=False)
class CompiledProgram:
    program: CellProgram
    env: Env
    masters: dict[tuple[str, ...], Master]
    commands: dict[str, CommandMaster]
    root: Master
    top: Master

    def __deepcopy__(self, memo):
        return self


class _Compiler:
    def __init__(self, program: CellProgram, env: Env):
        self.program = program
        self.r = Resolver(program)
        self.gen = Gen(program, env)
        self.env = env
        self.masters: dict[tuple[str, ...], Master] = {}
        self.commands: dict[str, CommandMaster] = {}

    def command(self, name: str) -> CommandMaster:
        cm = self.commands.get(name)
        if cm is None:
            cm = self.commands[name] = CommandMaster(name)
        return cm

    # ---- pass 1: slots
    def layout(self) -> None:
        for path, d in [((ROOT,), self.program.root), *(((*p, d.name), d) for p, d in self.program.walk())]:
            m = Master(path, d)
            m.key = float(zlib.crc32("::".join(path).encode()))
            for p in d.params:
                m.param_slots.append((p.name, self._slot(m, p.name, p.type)))
            for item in d.body:
                if isinstance(item, Decl):
                    self._slot(m, item.name, item.type)
            if isinstance(d, ModuleDef):
                for rule in d.rules:
                    for c in rule.calcs:
                        if c.order == 2 and f"rate {c.target}" not in m.slots:
                            slots = self._slot(m, f"rate {c.target}", "real" if m.types[c.target] == "real"
                                               else "vector")
                            for a, b in zip(self._slots_of(m, c.target), slots, strict=True):
                                m.order2[a] = b
            if "position" in m.types and m.types["position"] == "vector":
                m.position = tuple(m.slots[f"position.{c}"] for c in COMPONENTS)  # type: ignore[assignment]
            m.outer = tuple(path[:k] for k in range(1, len(path))) if isinstance(d, ModuleDef) else \
                tuple(path[:k] for k in range(1, len(path) + 1))
            m.blank = [0.0] * m.nslots
            for name, typ in m.types.items():
                if typ == "string":
                    m.blank[m.slots[name]] = ""
            m.flat_params = tuple((i, m.types[name] == "integer") for name, slots in m.param_slots for i in slots)
            self.masters[path] = m

    def _slot(self, m: Master, name: str, typ: str) -> list[int]:
        m.types[name] = typ
        if typ == "vector":
            out = []
            for c in COMPONENTS:
                m.slots[f"{name}.{c}"] = m.nslots
                out.append(m.nslots)
                m.nslots += 1
            return out
        m.slots[name] = m.nslots
        m.nslots += 1
        return [m.slots[name]]

    def _slots_of(self, m: Master, name: str) -> list[int]:
        if m.types.get(name) == "vector":
            return [m.slots[f"{name}.{c}"] for c in COMPONENTS]
        return [m.slots[name]]

    # ---- names
    def names_for(self, m: Master, *, own: bool = True) -> Names:
        names = Names()
        names.code.update(live_code(self.env.live_defaults))  # bound live names, read where the world is
        system_path = m.path[:-1] if isinstance(m.defn, ModuleDef) else m.path
        outer = scope_vars(self.r, system_path if own else system_path[:-1])
        for name, (typ, owner) in outer.items():
            if owner not in m.outer:
                continue
            k = m.outer.index(owner)
            om = self.masters[owner]
            slots = self._slots_of(om, name)
            names.add(name, typ, [f"E[{k}][{i}]" for i in slots])
        if own and isinstance(m.defn, ModuleDef):
            rated = {c.target for r in m.defn.rules for c in r.calcs if c.order}
            for name, typ in m.types.items():
                if name.startswith("rate "):
                    continue
                names.add(name, typ, [f"s[{i}]" for i in self._slots_of(m, name)], rate=name in rated)
        return names

    # ---- pass 2: code
    def build(self) -> None:
        for m in self.masters.values():
            d = m.defn
            if isinstance(d, SystemDef):
                self.build_system(m)
            else:
                self.build_module(m)

    def build_init(self, m: Master, names: Names) -> None:
        lines = []
        for item in m.defn.body:
            if isinstance(item, Decl):
                slots = self._slots_of(m, item.name)
                if item.init is None:
                    continue
                code = value_code(item.init, item.type, names)
                lines.extend(self._assign(slots, code, item.type))
            else:
                typ = m.types[item.targets[0]]
                code = value_code(item.expr, typ if typ in ("vector", "string") else "real", names)
                tmp = [f"_v{i}" for i in range(len(code))]
                lines.extend(f"{v} = {c}" for v, c in zip(tmp, code, strict=True))
                for target in item.targets:
                    lines.extend(self._assign(self._slots_of(m, target), tmp, m.types[target]))
        m.init = self.gen.fn(lines or ["pass"], "init")

    def _assign(self, slots: list[int], code: list[str], typ: str) -> list[str]:
        if typ == "integer":
            return [f"s[{slots[0]}] = _int({code[0]})"]
        return [f"s[{i}] = {c}" for i, c in zip(slots, code, strict=True)]

    def build_system(self, m: Master) -> None:
        d: SystemDef = m.defn
        names = self.names_for(m)
        own_path = m.path
        # a system's own birth code writes its own slots: s is its state
        init_names = self.names_for(m, own=False)
        for name, typ in m.types.items():
            init_names.add(name, typ, [f"s[{i}]" for i in self._slots_of(m, name)])
        self.build_init(m, init_names)
        m.axiom = tuple(self.succ(c, own_path, names, None, False) for c in d.axiom)
        spec = d.pool
        if spec is not None:
            m.pool = spec
            m.pool_fns = tuple(self.gen.expr_fn(py(lower(a, names.types), names), "pool") for a in spec.args)
            if spec.limit is not None:
                m.limit_fn = self.gen.expr_fn(py(lower(spec.limit, names.types), names), "limit")
        m.geom = self.geom(d.geom, names)
        self._classify_geom(m)

    def build_module(self, m: Master) -> None:
        d: ModuleDef = m.defn
        names = self.names_for(m)
        self.build_init(m, names)
        system_path = m.path[:-1]
        pool = self.r.defs[system_path].pool
        rules = []
        for i, rule in enumerate(d.rules):
            rules.append(self.rule(m, i, rule, names, pool))
        m.rules = tuple(rules)
        m.has_context = any(r.context is not None for r in rules)
        m.has_rates = any(r.rates for r in rules)
        m.needs_ticks = any(r.assigns or r.keeps_me or r.impure or r.kind == "tick" for r in rules
                            if r.kind != "false")
        m.geom = self.geom(d.geom, names)
        self._classify_geom(m)
        live = set(self.env.live_defaults)
        exprs = [*(a for g in d.geom for a in g.args or ()), *(r.predicate for r in d.rules),
                 *(c.expr for r in d.rules for c in r.calcs)]
        m.reads_live = bool(live) and any(isinstance(x, Var) and x.name in live for x in walk(*exprs))

    def _classify_geom(self, m: Master) -> None:
        for g in m.defn.geom:
            if g.name in music.BY_NAME and g.name not in "[]()" or note_of(g.name) is not None:
                m.music_geom = True
            if g.name in ("N", ".") or is_played_note(g.name):
                m.sounding = True
            elif g.name in turtle.COMMANDS and g.name not in music.BY_NAME:
                m.turtle_geom = True
            for a in g.args or ():
                used, _i, _e = deps(a)
                if used & {"age", "time"} or any(u in m.types and self._is_rated(m, u) for u in used):
                    m.continuous_geom = True

    def _is_rated(self, m: Master, name: str) -> bool:
        if not isinstance(m.defn, ModuleDef):
            return False
        base = name.split(".")[0]
        return any(c.target == base and c.order for r in m.defn.rules for c in r.calcs)

    def context(self, rule: Rule, system_path, names: Names) -> tuple[tuple, int]:
        entries = []
        for k, (dx, dy, p) in enumerate(rule.context.offsets()):
            target = self.r.lookup(p.name, system_path)
            master = self.command(p.name) if target.defn is None else self.masters[target.path]
            entries.append((dx, dy, master))
            if p.params:
                if target.defn is None:
                    for j, name in enumerate(p.params):
                        names.add(name, "real", [f"C[{k}][{j}]"])
                else:
                    for name, (_pname, slots) in zip(p.params, master.param_slots, strict=False):
                        typ = master.types[_pname]
                        rated = self._is_rated(master, _pname)
                        names.add(name, typ, [f"C[{k}][{i}]" for i in slots], rate=rated)
        return tuple(entries), rule.context.dims

    def rule(self, m: Master, index: int, rule: Rule, names: Names, pool) -> CompiledRule:
        names = names.copy()
        system_path = m.path[:-1]
        ctx, dims = (None, 1)
        if rule.context is not None:
            ctx, dims = self.context(rule, system_path, names)
        pred_l = lower(rule.predicate, names.types)
        used, impure, eq = deps(pred_l, frozenset(names.continuous | names.rate_vars))
        impure = impure or bool(used & set(self.env.live_defaults))  # a live input changes between updates
        continuous = bool(used & names.continuous) or bool(used & names.rate_vars)
        ode = bool(used & names.rate_vars)
        pred_code = py(pred_l, names)
        if not used - set(TRUTH) and not impure and not any(isinstance(x, Call) for x in walk(pred_l)):
            value = evaluate(pred_l, dict(TRUTH))
            kind = "true" if value else "false"
        elif continuous and eq:
            kind = "tick"
        elif ode:
            kind = "ode"
        elif continuous:
            kind = "clock"
        else:
            kind = "discrete"
        comps = []
        if kind in ("clock", "ode"):
            clock = {"age", "time"}
            for c in comparisons(pred_l):
                g = Binary(c.line, c.column, "-", c.left, c.right)
                aff = kind == "clock" and affine(g, clock) is not None
                comps.append(Comparison(self.gen.expr_fn(py(g, names), "cmp"), aff))
        pred = self.gen.expr_fn(pred_code, "pred")
        assigns, rates = [], []
        rate_names = names.copy()
        for name, typ in m.types.items():
            if typ == "real" and not name.startswith("rate ") and name in m.slots:
                rate_names.code[f"rate {name}"] = f"D[{m.slots[name]}]"
        calc_impure = False
        for c in rule.calcs:
            typ = m.types[c.target]
            slots = self._slots_of(m, c.target)
            code = value_code(c.expr, typ if typ in ("vector", "string") else "real",
                               rate_names if c.order else names)
            used_c, imp, _e = deps(c.expr)
            calc_impure = calc_impure or imp or bool(used_c & set(self.env.live_defaults))
            uses_d = "D[" in "".join(code)
            if typ == "vector":
                fn = self.gen.expr_fn("(" + ", ".join(code) + ")", "calc")
            elif typ == "integer":
                fn = self.gen.expr_fn(f"_int({code[0]})", "calc")
            else:
                fn = self.gen.expr_fn(code[0], "calc")
            if c.order == 0:
                assigns.append((tuple(slots), fn, typ == "vector"))
            else:
                rates.append((tuple(slots), c.order, fn, uses_d, typ == "vector"))
        successor = None
        keeps_me = False
        grid = pool is not None and pool.kind == "grid"
        if rule.successor is not None:
            successor = self.successor(rule.successor, system_path, names, m, grid)
            keeps_me = any(s.kind == "me" for s in successor)
        return CompiledRule(index, rule.line, rule.column, ctx, dims, pred, kind, tuple(comps), tuple(assigns),
                            tuple(rates), successor, keeps_me, grid, impure or calc_impure)

    def successor(self, cells: tuple[CellRef, ...], scope, names, me: Master, grid: bool) -> tuple[Succ, ...]:
        items = [self.succ(c, scope, names, me, True) for c in cells]
        if not grid:
            return tuple(items)
        return _grid_placement(cells, items)

    def succ(self, c: CellRef, scope, names: Names, me: Master | None, in_rule: bool) -> Succ:
        if c.name in ("[", "]", "(", ")"):
            return Succ("cmd", self.command(c.name), None, line=c.line, column=c.column)
        if c.name == "me":
            if c.args is None:
                return Succ("me", me, None, line=c.line, column=c.column)
            master = me
        else:
            target = self.r.lookup(c.name, scope)
            if target.defn is None:
                fn = self.args_fn([(a, "real") for a in c.args or ()], names) if c.args is not None else None
                return Succ("cmd", self.command(c.name), fn, line=c.line, column=c.column)
            master = self.masters[target.path]
        typed = [(a, master.types[pname]) for a, (pname, _s) in zip(c.args or (), master.param_slots, strict=False)]
        fn = self.args_fn(typed, names)
        return Succ("new", master, fn, line=c.line, column=c.column)

    def args_fn(self, typed: list[tuple[Expr, str]], names: Names):
        parts = []
        for a, typ in typed:
            code = value_code(a, typ, names)
            parts.append("(" + ", ".join(code) + ",)" if typ == "vector" else f"({code[0]},)")
        if not parts:
            return None
        return self.gen.expr_fn(" + ".join(parts), "args")

    def geom(self, geom: tuple[GeomCmd, ...], names: Names) -> tuple:
        out = []
        for g in geom:
            fn = None
            if g.args is not None:
                parts = []
                for a in g.args:
                    if (isinstance(a, Var) and names.types.get(a.name) == "vector") or \
                            (isinstance(a, Call) and a.name == "vec"):
                        parts.extend(py(x, names) for x in lower_vector(a, names.types))
                    else:
                        parts.append(py(lower(a, names.types), names))
                fn = self.gen.expr_fn("(" + "".join(p + ", " for p in parts) + ")", "geom")
            out.append((g.name, fn, g.line, g.column))
        return tuple(out)


def _grid_placement(cells: tuple[CellRef, ...], items: list[Succ]) -> tuple[Succ, ...]:
    """On a grid, a successor around ``me`` places cells at offsets: '(A)(B me C)(D)' or 'B me C'."""
    real = [(c, s) for c, s in zip(cells, items, strict=True) if c.name not in ("[", "]", "(", ")")]
    if not any(s.kind == "me" for _c, s in real):
        return tuple(s for _c, s in real)
    rows: list[list[Succ]] = []
    depth = 0
    if cells and cells[0].name == "(":
        for c, s in zip(cells, items, strict=True):
            if c.name == "(":
                depth += 1
                if depth == 1:
                    rows.append([])
                continue
            if c.name == ")":
                depth -= 1
                continue
            if rows and c.name not in ("[", "]"):
                rows[-1].append(s)
    else:
        rows = [[s for _c, s in real]]
    m = next(i for i, row in enumerate(rows) if any(s.kind == "me" for s in row))
    out = []
    for r, row in enumerate(rows):
        dy = r - m
        if r == m:
            k = next(i for i, s in enumerate(row) if s.kind == "me")
            offsets = [i - k for i in range(len(row))]
        else:
            half = (len(row) - 1) // 2
            offsets = [i - half for i in range(len(row))]
        for s, dx in zip(row, offsets, strict=True):
            s.dx, s.dy = dx, dy
            out.append(s)
    return tuple(out)


def compile_program(program: CellProgram, env: Env) -> CompiledProgram:
    """Compile every definition of ``program``; ``env`` supplies the seeded generator and the folder."""
    c = _Compiler(program, env)
    c.layout()
    c.build()
    top = c.masters[(ROOT, program.top_name)]
    return CompiledProgram(program, env, c.masters, c.commands, c.masters[(ROOT,)], top)

