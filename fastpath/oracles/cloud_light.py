"""The NumPy oracle of :mod:`fastpath.paper.cloud_light` (the tests compare its GL pass with it)."""

from __future__ import annotations

import numpy as np
from fastpath.beyond.multiple_scattering import OctaveSettings
from scene import Storm
from scene.optics import phase_hg


def source_term_oracle(storm: Storm, eye: np.ndarray, centres: np.ndarray, radius: float,
                       tau: np.ndarray, octaves: OctaveSettings | None = None) -> np.ndarray:
    """NumPy reference of S_j without LOD: ``tau[k, j]`` the optical depth from source k to metaball j
    (``octaves``: the octave sum, term by term in float64)."""
    S = np.zeros((len(centres), 3))
    to_eye = eye - centres
    to_eye /= np.linalg.norm(to_eye, axis=1, keepdims=True)
    for k, (s, I) in enumerate(zip(storm.sources.position, storm.sources.intensity)):
        d = centres - s
        r2 = np.maximum(np.sum(d * d, axis=1), radius ** 2 / 3.0)
        w = d / np.linalg.norm(d, axis=1, keepdims=True)
        cos = np.sum(w * to_eye, axis=1)
        if octaves is None:
            f = np.exp(-tau[k]) * phase_hg(cos, storm.cloud.g)
        else:
            f = sum(octaves.b ** i * np.exp(-octaves.a ** i * tau[k]) * phase_hg(cos, storm.cloud.g * octaves.c ** i)
                    for i in range(octaves.n))
        S += I[None, :] * np.exp(-storm.air.sigma_t * np.sqrt(r2)[:, None]) / r2[:, None] * f[:, None]
    return S * storm.cloud.albedo
