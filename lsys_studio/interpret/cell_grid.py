"""A grid pool read as images (thesis 9.2.3.1.2, Figure 9-5): each cell's state variables as arrays, its
geom's colour as an RGB image, and the measures of a Turing pattern (regions, dominant wavelength).

The cells of a ``pool grid(w, h)`` sit at site ``y * w + x``; the arrays are ``h x w``. The pattern
measures treat the grid as the torus a ``wrap`` pool is.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from lsys_studio.interpret.cell_geom import turtle_commands
from lsys_studio.interpret.turtle_math import hsv_to_rgb

__all__ = ["grid_pool", "grid_state", "grid_colours", "torus_regions", "dominant_wavelength"]


def grid_pool(world, system: str):
    """The grid pool of the living system whose scoped name ends with ``system``."""
    for c in world.systems():
        if c.name.split("::")[-1] == system and hasattr(c.sub, "width"):
            return c.sub
    raise LookupError(f"no living system '{system}' with a grid pool")


def grid_state(world, system: str, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The state variables ``names`` of every cell of the grid, as ``height x width`` arrays, at the
    world's current time (rate-driven values as they are now)."""
    pool = grid_pool(world, system)
    out = {n: np.full(pool.height * pool.width, np.nan) for n in names}
    with world.observe(world.now):
        for k, c in enumerate(pool.sites):
            if c is None:
                continue
            state = c.state()
            for n in names:
                out[n][k] = state[n]
    return {n: v.reshape(pool.height, pool.width) for n, v in out.items()}


def grid_colours(world, system: str) -> np.ndarray:
    """The colour each cell's geom gives it (its last ``hsv`` or ``rgb``), as an ``h x w x 3`` array 0..1."""
    pool = grid_pool(world, system)
    where = {id(c): k for k, c in enumerate(pool.sites) if c is not None}
    rgb = np.zeros((pool.height * pool.width, 3))
    for cell, name, args in turtle_commands(world):
        k = where.get(id(cell))
        if k is None or args is None:
            continue
        if name == "hsv":
            rgb[k] = [float(x[0]) for x in hsv_to_rgb(np.array([args[0]]), np.array([args[1]]), np.array([args[2]]))]
        elif name == "rgb":
            rgb[k] = np.clip(args[:3], 0.0, 1.0)
    return rgb.reshape(pool.height, pool.width, 3)


def torus_regions(mask: np.ndarray) -> int:
    """How many 4-connected regions of True the mask holds on a torus (regions meeting across an edge
    are one)."""
    labels, n = ndimage.label(mask)
    parent = list(range(n + 1))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b in ((labels[0, :], labels[-1, :]), (labels[:, 0], labels[:, -1])):
        for x, y in zip(a.tolist(), b.tolist(), strict=True):
            if x and y:
                parent[find(x)] = find(y)
    return len({find(i) for i in range(1, n + 1)})


def dominant_wavelength(field: np.ndarray) -> float:
    """The wavelength in cells of the strongest spatial frequency of ``field`` (a square grid): the peak of
    its power spectrum summed over rings of equal radius |k|, the mean left out."""
    n = field.shape[0]
    power = np.abs(np.fft.fft2(field - field.mean())) ** 2
    k = np.fft.fftfreq(n) * n
    radius = np.rint(np.hypot(*np.meshgrid(k, k))).astype(int)
    ring = np.bincount(radius.ravel(), power.ravel())
    peak = 1 + int(np.argmax(ring[1:n // 2]))
    return n / peak
