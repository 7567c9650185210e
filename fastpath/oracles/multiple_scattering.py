"""The NumPy oracle of :mod:`fastpath.beyond.multiple_scattering` (the tests compare its GL pass with it)."""

from __future__ import annotations

import numpy as np
from scene.settings import OctaveSettings


def octave_oracle(tau: float, cos: float, g: float, octaves: OctaveSettings) -> float:
    """The same sum in plain float64 Python, term by term."""
    total = 0.0
    for i in range(octaves.n):
        gi = g * octaves.c ** i
        den = 1 + gi * gi - 2 * gi * cos
        total += octaves.b ** i * np.exp(-octaves.a ** i * tau) * (1 - gi * gi) / (4 * np.pi * den ** 1.5)
    return float(total)
