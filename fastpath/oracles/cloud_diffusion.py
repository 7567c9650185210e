"""The NumPy oracle of :mod:`fastpath.beyond.cloud_diffusion` (the tests compare its GL pass with it)."""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla
from fastpath.beyond.cloud_diffusion import DiffusionGrid


def solve_oracle(grid: DiffusionGrid, Q0: np.ndarray, Q1: np.ndarray | None = None) -> np.ndarray:
    """The same linear system solved directly (sparse LU): (3, nx, ny, nz), for tests on small grids."""
    phi = np.zeros_like(Q0, dtype=np.float64)
    for ch in range(3):
        b = grid.right_hand_side(ch, Q0[ch], None if Q1 is None else Q1[ch])
        phi[ch][grid.inside] = spla.spsolve(grid.matrix(ch).tocsc(), b)
    return phi
