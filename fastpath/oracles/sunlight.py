"""The NumPy oracle of :mod:`fastpath.beyond.sunlight` (the tests compare its GL pass with it)."""

from __future__ import annotations

import numpy as np
from fastpath.beyond.sunlight import directions, ray_ends
from scene import Storm


def sun_sky_depth_oracle(storm: Storm, centres: np.ndarray, step: float = 0.01) -> np.ndarray:
    """:func:`sun_sky_depths` by the midpoint rule on the metaball field (NumPy, small M)."""
    out = np.zeros((2, len(centres)))
    for k, w in enumerate(directions(storm)):
        ends = ray_ends(storm, centres, w)
        for j, (a, b) in enumerate(zip(centres, ends)):
            L = np.linalg.norm(b - a)
            n = max(int(np.ceil(L / step)), 1)
            x = a + ((np.arange(n) + 0.5) / n)[:, None] * (b - a)
            out[k, j] = storm.cloud.kappa * storm.field.density(x).sum() * L / n
    return out
