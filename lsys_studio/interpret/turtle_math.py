"""Numeric helpers of the turtle: frames as unit quaternions, the shear of SH, degree trigonometry, HSV.

Frames are 3x3 matrices with columns H, L, U; quaternions are (w, x, y, z) and rotate the turtle's
own axes (x = H, y = L, z = U). ``INITIAL_FRAME`` is where every turtle starts.
"""

from __future__ import annotations

import numpy as np

__all__ = ["INITIAL_FRAME", "Q0", "Q0_INV", "hsv_to_rgb", "cos_sin_degrees", "quat_to_frames", "frames_to_quat",
           "world_frames", "shear_matrix"]

_SQRT_HALF = float(np.sqrt(0.5))
#: The quarter turn about z that takes the axes to the starting frame: H = +y, L = -x, U = +z.
Q0 = (_SQRT_HALF, 0.0, 0.0, _SQRT_HALF)
Q0_INV = (_SQRT_HALF, 0.0, 0.0, -_SQRT_HALF)
#: The turtle's starting frame, columns H, L, U.
INITIAL_FRAME = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def hsv_to_rgb(h: np.ndarray, s: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vectorised HSV (hue in degrees, s and v 0..1) to RGB 0..1."""
    h = np.mod(h, 360.0) / 60.0
    s, v = np.clip(s, 0.0, 1.0), np.clip(v, 0.0, 1.0)
    i = np.floor(h).astype(np.int64) % 6
    f = h - np.floor(h)
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    choices = [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)]
    return tuple(np.choose(i, [c[k] for c in choices]) for k in range(3))


def cos_sin_degrees(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of angles in degrees (reduced first, so huge sums of turns keep their accuracy)."""
    r = np.radians(np.mod(a, 360.0))
    return np.cos(r), np.sin(r)


def frames_to_quat(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (n, 4) (w, x, y, z) of rotation matrices (n, 3, 3) (Shepperd's method)."""
    m = np.asarray(m, float).reshape(-1, 3, 3)
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    cand = np.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], 1)
    best = np.argmax(cand, axis=1)
    q = np.empty((len(m), 4))
    for k in range(4):
        sel = best == k
        if not sel.any():
            continue
        a = m[sel]
        if k == 0:
            t = np.sqrt(1 + tr[sel]) * 2
            q[sel] = np.stack([t / 4, (a[:, 2, 1] - a[:, 1, 2]) / t, (a[:, 0, 2] - a[:, 2, 0]) / t,
                               (a[:, 1, 0] - a[:, 0, 1]) / t], 1)
        else:
            i, j, g = k - 1, k % 3, (k + 1) % 3
            t = np.sqrt(1 + a[:, i, i] - a[:, j, j] - a[:, g, g]) * 2
            v = np.empty((len(a), 4))
            v[:, 0] = (a[:, g, j] - a[:, j, g]) / t
            v[:, 1 + i] = t / 4
            v[:, 1 + j] = (a[:, j, i] + a[:, i, j]) / t
            v[:, 1 + g] = (a[:, g, i] + a[:, i, g]) / t
            q[sel] = v
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def world_frames(local: np.ndarray) -> np.ndarray:
    """INITIAL_FRAME @ frames, exactly (the starting frame only permutes and negates rows)."""
    out = np.empty_like(local)
    out[:, 0], out[:, 1], out[:, 2] = -local[:, 1], local[:, 0], local[:, 2]
    return out


def quat_to_frames(q) -> np.ndarray:
    """World frames (n, 3, 3) with columns H, L, U from unit quaternions (w, x, y, z)."""
    w, x, y, z = q
    m = np.empty((len(w), 3, 3))
    m[:, 0, 0] = 1 - 2 * (y * y + z * z)
    m[:, 1, 0] = 2 * (x * y + w * z)
    m[:, 2, 0] = 2 * (x * z - w * y)
    m[:, 0, 1] = 2 * (x * y - w * z)
    m[:, 1, 1] = 1 - 2 * (x * x + z * z)
    m[:, 2, 1] = 2 * (y * z + w * x)
    m[:, 0, 2] = 2 * (x * z + w * y)
    m[:, 1, 2] = 2 * (y * z - w * x)
    m[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def shear_matrix(angle_deg: float, axis) -> np.ndarray:
    """SH: the given axis (turtle frame) leans by ``angle_deg`` towards H (towards L if the axis is H)."""
    a = np.asarray(axis, float)
    norm = np.linalg.norm(a)
    if norm == 0:
        return np.eye(3)
    a = a / norm
    d = np.array([1.0, 0.0, 0.0]) - a[0] * a
    if np.linalg.norm(d) < 1e-9:
        d = np.array([0.0, 1.0, 0.0]) - a[1] * a
    d /= np.linalg.norm(d)
    t = np.tan(np.radians(np.clip(angle_deg, -89.0, 89.0)))
    return np.eye(3) + t * np.outer(d, a)
