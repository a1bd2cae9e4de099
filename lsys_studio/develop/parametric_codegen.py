"""Compile a whole parametric rewriting step into one generated Python function.

The generated loop tests each module's code against the rewritten symbols, binds parameters to
locals, evaluates conditions and successor parameters inline, and matches context through
precomputed neighbour arrays — no per-module function calls. It is generated *only* from the
validated model (codes, arities, the expression AST through :func:`to_python`); no user text is
ever executed. Strategies other than "first" and "specific" keep the general interpreter.
"""

from __future__ import annotations

from lsys_studio.lang.expr import Var, is_boolean, to_python

__all__ = ["generate_step", "LimitExceeded"]


class LimitExceeded(Exception):
    """Raised inside generated code when the word outgrows its limit (converted by the caller)."""


def _lit(code: str) -> str:
    return repr(code)


def _bind(lines: list[str], indent: str, var: str, arity: int, names: list[str]) -> None:
    if arity == 1:
        lines.append(f"{indent}{names[0]} = {var}[0]")
    elif arity:
        lines.append(f"{indent}{', '.join(names)} = {var}")


def _passed_through(args, local: dict[str, str], whole: dict[tuple[str, ...], str]) -> str | None:
    """The matched module whose parameters ``args`` repeat unchanged (``B(x) -> B(x) ...``), if any.

    Its tuple is then reused instead of rebuilt: words of such systems share most of their tuples,
    which is most of a parametric word's memory."""
    if not args or not all(isinstance(a, Var) for a in args):
        return None
    return whole.get(tuple(local.get(a.name, "") for a in args))


def _unit_block(u, settings: dict[str, str], indent: str, lines: list[str]) -> None:
    prod = u.production
    formal = prod.formal_names()
    local = dict(settings)
    local.update({name: f"v{i}" for i, name in enumerate(formal)})
    pos = 0
    # arity of the strict predecessor
    if u.arity:
        lines.append(f"{indent}if p is not None and len(p) == {u.arity}:")
    else:
        lines.append(f"{indent}if p is None or len(p) == 0:")
    cur = indent + "    "
    # left context, nearest first
    j_prev = "i"
    for k in range(len(u.left) - 1, -1, -1):
        want, arity = u.left[k]
        jv = f"jl{k}"
        lines.append(f"{cur}{jv} = left[{j_prev}]")
        cond = f"codes[{jv}] == {_lit(want)}"
        if arity:
            cond += f" and params[{jv}] is not None and len(params[{jv}]) == {arity}"
        else:
            cond += f" and (params[{jv}] is None or len(params[{jv}]) == 0)"
        lines.append(f"{cur}if {cond}:")
        cur += "    "
        j_prev = jv
    # names in formal order: left..., strict, right...
    offsets = []
    for q in (*prod.left, prod.strict, *prod.right):
        offsets.append([f"v{pos + t}" for t in range(q.arity)])
        pos += q.arity
    for k, (_, arity) in enumerate(u.left):
        _bind(lines, cur, f"params[jl{k}]", arity, offsets[k])
    _bind(lines, cur, "p", u.arity, offsets[len(u.left)])
    j_prev = "i"
    for k, (want, arity) in enumerate(u.right):
        jv = f"jr{k}"
        lines.append(f"{cur}{jv} = right[{j_prev}]")
        cond = f"codes[{jv}] == {_lit(want)}"
        if arity:
            cond += f" and params[{jv}] is not None and len(params[{jv}]) == {arity}"
        else:
            cond += f" and (params[{jv}] is None or len(params[{jv}]) == 0)"
        lines.append(f"{cur}if {cond}:")
        cur += "    "
        _bind(lines, cur, f"params[{jv}]", arity, offsets[len(u.left) + 1 + k])
        j_prev = jv
    # the parameter tuples of the matched modules, by the locals they were bound to
    whole = {tuple(offsets[len(u.left)]): "p"}
    for k in range(len(u.left)):
        whole.setdefault(tuple(offsets[k]), f"params[jl{k}]")
    for k in range(len(u.right)):
        whole.setdefault(tuple(offsets[len(u.left) + 1 + k]), f"params[jr{k}]")
    whole.pop((), None)
    if u.keyed:
        lines.append(f"{cur}_mkey = (float(ord(c)), *p) if p else ()")
    if prod.condition is not None:
        lines.append(f"{cur}if {to_python(prod.condition, local)}:")
        cur += "    "
    members = u.members
    if len(members) > 1:
        lines.append(f"{cur}r = rnd()")
    for idx, m in enumerate(members):
        inner = cur
        if len(members) > 1:
            kw = "if" if idx == 0 else "elif"
            test = f"r < {u.cumulative[idx]!r}" if idx < len(members) - 1 else "True"
            lines.append(f"{cur}{kw} {test}:")
            inner = cur + "    "
        lines.append(f"{inner}ac({_lit(m.codes)})")
        if m.constant:
            if m.length:
                lines.append(f"{inner}ep({[None] * m.length!r})")
        else:
            parts = []
            for t in m.production.successor:
                same = _passed_through(t.args, local, whole)
                if t.args is None:
                    parts.append("None")
                elif same is not None:
                    parts.append(same)  # the matched module's own tuple: shared, not rebuilt
                else:
                    items = [f"float({to_python(a, local)})" if is_boolean(a) else to_python(a, local)
                             for a in t.args]
                    parts.append("(" + "".join(x + ", " for x in items) + ")")
            lines.append(f"{inner}ep([{', '.join(parts)}])")
        if m.length != 1:
            lines.append(f"{inner}size += {m.length - 1}")
            lines.append(f"{inner}if size > limit: raise _Limit(size)")
    lines.append(f"{cur}continue")


def generate_step(units_by_code: dict, settings: dict[str, float], namespace: dict,
                  has_context: bool, live: dict[str, str] | None = None):
    """Source and function ``step(codes, params, left, right, limit, rnd) -> (codes list, params list)``;
    ``live`` maps bound live names to the code that reads them (:func:`lsys_studio.lang.expr.live_code`)."""
    setting_src = {k: repr(float(v)) for k, v in settings.items()}
    setting_src.update(live or {})
    lines = ["def _step(codes, params, left, right, limit, rnd, n):",
             "    out_c = []", "    out_p = []", "    ac = out_c.append", "    ap = out_p.append",
             "    ep = out_p.extend", "    size = n"]
    lines.append("    for i in range(n):" if has_context else "    for c, p in zip(codes, params):")
    if has_context:
        lines += ["        c = codes[i]", "        p = params[i]"]
    lines.append("        if c not in REWRITTEN:")
    lines += ["            ac(c)", "            ap(p)", "            continue"]
    first = True
    for code, units in units_by_code.items():
        kw = "if" if first else "elif"
        first = False
        lines.append(f"        {kw} c == {_lit(code)}:")
        for u in units:
            _unit_block(u, setting_src, "            ", lines)
    lines += ["        ac(c)", "        ap(p)"]
    lines.append("    return out_c, out_p")
    src = "\n".join(lines) + "\n"
    ns = dict(namespace)
    ns["REWRITTEN"] = frozenset(units_by_code)
    ns["_Limit"] = LimitExceeded
    ns["ord"] = ord
    ns["zip"] = zip
    ns["range"] = range
    ns["len"] = len
    exec(compile(src, "<generated rewriting step>", "exec"), ns)  # generated from the validated model only
    return ns["_step"], src
