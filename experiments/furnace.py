"""The white furnace: a closed, conservative scene under a uniform sky, where every direction at every point
must see exactly the sky's radiance.

The scene's air is bounded and scatters all it meets (Rayleigh and haze, albedo 1: the mixture phase), the
cloud inside it too (albedo 1, its HG lobe), and a white Lambertian ground spans the box's whole floor; the sky
(radiance L_sky) is all the light. Any radiance other than L_sky in a pixel is energy an estimator loses
or makes: a bias in its phase sampling, its tracking, its roulette or its next events. The point sources
are silenced (:data:`SILENT`; stock ``volpath`` gets none), so this checks what the point lights' paths
share with the sky's.
"""

from __future__ import annotations

import math
import time

import numpy as np

import scene

SILENT = 1e-12
"""The point sources' intensity in the furnace, W sr⁻¹: their selection needs a positive power, and their
light, about 1e-12 of the sky's in a pixel, is below every tolerance."""

SKY = (1.0, 1.0, 1.0)
"""The furnace's sky radiance, W km⁻² sr⁻¹ per channel."""


def furnace_scene(base: scene.Scene) -> scene.Scene:
    """``base`` made a white furnace: the air bounded by a box whose floor is a white ground, air and cloud of
    albedo 1, a uniform sky of :data:`SKY`, no sun."""
    lo = np.minimum(np.asarray(base.cloud.box_min), np.asarray(base.camera.position))
    hi = np.maximum(np.asarray(base.cloud.box_max), np.asarray(base.camera.position))
    extent = float(max(np.abs(lo[:2]).max(), np.abs(hi[:2]).max()) + 1.0)
    floor = float(min(lo[2], 0.0) - 0.5)
    bottom = floor - 0.5  # below the floor: a ground coplanar with the box's face would be missed by rounding
    return scene.with_overrides(base, {
        "air.haze_albedo": 1.0, "cloud.albedo": [1.0, 1.0, 1.0], "sun.enabled": False,
        "atmosphere.bounded": True, "atmosphere.extent": extent, "atmosphere.bottom": bottom,
        "atmosphere.top": float(hi[2] + 1.0), "atmosphere.sky_radiance": list(SKY),
        "ground.enabled": True, "ground.height": floor, "ground.extent": extent,
        "ground.albedo": [1.0, 1.0, 1.0]})


def render_furnace(storm, integrator: str, sampling: str, *, width: int, height: int, spp: int, passes: int,
                   seed: int = 0, rr_depth: int | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """(per-pass images (passes, H, W, 3), the pooled per-pixel variance of their mean, seconds) of the
    furnace rendered by ``integrator`` ('equiangular' with ``sampling``, or 'volpath'), every order;
    ``rr_depth`` (None: the integrator's own) where Russian roulette starts: past every walk's length it
    takes stock ``volpath``'s 0.95 survival cap out (every walk ends by leaving the box)."""
    import mitsuba as mi

    from groundtruth.mitsuba_scene import render_moments, storm_scene_dict
    from groundtruth.reference import merge_passes
    from groundtruth.volume import converged_cloud
    vol = converged_cloud(storm)[0] if storm.n_metaballs else None
    keep = None
    if integrator == "volpath":
        d = storm_scene_dict(storm, vol, scattering="multiple", width=width, height=height, spp=spp, seed=seed)
        if rr_depth is not None:
            d["integrator"]["nested"]["rr_depth"] = int(rr_depth)
        for k in [k for k in d if k.startswith("light")]:
            del d[k]
        mscene = mi.load_dict(d)
    else:
        from groundtruth.equiangular import equiangular_scene
        n = len(storm.sources.position)
        mscene, keep = equiangular_scene(storm, vol, scattering="multiple", width=width, height=height, spp=spp,
                                         seed=seed, sampling=sampling, lights_power=np.full((n, 3), SILENT),
                                         options={} if rr_depth is None else {"rr_depth": int(rr_depth)})
    t0 = time.perf_counter()
    imgs, m2s = [], []
    for p in range(passes):
        m1, m2 = render_moments(mscene, spp, seed * 1_000_003 + p)
        imgs.append(m1)
        m2s.append(m2)
    del keep
    _, var = merge_passes([spp] * passes, imgs, m2s)
    return np.stack(imgs), var, time.perf_counter() - t0


def summarise(images: np.ndarray, var: np.ndarray) -> dict:
    """The furnace's verdict: the image mean against L_sky (its standard error from the passes' spread, z),
    and the per-pixel z-scores' mean, spread and extreme."""
    sky = np.asarray(SKY)
    passes = images.shape[0]
    means = images.mean(axis=(1, 2)) / sky  # (passes, 3)
    ratio = means.mean(axis=0)
    se = means.std(axis=0, ddof=1) / math.sqrt(passes)
    z_pix = (images.mean(axis=0) - sky) / np.sqrt(np.maximum(var, 1e-30))
    return {"passes": passes, "ratio": ratio.tolist(), "ratio_se": se.tolist(), "z": ((ratio - 1.0) / se).tolist(),
            "pixel_z_mean": float(z_pix.mean()), "pixel_z_std": float(z_pix.std()),
            "pixel_z_max_abs": float(np.abs(z_pix).max()), "pixels": int(z_pix[..., 0].size)}
