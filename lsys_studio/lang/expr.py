"""Expressions: our own AST (user text is never eval'd), name/arity checking, evaluation, compilation.

Trees from ``expr.lark`` become :class:`Expr` nodes. Conditions and successor parameters are
compiled to Python source generated *from the validated AST* (only whitelisted names: bound
variables, constants and the functions of :mod:`functions`), which is what makes derivation fast.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, replace

from lark import Token, Tree

from lsys_studio.lang.functions import CONSTANTS, FUNCTIONS, Env, FunctionError, power
from lsys_studio.lang.source import Source

__all__ = [
    "live_code",
    "Expr", "Num", "Str", "Var", "Unary", "Binary", "Call",
    "from_tree", "check_expr", "evaluate", "to_python", "runtime_namespace", "is_boolean",
    "fold_constant", "fold_constant_parts", "is_constant", "expr_text", "suggest",
    "children", "subexpressions", "map_children",
]


@dataclass(frozen=True, slots=True)
class Expr:
    line: int
    column: int


@dataclass(frozen=True, slots=True)
class Num(Expr):
    value: float


@dataclass(frozen=True, slots=True)
class Str(Expr):
    value: str


@dataclass(frozen=True, slots=True)
class Var(Expr):
    name: str


@dataclass(frozen=True, slots=True)
class Unary(Expr):
    op: str
    operand: Expr


@dataclass(frozen=True, slots=True)
class Binary(Expr):
    op: str
    left: Expr
    right: Expr


@dataclass(frozen=True, slots=True)
class Call(Expr):
    name: str
    args: tuple[Expr, ...]


# ---------------------------------------------------------------- the one walk over expression nodes

def children(e: Expr) -> tuple[Expr, ...]:
    """The direct sub-expressions of ``e`` (operand, left and right, call arguments); none for a leaf."""
    if isinstance(e, Binary):
        return (e.left, e.right)
    if isinstance(e, Unary):
        return (e.operand,)
    if isinstance(e, Call):
        return e.args
    return ()


def subexpressions(*exprs: Expr) -> Iterator[Expr]:
    """Every node of the expressions, each before its sub-expressions (iterative: no recursion limit).

    The order is fixed (the last expression first, a right operand before a left one), so what a seeded
    caller draws from the nodes stays the same from run to run."""
    stack = list(exprs)
    while stack:
        e = stack.pop()
        yield e
        stack.extend(children(e))


def map_children(e: Expr, fn: Callable[[Expr], Expr]) -> Expr:
    """``e`` with ``fn`` applied to each direct sub-expression (``e`` itself when none changed): the one
    rebuild step of every expression transformer."""
    kids = children(e)
    if not kids:
        return e
    new = tuple(fn(k) for k in kids)
    if all(a is b for a, b in zip(new, kids, strict=True)):
        return e
    if isinstance(e, Binary):
        return replace(e, left=new[0], right=new[1])
    if isinstance(e, Unary):
        return replace(e, operand=new[0])
    assert isinstance(e, Call)  # the only other node with children
    return replace(e, args=new)


_BOOL_OPS = {"||", "|", "&&", "&", "==", "!=", "<", ">", "<=", ">="}


def _rule(tree: Tree) -> str:
    name = tree.data if isinstance(tree.data, str) else tree.data.value
    return name.rsplit("__", 1)[-1]


MAX_EXPR_DEPTH = 256  # deepest expression tree accepted (`- - - 1`, `1 + 1 + ...` each add a level)
_EXPR_NODES = frozenset({"binop", "unop", "call", "atom"})


def check_expr_depth(tree: Tree, src: Source) -> None:
    """Refuse, at its place, an expression nested deeper than :data:`MAX_EXPR_DEPTH` (a chain of 990
    unary minuses or 993 terms) before anything recursive walks it; the walk itself is iterative."""
    stack: list[tuple[Tree, int]] = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if _rule(node) in _EXPR_NODES:
            depth += 1
            if depth > MAX_EXPR_DEPTH:
                line, col = getattr(node.meta, "line", 1), getattr(node.meta, "column", 1)
                raise src.error(f"expression nested too deeply (more than {MAX_EXPR_DEPTH} operators or "
                                f"calls inside one another; split it with 'set' names or macros)", line, col)
        stack.extend((ch, depth) for ch in node.children if isinstance(ch, Tree))


def from_tree(node: Tree | Token | Expr) -> Expr:
    """Convert a parse tree of ``expr.lark`` into an :class:`Expr` (iteration depth is bounded by the
    preprocessor's nesting limit); an Expr (the fast ``.lsys`` parser builds them directly) is itself."""
    if isinstance(node, Expr):
        return node
    if isinstance(node, Token):
        raise TypeError(f"unexpected token {node!r}")
    kind = _rule(node)
    ch = node.children
    line, col = node.meta.line, node.meta.column
    if kind == "number":
        return Num(line, col, float(str(ch[0])))
    if kind == "string":
        return Str(line, col, str(ch[0])[1:-1])
    if kind == "var":
        return Var(line, col, str(ch[0]))
    if kind == "binop":
        return Binary(line, col, str(ch[1]), from_tree(ch[0]), from_tree(ch[2]))
    if kind == "unop":
        return Unary(line, col, str(ch[0]), from_tree(ch[1]))
    if kind == "call":
        args_tree = ch[2]
        args = tuple(from_tree(a) for a in args_children(args_tree)) if args_tree is not None else ()
        return Call(line, col, str(ch[0]), args)
    if kind == "atom":  # parenthesised
        return from_tree(ch[1])
    raise TypeError(f"unknown expression node {kind}")


def args_children(args_tree: Tree | None) -> list[Tree]:
    """The expression subtrees of an ``args`` node (commas dropped)."""
    if args_tree is None:
        return []
    return [c for c in args_tree.children if not isinstance(c, Token)]


def suggest(name: str, options: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the option closest to a misspelt ``name``, or ``""``."""
    close = difflib.get_close_matches(name, list(options), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def check_expr(expr: Expr, src: Source, names: Mapping[str, object], context: str = "") -> None:
    """Raise SourceError for an unknown name, unknown function or wrong arity anywhere in ``expr``."""
    stack = [expr]
    while stack:
        e = stack.pop()
        if isinstance(e, Num) and not math.isfinite(e.value):  # compiled code could not even spell it
            raise src.error("this number is too large (more than 1.8e308)", e.line, e.column)
        if isinstance(e, Var):
            if e.name not in names and e.name not in CONSTANTS:
                known = ", ".join(sorted(names)) if names else "none"
                raise src.error(f"unknown name '{e.name}'{suggest(e.name, list(names) + list(CONSTANTS))}"
                                f" (names available{context}: {known})", e.line, e.column, len(e.name))
        elif isinstance(e, Call):
            fn = FUNCTIONS.get(e.name)
            if fn is None:
                raise src.error(f"unknown function '{e.name}'{suggest(e.name, FUNCTIONS)}", e.line, e.column,
                                len(e.name))
            n = len(e.args)
            if n < fn.min_args or (fn.max_args is not None and n > fn.max_args):
                raise src.error(f"function '{e.name}' takes {fn.arity_text()} argument(s), got {n}",
                                e.line, e.column, len(e.name))
            if e.name == "data" and not isinstance(e.args[0], Str):
                raise src.error("data() needs a file name in double quotes as its first argument",
                                e.args[0].line, e.args[0].column)
            for a in e.args:
                if isinstance(a, Str) and not (e.name == "data" and a is e.args[0]):
                    raise src.error("a string is only allowed as the file name of data()", a.line, a.column)
            stack.extend(e.args[1:] if e.name == "data" else e.args)
            continue
        if isinstance(e, Str):
            raise src.error("a string is only allowed as the file name of data()", e.line, e.column)
        stack.extend(children(e))


def is_boolean(expr: Expr) -> bool:
    """True when the expression's value is a truth value (relational or logical at the top)."""
    return (isinstance(expr, Binary) and expr.op in _BOOL_OPS) or (isinstance(expr, Unary) and expr.op == "!")


def is_constant(expr: Expr, known: Mapping[str, float] | None = None) -> bool:
    """No variables (beyond constants and ``known`` names) and no impure (random, data) calls: the value
    can be folded at load time."""
    for e in subexpressions(expr):
        if isinstance(e, Var) and e.name not in CONSTANTS and (known is None or e.name not in known):
            return False
        if isinstance(e, Call) and FUNCTIONS[e.name].uses_env:
            return False
    return True


def fold_constant_parts(expr: Expr, src: Source) -> None:
    """Evaluate every maximal constant sub-expression once, so ``9^9^9`` or ``1/0`` fail at load time."""
    stack = [expr]
    while stack:
        e = stack.pop()
        if isinstance(e, (Num, Str, Var)):
            continue
        if is_constant(e):
            fold_constant(e, src)
        else:
            stack.extend(children(e))


def _binary(op: str, a: float, b: float) -> float:
    if op == "+":
        return a + b
    if op == "-":
        return a - b
    if op == "*":
        return a * b
    if op == "/":
        return a / b
    if op == "%":
        return math.fmod(a, b)
    if op == "^":
        return power(a, b)
    if op == "<":
        return float(a < b)
    if op == ">":
        return float(a > b)
    if op == "<=":
        return float(a <= b)
    if op == ">=":
        return float(a >= b)
    if op == "==":
        return float(a == b)
    if op == "!=":
        return float(a != b)
    raise ValueError(op)


def evaluate(expr: Expr, bindings: Mapping[str, float], env: Env | None = None, module_key: tuple = ()) -> float:
    """Evaluate by walking the tree (used for constants and as the readable reference semantics)."""
    if isinstance(expr, Num):
        return expr.value
    if isinstance(expr, Var):
        if expr.name in bindings:
            return bindings[expr.name]
        if env is not None and expr.name in env.live_defaults:
            return env.live_value(expr.name, env.live_defaults[expr.name])
        return CONSTANTS[expr.name]
    if isinstance(expr, Str):
        return expr.value  # type: ignore[return-value]
    if isinstance(expr, Unary):
        v = evaluate(expr.operand, bindings, env, module_key)
        return -v if expr.op == "-" else (v if expr.op == "+" else float(v == 0))
    if isinstance(expr, Binary):
        if expr.op in ("&&", "&"):
            return float(evaluate(expr.left, bindings, env, module_key) != 0
                         and evaluate(expr.right, bindings, env, module_key) != 0)
        if expr.op in ("||", "|"):
            return float(evaluate(expr.left, bindings, env, module_key) != 0
                         or evaluate(expr.right, bindings, env, module_key) != 0)
        return _binary(expr.op, evaluate(expr.left, bindings, env, module_key),
                       evaluate(expr.right, bindings, env, module_key))
    if isinstance(expr, Call):
        fn = FUNCTIONS[expr.name]
        args = [evaluate(a, bindings, env, module_key) for a in expr.args]
        if fn.keyed_module:
            result: float = fn.impl(env or Env(), module_key, *args)
        elif fn.uses_env:
            result = fn.impl(env or Env(), *args)
        else:
            result = fn.impl(*args)
        return result
    raise TypeError(expr)


def fold_constant(expr: Expr, src: Source, what: str = "expression",
                  bindings: Mapping[str, float] | None = None) -> float:
    """Evaluate a constant expression at load time, turning arithmetic failures into SourceErrors."""
    try:
        value = evaluate(expr, bindings or {})
    except ZeroDivisionError:
        raise src.error(f"division by zero in {what}", expr.line, expr.column) from None
    except (FunctionError, OverflowError, ValueError) as exc:
        raise src.error(f"{exc} in {what}", expr.line, expr.column) from None
    if isinstance(value, float) and not math.isfinite(value):
        raise src.error(f"{what} is not a finite number", expr.line, expr.column)
    return value


_PY_BIN = {"+": "+", "-": "-", "*": "*", "/": "/", "<": "<", ">": ">", "<=": "<=", ">=": ">=",
           "==": "==", "!=": "!="}


_COMPARISONS = frozenset({"<", ">", "<=", ">=", "==", "!="})
_CHAINS = ({"+", "-"}, {"*", "/"}, {"&&", "&"}, {"||", "|"})


def _chain(expr: Binary) -> tuple[list[Expr], list[str]]:
    """The operands and operators of a left-associative run of one precedence group (``a + b - c``),
    so that generated code writes it flat: a 200-term sum must not become 200 nested parentheses,
    which Python's compiler refuses."""
    group = next((g for g in _CHAINS if expr.op in g), None)
    ops: list[str] = []
    operands: list[Expr] = []
    e: Expr = expr
    while group is not None and isinstance(e, Binary) and e.op in group:
        ops.append(e.op)
        operands.append(e.right)
        e = e.left
    operands.append(e)
    return operands[::-1], ops[::-1]


def to_python(expr: Expr, names: Mapping[str, str]) -> str:
    """Python source for ``expr``; ``names`` maps each bound variable to a safe local identifier.
    Chains of one operator and runs of unary operators are written flat (few parentheses)."""
    if isinstance(expr, Num):
        return repr(expr.value)
    if isinstance(expr, Var):
        if expr.name in names:
            return names[expr.name]
        return repr(CONSTANTS[expr.name])
    if isinstance(expr, Str):
        return repr(expr.value)
    if isinstance(expr, Unary):
        ops: list[str] = []
        e: Expr = expr
        while isinstance(e, Unary):
            ops.append(e.op)
            e = e.operand
        code = to_python(e, names)
        k = len(ops)
        while k:  # innermost first; '-'/'+' bind tighter than every operator we emit
            j = k
            while j and ops[j - 1] == "!":
                j -= 1
            if j < k:  # a run of k - j negations: odd is one 'not', even is a truth test
                code = f"(not {code})" if (k - j) % 2 else f"({code} != 0)"
                k = j
            else:
                code = f"{ops[k - 1]} {code}"
                k -= 1
        return f"({code})"
    if isinstance(expr, Binary):
        if expr.op == "^":
            return f"_pow({to_python(expr.left, names)}, {to_python(expr.right, names)})"
        if expr.op == "%":
            return f"_fmod({to_python(expr.left, names)}, {to_python(expr.right, names)})"
        if expr.op in _COMPARISONS:  # never flat: Python would chain a < b < c
            return f"({to_python(expr.left, names)} {_PY_BIN[expr.op]} {to_python(expr.right, names)})"
        operands, ops = _chain(expr)
        codes = [to_python(a, names) for a in operands]
        if ops[0] in ("&&", "&", "||", "|"):
            word = " and " if ops[0] in ("&&", "&") else " or "
            return "(" + word.join(f"{c} != 0" for c in codes) + ")"
        parts = [codes[0]]
        for op, c in zip(ops, codes[1:], strict=True):
            parts.append(f" {_PY_BIN[op]} {c}")
        return "(" + "".join(parts) + ")"
    if isinstance(expr, Call):
        fn = FUNCTIONS[expr.name]
        args = [to_python(a, names) for a in expr.args]
        if fn.keyed_module:
            args = ["_env", "_mkey", *args]
        elif fn.uses_env:
            args = ["_env", *args]
        return f"_f_{expr.name}({', '.join(args)})"
    raise TypeError(expr)


def live_code(defaults: Mapping[str, float]) -> dict[str, str]:
    """Generated code reading each bound live name where the development is (``Env.live_value``)."""
    return {name: f"_env.live_value({name!r}, {float(d)!r})" for name, d in defaults.items()}


def runtime_namespace(env: Env) -> dict[str, Callable | object]:
    """Globals for generated code: only our helpers, the function table and the environment."""
    ns: dict[str, object] = {"__builtins__": {}, "float": float, "_pow": power, "_fmod": math.fmod, "_env": env}
    for name, fn in FUNCTIONS.items():
        ns[f"_f_{name}"] = fn.impl
    return ns


_PREC = {"||": 1, "|": 1, "&&": 2, "&": 2, "==": 3, "!=": 3, "<": 4, ">": 4, "<=": 4, ">=": 4,
         "+": 5, "-": 5, "*": 6, "/": 6, "%": 6, "^": 8}


def expr_text(expr: Expr, parent: int = 0) -> str:
    """Print an expression back as program text (minimal parentheses, same meaning)."""
    if isinstance(expr, Num):
        v = expr.value
        return str(int(v)) if v.is_integer() and abs(v) < 1e15 else repr(v)
    if isinstance(expr, Var):
        return expr.name
    if isinstance(expr, Str):
        return f'"{expr.value}"'
    if isinstance(expr, Unary):
        return f"{expr.op}{expr_text(expr.operand, 7)}"
    if isinstance(expr, Binary):
        p = _PREC[expr.op]
        if expr.op == "^":
            base = expr_text(expr.left, 9)
            if isinstance(expr.left, Unary):  # -x^2 would read as -(x^2)
                base = f"({base})"
            text = f"{base}^{expr_text(expr.right, 7)}"
        else:
            text = f"{expr_text(expr.left, p)} {expr.op} {expr_text(expr.right, p + 1)}"
        return f"({text})" if p < parent else text
    if isinstance(expr, Call):
        return f"{expr.name}({', '.join(expr_text(a) for a in expr.args)})"
    raise TypeError(expr)
