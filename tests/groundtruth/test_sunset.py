"""The sunset in the references (Fig. 6e,f): the sun's single scattering against the quadrature of the model,
and the equiangular integrator's sun, sky and bounded air against stock volpath through cloud and ground."""

import numpy as np
import pytest

import scene

from ..stats import assert_same_mean

SUNSET = {"atmosphere.bounded": True, "atmosphere.top": 8.0, "atmosphere.extent": 60.0,
          "atmosphere.sky_radiance": [0.02, 0.04, 0.08], "sun.enabled": True, "sun.elevation_deg": 10.0,
          "sun.azimuth_deg": 60.0, "air.haze_beta_550": 0.05, "camera.width": 16, "camera.height": 12,
          # the lightning is tested elsewhere; here it is dimmed so that the sun and the sky dominate
          "strokes.0.intensity": 1e-6}


def _footprint_sun(s, air, n=4):
    from scene.camera import directions_at
    from scene.quadrature import single_scattering_sun
    cam = s.camera
    j, i = np.meshgrid(np.arange(cam.height), np.arange(cam.width), indexing="ij")
    acc = 0.0
    for a in range(n):
        for b in range(n):
            acc = acc + single_scattering_sun(s, air, np.asarray(cam.position),
                                              directions_at(cam, i + (a + 0.5) / n, j + (b + 0.5) / n), 64)
    return acc / (n * n)


def test_sun_matches_quadrature(mitsuba_variant, tiny_scene):
    """Air only, no sky: the equiangular integrator's per-pixel mean against the sun's quadrature
    (:func:`scene.quadrature.single_scattering_sun`): the air box, the sun's direction and its reddening.

    Stock volpath is checked against this integrator through the cloud below instead: in air this thin
    (τ ≈ 0.1–1 along a ray) its free flights rarely scatter, and at 1024 spp its blue channel still spread
    over 0.14–1.9 × the quadrature per pixel, heavy-tailed (most pixels low), too wild for a per-pixel test."""
    from groundtruth.backend import use_variant
    from groundtruth.equiangular import equiangular_scene
    from groundtruth.mitsuba_scene import render_moments
    use_variant(mitsuba_variant)
    s = scene.with_overrides(tiny_scene, {**SUNSET, "cloud.generator": "none",
                                          "atmosphere.sky_radiance": [0.0, 0.0, 0.0]})
    storm = scene.build_storm(s)
    spp = 256
    scn, keep = equiangular_scene(storm, None, width=16, height=12, spp=spp, seed=3)
    m1, m2 = render_moments(scn, spp, 3)
    var = (m2 - m1 * m1) / (spp - 1)
    ref = _footprint_sun(s, storm.air)
    assert ref.min() > 0
    assert_same_mean(ref, m1, var, var_expected=(1e-3 * ref) ** 2)


@pytest.mark.parametrize("depth, over", [
    (2, {}),
    pytest.param(3, {"ground.enabled": True, "ground.albedo": [0.3, 0.2, 0.1], "ground.extent": 50.0,
                     "camera.look_at": [0.0, 0.0, 1.2]}, marks=pytest.mark.slow)],
    ids=["cloud-single", "cloud-ground-depth3"])
def test_sunset_matches_volpath(mitsuba_variant, tiny_scene, depth, over):
    """Sun, sky, bounded air, cloud (and ground) in the equiangular integrator against stock volpath: the
    sun's and the sky's next events, the sky seen through the air and the paths that leave it."""
    import mitsuba as mi

    from groundtruth.backend import use_variant
    from groundtruth.equiangular import equiangular_scene
    from groundtruth.mitsuba_scene import render_moments, storm_scene_dict
    from groundtruth.volume import sample_cloud
    use_variant(mitsuba_variant)
    storm = scene.build_storm(scene.with_overrides(tiny_scene, {**SUNSET, **over}))
    vol = sample_cloud(storm, 2)
    scn, keep = equiangular_scene(storm, vol, width=16, height=12, spp=1024, seed=1, max_depth=depth)
    a1, a2 = render_moments(scn, 1024, 1)
    b1, b2 = render_moments(mi.load_dict(storm_scene_dict(storm, vol, max_depth=depth, spp=8192, seed=2,
                                                          width=16, height=12)), 8192, 2)
    assert_same_mean(b1, a1, (a2 - a1 * a1) / 1023, (b2 - b1 * b1) / 8191)
    if over:  # the ground is in the image: it must have changed it
        no_ground = scene.build_storm(scene.with_overrides(tiny_scene, {**SUNSET, **over, "ground.enabled": False}))
        c_scn, keep2 = equiangular_scene(no_ground, sample_cloud(no_ground, 2), width=16, height=12, spp=256,
                                         seed=3, max_depth=depth)
        c1, _ = render_moments(c_scn, 256, 3)
        assert abs(c1.sum() - a1.sum()) > 0.05 * a1.sum()  # measured 0.33 (256 spp without the ground)
