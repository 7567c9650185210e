"""The NumPy oracle of :mod:`fastpath.beyond.ground` (the tests compare its GL pass with it)."""

from __future__ import annotations

import numpy as np
from fastpath.beyond.ground import _atmosphere, ground_hits
from scene import CameraSpec
from scene.spec import GroundSpec


def ground_oracle(cam: CameraSpec, width: int, height: int, ground: GroundSpec, sigma_t: np.ndarray,
                  lights: np.ndarray, intensity: np.ndarray, scene=None) -> np.ndarray:
    """(H, W, 3) ground radiance, W km⁻² sr⁻¹, of the formula above (``intensity`` already times v_k;
    ``scene`` for its sun and sky)."""
    t, x = ground_hits(cam, width, height, ground)
    sig = np.asarray(sigma_t, dtype=np.float64)
    acc = np.zeros((height, width, 3))
    for p, i in zip(np.asarray(lights, dtype=np.float64), np.asarray(intensity, dtype=np.float64)):
        rel = p - x
        r2 = np.maximum(np.sum(rel * rel, axis=-1), 1e-12)
        r = np.sqrt(r2)
        c = np.maximum(rel[..., 2] / r, 0.0)
        acc += i * (c / r2)[..., None] * np.exp(-sig * r[..., None])
    atm = _atmosphere(scene)
    if atm is not None:
        from scene.atmosphere import exit_distance
        lo, hi = np.asarray(atm["box_lo"]), np.asarray(atm["box_hi"])
        w = np.asarray(atm["sun_dir"])
        acc += (np.asarray(atm["sun_E"]) * max(w[2], 0.0)
                * np.exp(-sig * exit_distance(lo, hi, x, w)[..., None]))
        acc += np.pi * np.asarray(atm["sky"]) * np.exp(-sig * exit_distance(lo, hi, x, np.array([0.0, 0, 1]))[..., None])
    hit = np.isfinite(t)
    out = acc * np.asarray(ground.albedo) / np.pi * np.exp(-sig * np.where(hit, t, 0.0)[..., None])
    return np.where(hit[..., None], out, 0.0).astype(np.float32)
