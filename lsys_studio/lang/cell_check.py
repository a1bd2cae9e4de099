"""Names, scopes and types of a ``.cell`` program (thesis 9.2.2.1), shared by the checker and the engine.

Cell names resolve from the current scope outwards (a module's own system first, then its
parents, then the player's and turtle's commands); ``a::b`` starts at the system ``a`` found that
way. State variables are visible in nested definitions (read-only outside their own cell).
:func:`lower` turns the vector and string forms into plain expressions of the expression core.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

from lsys_studio.errors import Diagnostic
from lsys_studio.geometry import turtle_commands as turtle
from lsys_studio.lang.cell_model import (
    DEFAULT_MAX_CELLS,
    DEFAULT_POOL_LIMIT,
    ROOT,
    CellProgram,
    CellRef,
    Context,
    Decl,
    Forward,
    GeomCmd,
    Init,
    ModuleDef,
    Param,
    PoolSpec,
    Rule,
    SystemDef,
)
from lsys_studio.lang.expr import (
    Binary,
    Call,
    Expr,
    Num,
    Str,
    Var,
    check_expr,
    fold_constant,
    is_constant,
    map_children,
    subexpressions,
    suggest,
)
from lsys_studio.lang.functions import CONSTANTS
from lsys_studio.lang.source import Source
from lsys_studio.music import commands as music
from lsys_studio.music.theory import flat_spelling, parse_note_name

__all__ = ["BUILTINS", "TRUTH", "COMPONENTS", "STRING_OPS", "Resolver", "Target", "lower", "lower_vector", "command_arity",
           "is_command", "check_program", "scope_vars"]

#: Read-only variables every cell sees.
BUILTINS = ("age", "time", "timestep")
TRUTH = {"TRUE": 1.0, "FALSE": 0.0}
COMPONENTS = ("x", "y", "z")
#: The calls :func:`lower` makes of string comparisons (the engine implements them).
STRING_OPS = ("__streq", "__strne")


def command_arity(name: str) -> int | None | bool:
    """Most arguments an interpretation command takes (None: any number); False if it is no command."""
    found = False
    most: int | None = 0
    cmd = music.BY_NAME.get(name)
    if cmd is not None:
        found, most = True, cmd.max_args
    t = turtle.COMMANDS.get(name)
    if t is not None:
        found = True
        most = None if most is None else max(most, t.arity)
    if not found and name not in ("[", "]", "(", ")"):
        try:
            parse_note_name(name)
        except ValueError:
            return False
        return 1
    return most if found else 0


def is_command(name: str) -> bool:
    return command_arity(name) is not False


@dataclass(frozen=True, slots=True)
class Target:
    """What a cell reference names: a definition (with its scope path) or an interpretation command."""

    path: tuple[str, ...]
    defn: ModuleDef | SystemDef | None  # None: a command

    @property
    def qualified(self) -> str:
        return "::".join(self.path)

    @property
    def display(self) -> str:
        """Name as a trace prints it: scope path without 'root'."""
        return "::".join(self.path[1:]) if self.path[0] == ROOT else "::".join(self.path)


@dataclass
class Resolver:
    """Definitions by scope path, and name lookup from a scope outwards."""

    program: CellProgram
    defs: dict[tuple[str, ...], ModuleDef | SystemDef] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.defs[(ROOT,)] = self.program.root
        for path, d in self.program.walk():
            self.defs[(*path, d.name)] = d

    def system_path(self, path: tuple[str, ...]) -> tuple[str, ...]:
        """The nearest system at or above ``path`` (a module's own system)."""
        while not isinstance(self.defs.get(path), SystemDef):
            path = path[:-1]
        return path

    def lookup(self, name: str, scope: tuple[str, ...]) -> Target | None:
        """Resolve ``name`` (maybe ``a::b``) from the system at path ``scope`` outwards."""
        parts = name.split("::")
        if parts[0] == ROOT:
            path: tuple[str, ...] | None = (ROOT,)
        else:
            path = None
            s = scope
            while s:
                cand = (*s, parts[0])
                if cand in self.defs:
                    path = cand
                    break
                s = s[:-1]
            if path is None:
                if len(parts) == 1 and is_command(name):
                    return Target((name,), None)
                return None
        for p in parts[1:]:
            if not isinstance(self.defs.get(path), SystemDef):
                return None
            path = (*path, p)
            if path not in self.defs:
                return None
        if len(parts) > 1 and path == (ROOT,):
            return None
        return Target(path, self.defs[path])

    def visible_cells(self, scope: tuple[str, ...]) -> list[str]:
        names = []
        s = scope
        while s:
            d = self.defs.get(s)
            if isinstance(d, SystemDef):
                names.extend(x.name for x in d.definitions)
            s = s[:-1]
        return names


def _var_items(d: SystemDef | ModuleDef) -> list[tuple[str, str]]:
    out = [(p.name, p.type) for p in d.params]
    for item in d.body:
        if isinstance(item, Decl):
            out.append((item.name, item.type))
    return out


def scope_vars(resolver: Resolver, system_path: tuple[str, ...]) -> dict[str, tuple[str, tuple[str, ...]]]:
    """Variables of the systems from the root down to ``system_path``: name -> (type, owner path)."""
    out: dict[str, tuple[str, tuple[str, ...]]] = {}
    for k in range(1, len(system_path) + 1):
        p = system_path[:k]
        for name, typ in _var_items(resolver.defs[p]):
            out[name] = (typ, p)
    return out


# ---------------------------------------------------------------- vectors and strings

def lower(expr: Expr, types: dict[str, str], src: Source | None = None) -> Expr:
    """``expr`` as a scalar expression: ``x(v)`` of a vector v becomes the variable 'v.x'; a vector or
    string used as a number is an error (a string compared with == or != is allowed)."""

    def err(msg, e, length=1):
        if src is None:
            raise ValueError(msg)
        raise src.error(msg, e.line, e.column, length)

    def walk(e: Expr) -> Expr:
        if isinstance(e, Var):
            t = types.get(e.name)
            if t == "vector":
                err(f"'{e.name}' is a vector; use x({e.name}), y({e.name}) or z({e.name}) for a number", e,
                    len(e.name))
            if t == "string":
                err(f"'{e.name}' is a string; it can be passed on, or compared with == or !=", e, len(e.name))
            return e
        if isinstance(e, Call):
            if e.name in COMPONENTS and len(e.args) == 1 and isinstance(e.args[0], Var) \
                    and types.get(e.args[0].name) == "vector":
                return Var(e.line, e.column, f"{e.args[0].name}.{e.name}")
            if e.name == "vec":
                err("vec(x, y, z) makes a vector; it cannot be used as a number", e, 3)
            return map_children(e, walk)
        if isinstance(e, Binary):
            if e.op in ("==", "!=") and (_stringy(e.left, types) or _stringy(e.right, types)):
                for side in (e.left, e.right):
                    if not _stringy(side, types):
                        err("a string can only be compared with another string", side)
                return Call(e.line, e.column, "__streq" if e.op == "==" else "__strne", (e.left, e.right))
        if isinstance(e, Str):
            err("a string is only allowed as the value of a string variable, as an argument, or compared "
                "with == or !=", e)
        return map_children(e, walk)

    return walk(expr)


def _strings_checked(expr: Expr, names, src: Source) -> Expr:
    """``expr`` with its string comparisons checked and replaced by 0 (for the scalar checker)."""
    if isinstance(expr, Call) and expr.name in STRING_OPS:
        for a in expr.args:
            if isinstance(a, Var) and a.name not in names:
                raise src.error(f"unknown name '{a.name}'", a.line, a.column, len(a.name))
        return Num(expr.line, expr.column, 0.0)
    return map_children(expr, lambda a: _strings_checked(a, names, src))


def _stringy(e: Expr, types: dict[str, str]) -> bool:
    return isinstance(e, Str) or (isinstance(e, Var) and types.get(e.name) == "string")


def lower_vector(expr: Expr, types: dict[str, str], src: Source | None = None) -> tuple[Expr, Expr, Expr]:
    """The three component expressions of a vector value: ``vec(a, b, c)`` or a vector variable."""
    if isinstance(expr, Var) and types.get(expr.name) == "vector":
        return tuple(Var(expr.line, expr.column, f"{expr.name}.{c}") for c in COMPONENTS)  # type: ignore
    if isinstance(expr, Call) and expr.name == "vec" and len(expr.args) == 3:
        return tuple(lower(a, types, src) for a in expr.args)  # type: ignore[return-value]
    if src is None:
        raise ValueError("not a vector")
    raise src.error("a vector value is vec(x, y, z) or a vector variable", expr.line, expr.column)


def _check_string_value(expr: Expr, types: dict[str, str], src: Source) -> None:
    if not _stringy(expr, types):
        raise src.error('a string value is a text in double quotes or a string variable', expr.line, expr.column)


# ---------------------------------------------------------------- the checker

_BLANK = {"integer": "0", "real": "0", "vector": "vec(0, 0, 0)", "string": '""'}  # a missing argument's value


def _parameters(params: tuple[Param, ...]) -> str:
    """``2 parameters (start, end)``, ``1 parameter (n)``, ``no parameters``."""
    if not params:
        return "no parameters"
    return f"{len(params)} parameter{'s' if len(params) > 1 else ''} ({', '.join(p.name for p in params)})"


class _Checker:
    def __init__(self, program: CellProgram, src: Source):
        self.builtins = [*BUILTINS, *program.live_defaults]  # age, time, timestep and the live names
        self.program = program
        self.src = src
        self.r = Resolver(program)
        self.warnings: list[Diagnostic] = []
        self.contains: dict[tuple[str, ...], list[tuple[tuple[str, ...], CellRef]]] = {}  # axioms' systems

    def error(self, msg: str, node, length: int = 1):
        return self.src.error(msg, node.line, node.column, length)

    def _pool_limit(self, path: tuple[str, ...]) -> float | None:
        """The pool-size limit of the system at ``path`` when it is known before running: its own constant
        limit, else its nearest enclosing system's, else the default; None when it is computed."""
        for k in range(len(path), 0, -1):
            d = self.r.defs.get(path[:k])
            spec = getattr(d, "pool", None)
            if spec is not None and spec.limit is not None:
                if not is_constant(spec.limit):
                    return None
                return fold_constant(spec.limit, self.src, "a pool limit")
        return DEFAULT_POOL_LIMIT

    def check_pool_size(self, pool: PoolSpec, path: tuple[str, ...]) -> None:
        """What running would refuse about a pool whose sizes are constants, refused here as well: a negative
        limit, and a grid with more sites than its limit or the world may hold (its axiom fills every site)."""
        limit = self._pool_limit(path)
        if pool.limit is not None and limit is not None and limit < 0:
            raise self.error(f"the pool limit of {self._where(path)} must be 0 cells or more, not {limit:g}",
                             pool, 4)
        if pool.kind != "grid" or limit is None or not all(is_constant(a) for a in pool.args):
            return
        w, h = (int(fold_constant(a, self.src, "a grid size")) for a in pool.args)
        if w >= 1 and h >= 1 and w * h > min(limit, DEFAULT_MAX_CELLS):
            which = (f"its limit of {limit:g} cells" if limit <= DEFAULT_MAX_CELLS
                     else f"the world's {DEFAULT_MAX_CELLS} cells")
            raise self.error(f"the grid pool of {self._where(path)} would have {w} x {h} = {w * h:,} sites, more "
                             f"than {which} (set 'pool limit(N);' to change the limit)", pool, 4)

    # ---- values
    def value(self, expr: Expr, typ: str, types: dict[str, str], names: Iterable[str], context: str) -> None:
        names = dict.fromkeys([*names, *TRUTH])
        if typ == "vector":
            for comp in lower_vector(expr, types, self.src):
                check_expr(comp, self.src, names, context)
        elif typ == "string":
            _check_string_value(expr, types, self.src)
            if isinstance(expr, Var) and expr.name not in names:
                check_expr(expr, self.src, names, context)
        else:
            check_expr(_strings_checked(lower(expr, types, self.src), names, self.src), self.src, names, context)

    def names_of(self, types: dict[str, str]) -> list[str]:
        out = []
        for name, t in types.items():
            if t == "vector":
                out.extend(f"{name}.{c}" for c in COMPONENTS)
            out.append(name)
        return out

    # ---- definitions
    def check_scope(self, system: SystemDef, path: tuple[str, ...]) -> None:
        seen: dict[str, object] = {}
        for d in system.definitions:
            if d.name in seen:
                raise self.error(f"a second definition of '{d.name}' in {self._where(path)} (the first is on "
                                 f"line {seen[d.name].line})", d, len(d.name))
            if d.name == ROOT or d.name == "me":
                raise self.error(f"'{d.name}' is a reserved name", d, len(d.name))
            seen[d.name] = d
        for f in (i for i in system.items if isinstance(i, Forward)):
            d = system.find(f.name)
            if d is None or d.kind != f.kind:
                raise self.error(f"{f.kind} '{f.name}' is declared here but never defined in {self._where(path)}",
                                 f, len(f.name))
            if f.params is not None and len(f.params) != len(d.params):
                raise self.error(f"{f.kind} '{f.name}' is declared with {len(f.params)} parameter(s) here but "
                                 f"defined with {len(d.params)} on line {d.line}", f, len(f.name))
        outer = scope_vars(self.r, path[:-1]) if len(path) > 1 else {}
        types = {k: v[0] for k, v in outer.items()}
        self.check_state(system, types, path)
        types.update(dict(_var_items(system)))
        names = self.names_of(types) + self.builtins
        pool = system.pool
        if pool is not None:
            for a in pool.args:
                self.value(a, "real", types, names, f" in the pool of {self._where(path)}")
            if pool.limit is not None:
                self.value(pool.limit, "real", types, names, " in a pool limit")
            self.check_pool_size(pool, path)
        self.check_geom(system.geom, types, names)
        if path != (ROOT,):
            self.check_cells(system.axiom, path, types, names, None, "axiom")
            for c in system.axiom:
                target = self.r.lookup(c.name, path) if c.name not in ("[", "]", "(", ")") else None
                if target is not None and isinstance(target.defn, SystemDef):
                    self.contains.setdefault(path, []).append((target.path, c))
        for d in system.definitions:
            if isinstance(d, SystemDef):
                self.check_scope(d, (*path, d.name))
            else:
                self.check_module(d, (*path, d.name))

    def check_axiom_cycles(self) -> None:
        """Axioms that hold each other's systems would be born inside each other without end."""
        state: dict[tuple[str, ...], int] = {}

        def visit(path, trail):
            state[path] = 1
            for target, ref in self.contains.get(path, ()):
                if state.get(target) == 1:
                    loop = [*trail[trail.index(target):], target] if target in trail else [path, target]
                    names = " -> ".join("::".join(p[1:]) for p in loop)
                    raise self.error(f"the axioms of these systems hold each other, so each birth would start "
                                     f"another without end: {names}", ref, len(ref.name))
                if state.get(target) is None:
                    visit(target, [*trail, target])
            state[path] = 2

        for path in list(self.contains):
            if state.get(path) is None:
                visit(path, [path])

    def _where(self, path: tuple[str, ...]) -> str:
        return "the top level" if path == (ROOT,) else f"system '{'::'.join(path[1:])}'"

    def check_state(self, d: SystemDef | ModuleDef, types: dict[str, str], path) -> None:
        """Parameters and body: unique names, known types, initialisers that use earlier names only."""
        local: dict[str, str] = {}
        for p in d.params:
            self._new_var(p, local)
            local[p.name] = p.type
        visible = dict(types)
        visible.update(local)
        for item in d.body:
            if isinstance(item, Decl):
                if item.init is not None:
                    self.value(item.init, item.type, visible, self.names_of(visible) + self.builtins,
                               f" when '{item.name}' is born")
                self._new_var(item, local)
                local[item.name] = item.type
                visible[item.name] = item.type
            else:
                kinds = set()
                for t in item.targets:
                    if t not in local:
                        where = "its own" if t not in visible else "its own (it belongs to an enclosing system)"
                        raise self.error(f"'{t}' is not {where} state variable; declare it first, e.g. "
                                         f"'real {t};'", item, len(t))
                    kinds.add(local[t] if local[t] in ("vector", "string") else "number")
                if len(kinds) > 1:
                    raise self.error("the variables of one initialisation must all be numbers, all vectors or "
                                     "all strings", item)
                typ = next(iter(kinds))
                self.value(item.expr, "real" if typ == "number" else typ, visible,
                           self.names_of(visible) + self.builtins, " at birth")

    def _new_var(self, node: Param | Decl, local: dict[str, str]) -> None:
        if node.name in self.builtins or node.name in TRUTH or node.name in CONSTANTS:
            raise self.error(f"'{node.name}' is a built-in name and cannot be declared", node, len(node.name))
        if node.name in local:
            raise self.error(f"'{node.name}' is declared twice", node, len(node.name))

    def check_module(self, m: ModuleDef, path: tuple[str, ...]) -> None:
        system_path = path[:-1]
        outer = {k: v[0] for k, v in scope_vars(self.r, system_path).items()}
        self.check_state(m, outer, path)
        own = dict(_var_items(m))
        types = {**outer, **own}
        pool = self.r.defs[system_path].pool
        orders: dict[str, int] = {}
        for rule in m.rules:
            for c in rule.calcs:
                if c.order and orders.setdefault(c.target, c.order) != c.order:
                    raise self.error(f"'{c.target}' has both 'rate {c.target}' and 'rate rate {c.target}' rules; "
                                     f"use one order of derivative", c, len(c.target))
        for rule in m.rules:
            self.check_rule(rule, m, path, types, own, pool, orders)
        self.check_geom(m.geom, types, self.names_of(types) + self.builtins)

    def check_rule(self, rule: Rule, m: ModuleDef, path, types, own, pool, orders) -> None:
        bound: dict[str, str] = {}
        system_path = path[:-1]
        if rule.context is not None:
            self.check_context(rule.context, system_path, pool, bound, own)
        rtypes = {**types, **bound}
        names = self.names_of(rtypes) + self.builtins
        if _mentions_rate(rule.predicate):
            raise self.error("'rate y' (the rate of change of y) can only be used on the right of a rate "
                             "equation", _rate_node(rule.predicate), 4)
        self.value(rule.predicate, "real", rtypes, names, " in this rule")
        for c in rule.calcs:
            if not c.order and _mentions_rate(c.expr):
                raise self.error("'rate y' (the rate of change of y) can only be used on the right of a rate "
                                 "equation", _rate_node(c.expr), 4)
            if c.target not in own:
                if c.target in bound:
                    msg = f"'{c.target}' belongs to a neighbouring cell and is read-only here"
                elif c.target in types:
                    msg = f"'{c.target}' belongs to an enclosing system and is read-only here"
                elif c.target in BUILTINS:
                    msg = f"'{c.target}' is a built-in read-only variable"
                else:
                    msg = f"'{c.target}' is not a state variable of '{m.name}'; declare it, e.g. 'real {c.target};'"
                raise self.error(msg, c, len(c.target) + 5 * c.order)
            typ = own[c.target]
            if c.order and typ not in ("real", "vector"):
                raise self.error(f"'rate' needs a real (or vector) variable; '{c.target}' is {typ}", c,
                                 5 * c.order + len(c.target))
            extra = [f"rate {v}" for v, t in own.items() if t == "real" and v in orders] if c.order else []
            self.value(c.expr, typ, rtypes, names + extra, " in this rule")
        if rule.successor is not None:
            self.check_cells(rule.successor, system_path, rtypes, names, m, "action")
            if pool is not None and pool.kind == "grid":
                self._check_grid_successor(rule.successor)

    def _check_grid_successor(self, cells: tuple[CellRef, ...]) -> None:
        real = [c for c in cells if c.name not in ("[", "]", "(", ")")]
        if len(real) > 1 and not any(c.name == "me" and c.args is None for c in real):
            raise self.error("on a grid a cell is replaced by one cell (or by nothing); to create neighbours "
                             "write them around 'me', e.g. '-> A me B' or '-> (A)(B me C)(D)'", real[1],
                             len(real[1].name))

    def check_context(self, ctx: Context, system_path, pool, bound: dict[str, str], own) -> None:
        kind = pool.kind if pool is not None else "list"
        if ctx.dims == 2 and kind != "grid":
            first = ctx.patterns()[0] if ctx.patterns() else ctx.rows[0][0]
            where = self._where(system_path)
            raise self.error(f"a two-dimensional context needs a grid pool ('pool grid(w, h);' in {where})",
                             first, len(first.name))
        if pool is not None and pool.kind == "grid" and pool.neighbourhood:
            limit = 1
            for dx, dy, p in ctx.offsets():
                far = abs(dx) + abs(dy) > limit if pool.neighbourhood == "vonneumann" else max(abs(dx), abs(dy)) > 1
                if far:
                    raise self.error(f"'{p.name}' at offset ({dx}, {dy}) is outside the {pool.neighbourhood} "
                                     f"neighbourhood of this grid", p, len(p.name))
        for p in ctx.patterns():
            target = self.r.lookup(p.name, system_path)
            if target is None:
                raise self._unknown_cell(p, system_path)
            if target.defn is None:
                limit = command_arity(p.name)
                ptypes = ["real"] * (len(p.params or ()) if limit is None else limit)
            else:
                ptypes = [q.type for q in target.defn.params]
            if p.params is not None and len(p.params) > len(ptypes):
                raise self.error(f"'{p.name}' has {len(ptypes)} public parameter(s); this context names "
                                 f"{len(p.params)}", p, len(p.name))
            for name, typ in zip(p.params or (), ptypes, strict=False):
                if name in bound:
                    raise self.error(f"'{name}' is bound twice in this context", p, len(p.name))
                if name in own:
                    self.warnings.append(self.src.diag(
                        f"context variable '{name}' hides the cell's own '{name}' in this rule", p.line,
                        p.column, len(p.name), "warning"))
                bound[name] = typ

    def _unknown_cell(self, node, scope):
        options = self.r.visible_cells(scope)
        hint = suggest(node.name.split("::")[-1], options)
        if "::" in node.name:
            return self.error(f"no cell '{node.name}': scope names are resolved from here outwards{hint}",
                              node, len(node.name))
        return self.error(f"unknown cell '{node.name}'{hint}: define it with 'module {node.name}() {{ }}' "
                          f"(or it is not a player or turtle command)", node, len(node.name))

    def check_cells(self, cells: tuple[CellRef, ...], scope, types, names, me: ModuleDef | None, what) -> None:
        stack: list[CellRef] = []
        pairs = {"]": "[", ")": "("}
        for c in cells:
            if c.name in ("[", "("):
                stack.append(c)
                continue
            if c.name in ("]", ")"):
                if not stack or stack[-1].name != pairs[c.name]:
                    raise self.error(f"unbalanced '{c.name}'", c)
                stack.pop()
                continue
            if c.name == "me":
                if me is None:
                    raise self.error("'me' only makes sense in a rule's action", c, 2)
                params = me.params
            else:
                target = self.r.lookup(c.name, scope)
                if target is None:
                    raise self._unknown_cell(c, scope)
                if target.defn is None:
                    limit = command_arity(c.name)
                    params = tuple(Param("real", f"_{i}") for i in range(len(c.args or ()) if limit is None
                                                                          else limit))
                else:
                    params = target.defn.params
                    if isinstance(target.defn, SystemDef):
                        self._check_cycle(c, target, scope)
            args = c.args or ()
            if len(args) > len(params):
                raise self.error(f"'{c.name}' takes {_parameters(params)}, got {len(args)}"
                                 f"{' (fewer may be given: the missing ones start at 0)' if params else ''}", c,
                                 len(c.name))
            if c.name != "me" and target.defn is not None:
                self._warn_unset(c, target.defn, len(args))
            for a, p in zip(args, params, strict=False):
                self.value(a, p.type, types, names, f" in this {what}")
        if stack:
            raise self.error(f"unbalanced '{stack[-1].name}': it is never closed", stack[-1])

    def _warn_unset(self, call: CellRef, defn, given: int) -> None:
        """A call leaving out parameters that nothing sets at birth: they start at 0 (docs/cells.md)."""
        items = defn.body if isinstance(defn, ModuleDef) else defn.items
        set_at_birth = {t for i in items if isinstance(i, Init) for t in i.targets}
        unset = [p for p in defn.params[given:] if p.name not in set_at_birth]
        if unset:
            starts = ", ".join(f"'{p.name}' starts at {_BLANK[p.type]}" for p in unset)
            self.warnings.append(self.src.diag(
                f"'{call.name}' is given {given} of its {_parameters(defn.params)}: {starts}", call.line,
                call.column, len(call.name), "warning"))

    def _check_cycle(self, ref: CellRef, target: Target, scope: tuple[str, ...]) -> None:
        if scope[:len(target.path)] == target.path:
            which = f"system '{target.display}'" if target.display else f"the root system '{ref.name}'"
            raise self.error(f"{which} cannot contain an instance of itself or of a system "
                             f"that contains it (the cell hierarchy is a tree, thesis 9.2.1)", ref, len(ref.name))

    def check_geom(self, geom: tuple[GeomCmd, ...], types, names) -> None:
        depth = 0
        for g in geom:
            if g.name in ("[", "]", "(", ")"):
                depth += 1 if g.name in "[(" else -1
                continue
            limit = command_arity(g.name)
            if limit is False:
                known = list(music.BY_NAME) + list(turtle.COMMANDS)
                flat = flat_spelling(g.name)
                hint = (f" ('b' is not a flat: the flat is '&', write '{flat}')" if flat
                        else suggest(g.name, known))
                raise self.error(f"unknown command '{g.name}' in a geom list{hint}; geom lists hold player and "
                                 f"turtle commands", g, len(g.name))
            n = 0
            for a in g.args or ():
                if isinstance(a, Var) and types.get(a.name) == "vector" or isinstance(a, Call) and a.name == "vec":
                    for comp in lower_vector(a, types, self.src):
                        check_expr(comp, self.src, dict.fromkeys([*names, *TRUTH]), " in this geom list")
                    n += 3
                else:
                    self.value(a, "real", types, names, " in this geom list")
                    n += 1
            if limit is not None and n > limit:
                raise self.error(f"'{g.name}' takes at most {limit} argument(s), got {n}", g, len(g.name))


def _rate_node(expr: Expr) -> Expr:
    return next((e for e in subexpressions(expr) if isinstance(e, Var) and e.name.startswith("rate ")), expr)


def _mentions_rate(expr: Expr) -> bool:
    return any(isinstance(e, Var) and e.name.startswith("rate ") for e in subexpressions(expr))


def check_program(program: CellProgram, src: Source) -> list[Diagnostic]:
    """Check every definition; raise SourceError for the first problem, return the warnings."""
    c = _Checker(program, src)
    if program.top_name is None:
        lines = src.text.splitlines() or [""]
        raise src.error("the program has no system to run: define one with 'system name() { ... } axiom;'",
                        len(lines), len(lines[-1]) + 1, expanded=False)
    c.check_scope(program.root, (ROOT,))
    c.check_axiom_cycles()
    top = program.top_system()
    if top is not None and top.params:
        c.warnings.append(src.diag(f"the top-level system '{top.name}' runs with its parameters at 0; wrap it "
                                   f"in a system without parameters to choose them", top.line, top.column,
                                   len(top.name), "warning"))
    return c.warnings

