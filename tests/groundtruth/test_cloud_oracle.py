"""Single scattering through the cloud: both integrators against a NumPy line-integral oracle (slow).

The oracle integrates Eq. 2 with the cloud's transmittance along the camera
ray and along every light path by midpoint quadrature of the same trilinear
grid the renderers use, averaged over a 5×5 grid in the pixel's footprint.
Air is removed so that only the cloud scatters.
"""

import numpy as np
import pytest

import scene
from scene.camera import directions_at
from scene.optics import phase_hg


def _oracle(storm, vol, x, y, n=1500, n_light=300):
    cam = storm.scene.camera
    kap, om, g = storm.cloud.kappa, storm.cloud.albedo[0], storm.cloud.g
    o = np.asarray(cam.position)
    d = directions_at(cam, np.array([x]), np.array([y]))[0]
    t0, t1 = (vol.lo - o) / d, (vol.hi - o) / d
    tn, tf = max(np.minimum(t0, t1).max(), 0.0), np.maximum(t0, t1).min()
    if tf <= tn:
        return 0.0
    dt = (tf - tn) / n
    pts = o + (tn + (np.arange(n) + 0.5) * dt)[:, None] * d
    rho = vol.interpolate(pts)
    tau_cam = kap * (np.cumsum(rho) - 0.5 * rho) * dt
    u = (np.arange(n_light) + 0.5) / n_light
    total = 0.0
    for xk, ik in zip(storm.sources.position, storm.sources.intensity[:, 0]):
        for i in np.flatnonzero(rho > 0):
            seg = xk - pts[i]
            r = np.linalg.norm(seg)
            tau_l = kap * vol.interpolate(pts[i] + u[:, None] * seg).mean() * r
            total += (np.exp(-tau_cam[i] - tau_l) * om * kap * rho[i] * phase_hg(seg @ d / r, g) * ik / r**2 * dt)
    return total


@pytest.mark.slow
def test_single_scattering_through_the_cloud_matches_the_oracle(mitsuba_variant, tiny_scene):
    import mitsuba as mi

    from groundtruth.backend import use_variant
    from groundtruth.equiangular import equiangular_scene
    from groundtruth.mitsuba_scene import render_moments, storm_scene_dict
    from groundtruth.volume import sample_cloud
    use_variant(mitsuba_variant)
    storm = scene.build_storm(scene.with_overrides(tiny_scene, {"camera.width": 16, "camera.height": 12,
                                                                "air.density": 0.0}))
    vol = sample_cloud(storm, 3)
    a1, a2 = render_moments(mi.load_dict(storm_scene_dict(storm, vol, max_depth=2, spp=16384, width=16,
                                                          height=12)), 16384, 3)
    scn, keep = equiangular_scene(storm, vol, max_depth=2, width=16, height=12, spp=8192)
    b1, b2 = render_moments(scn, 8192, 4)
    # Measured (CPU, llvm_ad_rgb): pixel (6, 6) volpath 2.81e-3 ± 0.10e-3, equiangular 2.87e-3 ± 0.39e-3,
    # oracle 2.92e-3; pixel (8, 0) 1.46e-4 ± 0.05e-4, 1.77e-4 ± 0.42e-4, 1.45e-4.
    for i, j in ((6, 6), (8, 0)):
        q = np.mean([_oracle(storm, vol, i + (a + 0.5) / 5, j + (b + 0.5) / 5) for a in range(5) for b in range(5)])
        assert q > 0
        for m1, m2, spp in ((a1, a2, 16384), (b1, b2, 8192)):
            sd = np.sqrt((m2[j, i, 0] - m1[j, i, 0] ** 2) / (spp - 1))
            assert abs(m1[j, i, 0] - q) < 4 * sd + 0.02 * q, (i, j, m1[j, i, 0], sd, q)
