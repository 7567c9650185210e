"""What the glow table's truncation T keeps of the single-scattered glow, and which T keeps a given share.

The paper integrates Eq. (2) only over the window |u| ≤ T, v ≤ T of each source (Eq. 5); the reference
integrates the whole ray. The share kept is the image sum of the truncated direct quadrature
(:func:`scene.quadrature.single_scattering_point_lights` with ``truncation=T``) over the uncut one, per
wavelength sample, on a coarse grid of the camera's rays (an image-wide ratio of smooth integrals: a few
hundred rays resolve it).
"""

from __future__ import annotations

import math

import numpy as np

import scene
from scene.camera import pixel_directions
from scene.quadrature import single_scattering_point_lights

PROBE_WIDTH = 24
"""Width of the ray grid the shares are measured on (the camera's aspect kept)."""


def _rays(storm: scene.Storm, width: int) -> tuple[np.ndarray, np.ndarray]:
    cam = storm.scene.camera
    h = max(1, round(width * cam.height / cam.width))
    probe = scene.CameraSpec(**{**cam.__dict__, "width": width, "height": h})
    return np.asarray(probe.position, dtype=np.float64), pixel_directions(probe)


def glow_sum(storm: scene.Storm, T: float | None = None, width: int = PROBE_WIDTH) -> np.ndarray:
    """(3,) the image sum of the single-scattered glow on the probe grid, truncated at T (None: whole rays)."""
    o, d = _rays(storm, width)
    src = storm.sources
    return single_scattering_point_lights(o, d, src.position, src.intensity, storm.air,
                                          truncation=T).sum(axis=(0, 1))


def kept_fraction(storm: scene.Storm, T: float, width: int = PROBE_WIDTH, uncut: np.ndarray | None = None) -> np.ndarray:
    """(3,) the share of the uncut single-scattered glow that the window of half-width T (km) keeps
    (``uncut``: :func:`glow_sum` of whole rays, when the caller has it)."""
    uncut = glow_sum(storm, None, width) if uncut is None else uncut
    return glow_sum(storm, T, width) / np.maximum(uncut, 1e-300)


def truncation_keeping(storm: scene.Storm, share: float = 0.99, width: int = PROBE_WIDTH, rel_tol: float = 0.02,
                       T_max: float = 1000.0, uncut: np.ndarray | None = None) -> float:
    """The smallest T (km, to ``rel_tol``) whose window keeps ``share`` of the uncut glow in every channel,
    by bisection in log T over (0, T_max]; ``inf`` when even ``T_max`` keeps less."""
    uncut = glow_sum(storm, None, width) if uncut is None else uncut
    if not np.all(uncut > 0):
        return 0.0  # no glow to keep
    ok = lambda T: bool(np.all(kept_fraction(storm, T, width, uncut) >= share))  # noqa: E731
    if not ok(T_max):
        return math.inf
    lo, hi = 1e-3, T_max
    if ok(lo):
        return lo
    while hi / lo > 1.0 + rel_tol:
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return hi
