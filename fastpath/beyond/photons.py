"""The photon Monte Carlo steps the transport tables share (:mod:`fastpath.beyond.glow_transport`,
:mod:`fastpath.beyond.sky_transport`): directions, phase sampling, Russian roulette. NumPy, vectorised over photons."""

from __future__ import annotations

import numpy as np

ROULETTE_WEIGHT = 0.01
"""Photons below this weight (of the emitted power) play Russian roulette."""


def sample_phase_direction(rng, d: np.ndarray, rayleigh_fraction: float, g: float) -> np.ndarray:
    """New unit directions scattered from ``d`` (M, 3) by the mixture phase."""
    m = len(d)
    u = rng.random(m)
    ray = rng.random(m) < rayleigh_fraction
    z = 2.0 * u - 1.0                                                  # Rayleigh: Cardano (groundtruth.equiangular)
    a = np.cbrt(2.0 * z + np.sqrt(4.0 * z * z + 1.0))
    c_r = np.clip(a - 1.0 / a, -1.0, 1.0)
    if abs(g) < 1e-4:
        c_h = 1.0 - 2.0 * u
    else:
        s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u)
        c_h = np.clip((1.0 + g * g - s * s) / (2.0 * g), -1.0, 1.0)
    cos = np.where(ray, c_r, c_h)
    sin = np.sqrt(np.maximum(1.0 - cos * cos, 0.0))
    phi = 2.0 * np.pi * rng.random(m)
    # an orthonormal frame around d (Duff et al. 2017)
    sign = np.where(d[:, 2] >= 0.0, 1.0, -1.0)
    aa = -1.0 / (sign + d[:, 2])
    bb = d[:, 0] * d[:, 1] * aa
    t1 = np.stack([1.0 + sign * d[:, 0] ** 2 * aa, sign * bb, -sign * d[:, 0]], axis=1)
    t2 = np.stack([bb, sign + d[:, 1] ** 2 * aa, -d[:, 1]], axis=1)
    out = (sin * np.cos(phi))[:, None] * t1 + (sin * np.sin(phi))[:, None] * t2 + cos[:, None] * d
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def isotropic(rng, m: int) -> np.ndarray:
    """m unit directions, uniform on the sphere."""
    z = 2.0 * rng.random(m) - 1.0
    phi = 2.0 * np.pi * rng.random(m)
    s = np.sqrt(1.0 - z * z)
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def russian_roulette(rng, w: np.ndarray, *arrays: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """Unbiased Russian roulette: a photon below :data:`ROULETTE_WEIGHT` survives with probability
    w / ROULETTE_WEIGHT at that weight; returns the surviving weights and the rows of ``arrays`` kept with them."""
    low = w < ROULETTE_WEIGHT
    if not low.any():
        return w, arrays
    survive = rng.random(int(low.sum())) < w[low] / ROULETTE_WEIGHT
    keep = ~low
    keep[np.flatnonzero(low)[survive]] = True
    return np.where(low, ROULETTE_WEIGHT, w)[keep], tuple(a[keep] for a in arrays)
