"""Homogeneous grid pools run as arrays (numpy): the reaction-diffusion of Figure 9-4 at full speed.

A grid pool qualifies when every site holds a cell of one module whose rules are all ``: TRUE :``
``rate`` equations (no actions, no other state calculations) and whose context cells are of the same
module. Each state slot then becomes a ``height x width`` array, a context cell at (dx, dy) a shifted
array, and the right-hand sides are generated as numpy code from the same validated expressions the
per-cell path compiles. The result is the same system of equations, solved by the same integrator.
"""

from __future__ import annotations

import copy

import numpy as np

from lsys_studio.develop.cells import fused
from lsys_studio.develop.cells.compile import Master
from lsys_studio.develop.memory import keep_freed_memory
from lsys_studio.lang.cell_check import TRUTH, lower
from lsys_studio.lang.cell_model import ModuleDef
from lsys_studio.lang.expr import Binary, Call, Unary, Var, subexpressions, to_python

__all__ = ["VectorGrid", "vectorisable"]

_NUMPY = {
    "sin": np.sin, "cos": np.cos, "tan": np.tan, "exp": np.exp, "abs": np.abs, "floor": np.floor,
    "ceil": np.ceil, "sign": np.sign, "ln": np.log, "log": np.log10, "atan": np.arctan, "arctan": np.arctan,
    "atan2": np.arctan2, "deg": np.degrees, "rad": np.radians, "pow": np.power, "fmod": np.fmod,
    "sqrt": lambda x, n=2.0: np.sqrt(x) if n == 2.0 else np.power(x, 1.0 / n),
    "min": lambda *a: np.minimum.reduce(np.broadcast_arrays(*a)),
    "max": lambda *a: np.maximum.reduce(np.broadcast_arrays(*a)),
    "clamp": lambda x, lo, hi: np.clip(x, lo, hi),
    "linear": lambda lo, hi, x: lo + x * (hi - lo),
    "step": lambda a, x: np.where(x >= a, 1.0, 0.0),
    "pulse": lambda lo, hi, x: np.where((lo <= x) & (x <= hi), 1.0, 0.0),
    "linearstep": lambda lo, hi, x: np.clip((x - lo) / (hi - lo), 0.0, 1.0),
    "smoothstep": lambda lo, hi, x: (lambda u: u * u * (3 - 2 * u))(np.clip((x - lo) / (hi - lo), 0.0, 1.0)),
    "if": lambda c, x, y: np.where(c != 0, x, y),
}


def _wrap_pad(x: np.ndarray, r: int) -> np.ndarray:
    """``x`` (h x w) with ``r`` rows and columns wrapped round each side (a torus seen through a window)."""
    h, w = x.shape
    out = np.empty((h + 2 * r, w + 2 * r), dtype=x.dtype)
    out[r:r + h, r:r + w] = x
    out[:r, r:r + w] = x[h - r:]
    out[r + h:, r:r + w] = x[:r]
    out[:, :r] = out[:, w:w + r]
    out[:, r + w:] = out[:, r:2 * r]
    return out


def _numpy_ok(expr) -> bool:
    """Only operators and functions that have array forms (no && || !, no 'rate y')."""
    for e in subexpressions(expr):
        if isinstance(e, Binary) and e.op in ("&&", "||", "&", "|") or isinstance(e, Unary) and e.op == "!":
            return False
        if isinstance(e, Call) and e.name not in _NUMPY or isinstance(e, Var) and e.name.startswith("rate "):
            return False
    return True


def vectorisable(master: Master) -> bool:
    """Whether cells of ``master`` filling a grid can run as arrays (see the module docstring)."""
    d = master.defn
    if not isinstance(d, ModuleDef) or master.order2 or any(t not in ("real", "integer") for t in master.types.values()):
        return False
    if not d.rules or master.reads_live:  # a live value is read where the world is, cell by cell
        return False
    for rule, cr in zip(d.rules, master.rules, strict=True):
        if cr.kind != "true" or rule.successor is not None or cr.assigns or cr.impure:
            return False
        if any(c.order != 1 for c in rule.calcs):
            return False
        if cr.context is not None and any(entry[2] is not master for entry in cr.context):
            return False
        if not all(_numpy_ok(lower(c.expr, master.types)) for c in rule.calcs):
            return False
    return True


