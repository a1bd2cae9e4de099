"""The turtle of :mod:`.turtle` written the plain way: one Python step per module, a list as the stack.

It is the readable statement of the semantics, the oracle the vectorised turtle is tested against,
and the per-module reference ``benchmarks/turtle.py`` measures it against. Same inputs, same
:class:`~lsys_studio.geometry.Geometry`.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, MutableMapping, Sequence
from dataclasses import replace

import numpy as np

from lsys_studio.geometry import Cylinders, Geometry, Lines, Primitives, TurtlePath
from lsys_studio.geometry.turtle_commands import PRIMITIVES, default_value
from lsys_studio.interpret.turtle import TurtleError, TurtleSettings, resolve_command
from lsys_studio.interpret.turtle_math import frames_to_quat, hsv_to_rgb, quat_to_frames, shear_matrix

__all__ = ["ReferenceTurtle"]


def _unit(v):
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return (v[0] / n, v[1] / n, v[2] / n)


def _rotate(a, b, c, s):
    """(a, b) turned by the angle with cosine c and sine s: a towards b."""
    return ((a[0] * c + b[0] * s, a[1] * c + b[1] * s, a[2] * c + b[2] * s),
            (b[0] * c - a[0] * s, b[1] * c - a[1] * s, b[2] * c - a[2] * s))


class ReferenceTurtle:
    """Interprets a word module by module; see :class:`lsys_studio.interpret.turtle.Turtle`."""

    def __init__(self, settings: TurtleSettings | None = None, equivalents=None):
        self.settings = settings or TurtleSettings()
        self.equivalents = dict(equivalents or {})

    def _params(self, cmd, given) -> list[float]:
        s = self.settings
        values: list[float] = []
        names = [p.name for p in cmd.params]
        for j, p in enumerate(cmd.params):
            if given is not None and j < len(given):
                values.append(float(given[j]))
            else:
                d = default_value(p.default, s.length, s.angle)
                values.append(values[names.index(p.default)] if d is None else d)
        return values

    def interpret(self, word, *, scale: Sequence[float] | None = None, ids: Sequence[Hashable] | None = None,
                  detached: MutableMapping[Hashable, tuple] | None = None) -> Geometry:
        s = self.settings
        pos = (0.0, 0.0, 0.0)
        h, lf, u = (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
        transform = np.eye(3)
        rgb, alpha, width, lod = (1.0, 1.0, 1.0), 1.0, s.width, s.lod
        last_move, opens = -1, 0
        opens_at_last = 0
        stack: list[tuple] = []
        lines, cyls, prims, path = [], [], [], []
        commands: dict[str, tuple] = {}  # name -> (command, its default parameters)
        for i, m in enumerate(word):
            if m.name not in commands:
                cmd = resolve_command(m.name, self.equivalents)
                commands[m.name] = (cmd, self._params(cmd, None) if cmd else None)
            cmd, p = commands[m.name]
            if cmd is None:
                continue
            if m.params is not None:
                if len(m.params) > cmd.arity:
                    raise TurtleError(f"module {i} '{m.name}' has {len(m.params)} parameters; the turtle "
                                      f"command {cmd.signature()} takes at most {cmd.arity}")
                p = self._params(cmd, m.params)
            if scale is not None:
                p = [v * scale[i] for v in p]
                if not all(math.isfinite(v) for v in p):
                    raise TurtleError(f"module {i} '{m.name}' gives the turtle a value that is not a finite "
                                      f"number")
            elif m.params is not None and not all(math.isfinite(v) for v in p):
                raise TurtleError(f"module {i} '{m.name}' gives the turtle a value that is not a finite number")
            act = cmd.action
            if act == "draw" or act == "move":
                new = (pos[0] + p[0] * h[0], pos[1] + p[0] * h[1], pos[2] + p[0] * h[2])
                frame = (h, lf, u)
                drawn = act == "draw"
                if drawn:
                    color = (*rgb, alpha)
                    if width > 0:
                        cyls.append((pos, new, width, frame, color, lod, i))
                    else:
                        lines.append((pos, new, color, i))
                path.append((pos, new, drawn, h, u, i, len(stack), last_move,
                             last_move >= 0 and opens > opens_at_last))
                last_move, opens_at_last = len(path) - 1, opens
                pos = new
            elif act == "turn":
                r = math.radians(p[0] * cmd.sign)
                c, sn = math.cos(r), math.sin(r)
                if cmd.axis == 2:
                    h, lf = _rotate(h, lf, c, sn)
                elif cmd.axis == 1:  # positive: H towards -U
                    u, h = _rotate(u, h, c, sn)
                else:  # positive: L towards U
                    lf, u = _rotate(lf, u, c, sn)
                h = _unit(h)  # keep the frame orthonormal
                d = lf[0] * h[0] + lf[1] * h[1] + lf[2] * h[2]
                lf = _unit((lf[0] - d * h[0], lf[1] - d * h[1], lf[2] - d * h[2]))
                u = (h[1] * lf[2] - h[2] * lf[1], h[2] * lf[0] - h[0] * lf[2], h[0] * lf[1] - h[1] * lf[0])
            elif act == "push":
                stack.append((pos, h, lf, u, transform, rgb, alpha, width, lod, last_move, opens_at_last))
                opens += 1
            elif act == "pop":
                if not stack:
                    raise TurtleError(f"module {i} is a ']' that closes no '['")
                pos, h, lf, u, transform, rgb, alpha, width, lod, last_move, opens_at_last = stack.pop()
            elif act == "detach":
                if ids is not None and detached is not None:
                    key = ids[i]
                    if key in detached:
                        stored_pos, q = detached[key]
                        pos = tuple(float(x) for x in stored_pos)
                        f = quat_to_frames(tuple(np.array([c]) for c in q))[0]
                        h, lf, u = tuple(f[:, 0]), tuple(f[:, 1]), tuple(f[:, 2])
                    else:
                        q = frames_to_quat(np.array([h, lf, u]).T)[0]
                        detached[key] = (pos, tuple(float(x) for x in q))
            elif act == "scale":
                transform = transform @ np.diag([1.0 + a * (p[0] - 1.0) for a in cmd.scale_axes])
            elif act == "shear":
                transform = transform @ shear_matrix(p[0], p[1:4])
            elif act == "reset":
                transform = np.eye(3)
            elif act == "width":
                width = max(p[0], 0.0)
            elif act == "lod":
                lod = min(max(p[0], 0.0), 1.0)
            elif act == "rgb":
                rgb = tuple(min(max(v, 0.0), 1.0) for v in p[:3])
            elif act == "hsv":
                rgb = tuple(float(c[0]) for c in hsv_to_rgb(np.array([p[0]]), np.array([p[1]]), np.array([p[2]])))
            elif act == "alpha":
                alpha = min(max(p[0], 0.0), 1.0)
            elif act == "primitive":
                pose = np.eye(4)
                pose[:3, :3] = np.array([h, lf, u]).T @ transform
                pose[:3, 3] = pos
                prims.append((PRIMITIVES.index(cmd.name), pose, (list(p) + [0.0, 0.0])[:3], (*rgb, alpha), lod,
                              i))
        return _geometry(lines, cyls, prims, path, self.settings)


def _geometry(lines, cyls, prims, path, settings) -> Geometry:
    empty = Geometry.empty(settings)

    def arr(rows, k, dtype=np.float64):
        return np.array([r[k] for r in rows], dtype=dtype)

    def frames(rows, k):  # stored as (H, L, U) rows; arrays want them as columns
        return arr(rows, k).transpose(0, 2, 1)

    g_lines = (Lines(arr(lines, 0).reshape(-1, 3), arr(lines, 1).reshape(-1, 3),
                     arr(lines, 2, np.float32).reshape(-1, 4), arr(lines, 3, np.int64))
               if lines else empty.lines)
    g_cyls = (Cylinders(arr(cyls, 0), arr(cyls, 1), arr(cyls, 2), frames(cyls, 3), arr(cyls, 4, np.float32),
                        arr(cyls, 5), arr(cyls, 6, np.int64)) if cyls else empty.cylinders)
    g_prims = (Primitives(arr(prims, 0, np.uint8), arr(prims, 1), arr(prims, 2), arr(prims, 3, np.float32),
                          arr(prims, 4), arr(prims, 5, np.int64)) if prims else empty.primitives)
    g_path = (TurtlePath(arr(path, 0), arr(path, 1), arr(path, 2, bool), arr(path, 3), arr(path, 4),
                         arr(path, 5, np.int64), arr(path, 6, np.int64), arr(path, 7, np.int64), arr(path, 8, bool))
              if path else replace(empty.path, parent=np.zeros(0, np.int64), branched=np.zeros(0, bool)))
    return Geometry(g_lines, g_cyls, g_prims, g_path, settings)
