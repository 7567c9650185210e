"""The NumPy oracle of :mod:`fastpath.paper.transmittance` (the tests compare its GL pass with it)."""

from __future__ import annotations

import numpy as np
from scene.field import line_integral


def optical_depth_oracle(source: np.ndarray, targets: np.ndarray, centres: np.ndarray, q: np.ndarray,
                         radius, kappa: float) -> np.ndarray:
    """Exact κ ∫ ρ dl from ``source`` to each of the (n, 3) ``targets`` through the given metaballs (NumPy)."""
    return kappa * line_integral(np.broadcast_to(source, np.shape(targets)), targets, centres, q, radius)