class VectorGrid:
    """The arrays of one homogeneous grid pool and the generated right-hand side of its equations."""

    def __init__(self, pool, master: Master, outer_names: dict[str, str]):
        self.pool, self.master = pool, master
        keep_freed_memory()
        h, w = pool.height, pool.width
        cells = [pool.sites[k] for k in range(w * h)]
        self.cells = cells
        self.S = np.array([[c.s[i] for c in cells] for i in range(master.nslots)], dtype=float).reshape(
            master.nslots, h, w)
        self.birth = cells[0].birth
        self.E = cells[0].E
        self.rated = sorted({master.slots[c.target] for r in master.defn.rules for c in r.calcs})
        self._where = {s: k for k, s in enumerate(self.rated)}
        self.size = len(self.rated) * h * w
        self.stale = False  # the cells' own state lists lag behind the arrays
        self.calls = 0  # right-hand-side evaluations (for benchmarks)
        self._outer_names = dict(outer_names)
        self._f = self._generate(outer_names)
        self._kernel, self._outer = None, ()  # the compiled right-hand side of a large grid (fused.py)
        if h * w >= fused.FUSED_CELLS:
            built = fused.rhs_kernel(master, pool, self.rated, outer_names)
            if built is not None:
                self._kernel, self._outer = built
        self._geom_fns: dict[str, object] = {}
        self._zero = np.zeros((h, w))  # the generated code adds it to make every result a grid; never written

    def _generate(self, outer_names: dict[str, str]):
        m, pool = self.master, self.pool
        lines, shifted, masks = [], {}, []
        ns = {"__builtins__": {}, "_pow": np.power, "_fmod": np.fmod, "np": np, "_wrap_pad": _wrap_pad}
        for name, fn in _NUMPY.items():
            ns[f"_f_{name}"] = fn

        def slot_code(i: int) -> str:
            return f"Y[{self._where[i]}]" if i in self._where else f"S[{i}]"

        base = {k: repr(v) for k, v in TRUTH.items()}
        base.update({"age": "age", "time": "t", "timestep": "dt"})
        base.update(outer_names)
        for name, i in m.slots.items():
            base[name] = slot_code(i)
        out_slots: dict[int, str] = {}
        padded: dict[str, str] = {}
        reach = max((max(abs(dx), abs(dy)) for rule in m.defn.rules if rule.context is not None
                     for dx, dy, _p in rule.context.offsets()), default=0)
        for r, rule in enumerate(m.defn.rules):
            names = dict(base)
            mask = None
            if rule.context is not None:
                ok = np.ones((pool.height, pool.width), dtype=bool)
                for dx, dy, p in rule.context.offsets():
                    for pname, (_own, slots) in zip(p.params or (), m.param_slots, strict=False):
                        key = (slots[0], dx, dy)
                        if key not in shifted:
                            var = f"n{len(shifted)}"
                            shifted[key] = var
                            src = slot_code(slots[0])
                            if pool.wrap and reach < min(pool.height, pool.width):
                                # a view into the slot's array padded round by wrapping (made once per call):
                                # the same values as np.roll, without one copy per neighbour
                                if src not in padded:
                                    padded[src] = f"q{len(padded)}"
                                    lines.append(f"{padded[src]} = _wrap_pad({src}, {reach})")
                                q = padded[src]
                                h, w = pool.height, pool.width
                                lines.append(f"{var} = {q}[{reach + dy}:{reach + dy + h}, {reach + dx}:{reach + dx + w}]")
                            else:
                                lines.append(f"{var} = np.roll({src}, ({-dy}, {-dx}), (0, 1))")
                        names[pname] = shifted[key]
                    if not pool.wrap:
                        yy, xx = np.mgrid[0:pool.height, 0:pool.width]
                        ok &= (xx + dx >= 0) & (xx + dx < pool.width) & (yy + dy >= 0) & (yy + dy < pool.height)
                if not pool.wrap:
                    mask = f"M{len(masks)}"
                    ns[mask] = ok
                    masks.append(ok)
            for c in rule.calcs:
                code = to_python(lower(c.expr, m.types), names)
                slot = m.slots[c.target]
                var = f"d{slot}_{r}"
                lines.append(f"{var} = {code} + Z")
                if mask is not None and slot in out_slots:
                    lines.append(f"{var} = np.where({mask}, {var}, {out_slots[slot]})")
                elif mask is not None:
                    lines.append(f"{var} = np.where({mask}, {var}, 0.0)")
                out_slots[slot] = var
        ret = ", ".join(out_slots[s] for s in self.rated)
        src = "def _vf(S, Y, t, dt, age, E, Z):\n" + "".join(f"    {ln}\n" for ln in lines) + \
              f"    return np.stack(({ret},))\n"
        exec(compile(src, "<cell vector>", "exec"), ns)  # generated from the validated AST only
        return ns["_vf"]

    def geom_arrays(self, name: str, t: float, dt: float) -> tuple[np.ndarray, ...] | None:
        """The arguments of the last ``name`` command of the cells' geom list (``hsv``, ``rgb``, ...) as
        ``height x width`` arrays at time ``t`` with timestep ``dt`` (the arrays as they are now), evaluated in one numpy call
        from the same validated expressions; None when the geom has no such command or it has no array
        form (the caller then reads the cells one by one)."""
        fn = self._geom_fns.get(name, False)
        if fn is False:
            fn = self._geom_fns[name] = self._generate_geom(name)
        if fn is None:
            return None
        with np.errstate(all="ignore"):
            out = fn(self.S, t, dt, t - self.birth, self.E, self._zero)
        return tuple(np.asarray(a, dtype=float) for a in out)

    def _generate_geom(self, name: str):
        m = self.master
        cmds = [g for g in m.defn.geom if g.name == name and g.args]
        if not cmds or not all(_numpy_ok(lower(a, m.types)) for a in cmds[-1].args):
            return None
        if any(m.types.get(getattr(a, "name", ""), "") == "vector" for a in cmds[-1].args):
            return None
        ns = {"__builtins__": {}, "_pow": np.power, "_fmod": np.fmod, "np": np}
        for fname, fn in _NUMPY.items():
            ns[f"_f_{fname}"] = fn
        names = {k: repr(v) for k, v in TRUTH.items()}
        names.update({"age": "age", "time": "t", "timestep": "dt"})
        names.update(self._outer_names)
        for var, i in m.slots.items():
            names[var] = f"S[{i}]"
        body = ", ".join(f"{to_python(lower(a, m.types), names)} + Z" for a in cmds[-1].args)
        src = f"def _gf(S, t, dt, age, E, Z):\n    return ({body},)\n"
        exec(compile(src, "<cell geom vector>", "exec"), ns)  # generated from the validated AST only
        return ns["_gf"]

    def _rated_rows(self):
        """The rated slots as a slice when they are consecutive (a view, one copy less), else the list."""
        r = self.rated
        if not r:
            return r
        return slice(r[0], r[-1] + 1) if r == list(range(r[0], r[0] + len(r))) else r

    def y(self) -> np.ndarray:
        return self.S[self._rated_rows()].reshape(-1).copy()

    def set_y(self, y: np.ndarray) -> None:
        self.S[self._rated_rows()] = y.reshape(len(self.rated), self.pool.height, self.pool.width)
        self.stale = True

    def rhs(self, t: float, y: np.ndarray, dt: float, out: np.ndarray | None = None) -> np.ndarray:
        """d/dt of the rated slots at ``t`` for the state ``y`` (flat), into ``out`` when given."""
        self.calls += 1
        h, w = self.pool.height, self.pool.width
        Y = y.reshape(len(self.rated), h, w)
        if self._kernel is not None:  # one pass over the cells, the numpy path's results (fused.py)
            E = self.E
            ev = np.array([E[i][j] for i, j in self._outer], dtype=float)
            if out is None:
                out = np.empty(self.size)
            self._kernel(self.S, Y, t, dt, t - self.birth, ev, out.reshape(len(self.rated), h, w))
            return out
        with np.errstate(all="ignore"):
            d = self._f(self.S, Y, t, dt, t - self.birth, self.E, self._zero)
        if out is not None:
            out[:] = d.reshape(-1)
            return out
        return d.reshape(-1)

    def sync(self) -> None:
        """Write the arrays back into the cells' state lists (for whoever reads single cells)."""
        if not self.stale:
            return
        flat = self.S.reshape(self.master.nslots, -1)
        rows = flat.T.tolist()
        for c, row in zip(self.cells, rows, strict=True):
            c.s[:] = row
        self.stale = False

    def __deepcopy__(self, memo):
        new = VectorGrid.__new__(VectorGrid)
        memo[id(self)] = new
        for k, v in self.__dict__.items():
            setattr(new, k, v if k in ("master", "_f", "_where", "rated", "_geom_fns", "_kernel", "_outer") else copy.deepcopy(v, memo))
        return new
