"""The wrapped padding the grid path reads neighbours through gives np.roll's values (a torus)."""

import numpy as np
import pytest

from lsys_studio.develop.cells.vector import _wrap_pad


@pytest.mark.parametrize("shape", [(5, 7), (4, 4), (9, 3)])
@pytest.mark.parametrize("reach", [1, 2])
def test_every_shifted_window_of_the_padding_is_the_rolled_grid(shape, reach):
    x = np.random.default_rng(1).random(shape)
    q = _wrap_pad(x, reach)
    h, w = shape
    for dy in range(-reach, reach + 1):
        for dx in range(-reach, reach + 1):
            window = q[reach + dy:reach + dy + h, reach + dx:reach + dx + w]
            assert np.array_equal(window, np.roll(x, (-dy, -dx), (0, 1)))
