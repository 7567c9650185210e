"""The NumPy oracle of :mod:`fastpath.beyond.sky` (the tests compare its GL pass with it)."""

from __future__ import annotations

import numpy as np
from dataclasses import replace
from fastpath.beyond.sky import N_STEPS, air_radiance
from fastpath.beyond.sky_light import SkyTable
from fastpath.beyond.sun_shadow import SunShadowMap
from scene import CameraSpec
from scene import Storm
from scene.camera import pixel_directions


def sky_oracle(storm: Storm, cam: CameraSpec, width: int, height: int, n_steps: int = N_STEPS,
               sun_ms=None, split: tuple[np.ndarray, np.ndarray] | None = None, table: SkyTable | None = None,
               shadow: SunShadowMap | None = None) -> np.ndarray:
    """(H, W, 3) radiance of the formula above at the pixel centres, W km⁻² sr⁻¹, float32 (:func:`air_radiance`
    from the eye; ``split``: (t̄, T_c), (H, W) each)."""
    d = pixel_directions(replace(cam, width=width, height=height))
    return air_radiance(storm, cam.position, d, n_steps, sun_ms, split, table, shadow).astype(np.float32)
