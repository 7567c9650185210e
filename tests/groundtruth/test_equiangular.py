"""The equiangular integrator: the quadrature of Eq. 2 (air), and agreement with stock volpath (cloud)."""

import numpy as np
import pytest

import scene

from ..stats import assert_same_mean
from .test_against_quadrature import CAM, LIGHT, PHASES, POWER, away_from_lights, footprint_quadrature


@pytest.mark.parametrize("phase", sorted(PHASES))
def test_single_scattering_matches_quadrature(mitsuba_variant, phase):
    from groundtruth.backend import use_variant
    from groundtruth.equiangular import equiangular_scene
    from groundtruth.mitsuba_scene import render_moments
    use_variant(mitsuba_variant)
    storm = scene.build_storm(scene.Scene(camera=CAM, air=PHASES[phase], cloud=scene.CloudSpec(generator="none")))
    spp = 256
    scn, keep = equiangular_scene(storm, None, width=CAM.width, height=CAM.height, spp=spp, seed=5,
                                  lights_pos=LIGHT, lights_power=POWER)
    m1, m2 = render_moments(scn, spp, 5)
    var = (m2 - m1 * m1) / (spp - 1)
    ref = footprint_quadrature(CAM, storm.air, LIGHT, POWER)
    mask = away_from_lights(CAM, LIGHT)
    assert_same_mean(ref, m1, var, var_expected=(1e-3 * ref) ** 2, mask=mask)
    # 16× fewer samples than the stock test, and still a few per cent per pixel.
    assert np.median(np.sqrt(var[mask]) / m1[mask]) < 0.08


def _cloud_render(tiny_scene, spp, seed, **kw):
    from groundtruth.equiangular import equiangular_scene
    from groundtruth.mitsuba_scene import render_moments
    from groundtruth.volume import sample_cloud
    storm = scene.build_storm(scene.with_overrides(tiny_scene, {"camera.width": 16, "camera.height": 12}))
    scn, keep = equiangular_scene(storm, sample_cloud(storm, 2), width=16, height=12, spp=spp, seed=seed, **kw)
    m1, m2 = render_moments(scn, spp, seed)
    return m1, (m2 - m1 * m1) / (spp - 1)


@pytest.mark.parametrize("options", [{"p_equiangular": 1.0}, {"p_equiangular": 0.0}, {"light_defensive": 1.0},
                                     {"light_table": 4, "n_theta": 4}],
                         ids=["A-only", "B-only", "intensity-lights", "table-lights"])
def test_each_strategy_is_unbiased_through_the_cloud(mitsuba_variant, tiny_scene, options):
    """Strategy A alone (light by the ray, θ from the angle table), B alone (tabulated free flight, light by
    1/r² at the point), and the other light choices give the default mixture's image through cloud and air:
    each density is a full density of (k, t) on its own, so any error in one shows here."""
    from groundtruth.backend import use_variant
    use_variant(mitsuba_variant)
    ref, var_ref = _cloud_render(tiny_scene, 1024, 3)
    test, var = _cloud_render(tiny_scene, 1024, 4, options=options)
    assert_same_mean(ref, test, var, var_ref)


def test_product_sampling_agrees_with_the_first_estimator(mitsuba_variant, tiny_scene):
    """The product sampler against the first one (light ∝ intensity, equiangular MIS exponential)."""
    from groundtruth.backend import use_variant
    use_variant(mitsuba_variant)
    ref, var_ref = _cloud_render(tiny_scene, 2048, 5, sampling="kulla")
    test, var = _cloud_render(tiny_scene, 1024, 6)
    assert_same_mean(ref, test, var, var_ref)


MEDIA = {"air": {"cloud.generator": "none"}, "cloud": {"air.density": 0.0}, "both": {}}


def volpath_finite(storm, width, height):
    """The pixels where stock volpath's estimate has a finite variance: more than 2 px from every source.

    Where a source lies in a pixel's footprint, volpath's 1/r² next-event weight has an infinite variance
    (∫ dA / h³ over the footprint): its sample mean then falls short of the truth and its sample variance
    understates the error, so no test against it is meaningful there (measured on tiny, air only, 16×12:
    the whole image 2 % below both equiangular estimators, global z 4.3; these pixels: 0.3 %, z 2.3)."""
    from dataclasses import replace

    from scene.camera import far_from_points
    return far_from_points(replace(storm.scene.camera, width=width, height=height), storm.sources.position, 2.0)


@pytest.mark.slow
@pytest.mark.parametrize("depth", [2, -1], ids=["single", "multiple"])
@pytest.mark.parametrize("media", sorted(MEDIA))
def test_agrees_with_volpath_per_medium(mitsuba_variant, tiny_scene, media, depth):
    """Air only, cloud only (no air) and both, single and multiple scattering, per pixel against volpath
    (16×12; volpath 16384 spp, equiangular 2048)."""
    import mitsuba as mi

    from groundtruth.backend import use_variant
    from groundtruth.equiangular import equiangular_scene
    from groundtruth.mitsuba_scene import render_moments, storm_scene_dict
    from groundtruth.volume import sample_cloud
    use_variant(mitsuba_variant)
    s = scene.with_overrides(tiny_scene, {"camera.width": 16, "camera.height": 12, **MEDIA[media]})
    storm = scene.build_storm(s)
    vol = sample_cloud(storm, 3) if storm.n_metaballs else None
    a1, a2 = render_moments(mi.load_dict(storm_scene_dict(storm, vol, max_depth=depth, spp=16384, width=16,
                                                          height=12, seed=1)), 16384, 1)
    scn, keep = equiangular_scene(storm, vol, max_depth=depth, width=16, height=12, spp=2048, seed=2)
    b1, b2 = render_moments(scn, 2048, 2)
    assert b1.sum() > 0
    assert_same_mean(a1, b1, (b2 - b1 * b1) / 2047, (a2 - a1 * a1) / 16383, mask=volpath_finite(storm, 16, 12))


@pytest.mark.slow
@pytest.mark.parametrize("depth", [2, 3, -1])
def test_agrees_with_volpath_through_the_cloud(mitsuba_variant, tiny_scene, depth):
    """Single, double and all orders of scattering through cloud and air. Measured at 24×18 (CPU): volpath /
    equiangular image sums 0.979 (z −2.1), 0.970 (z −2.8), 0.973 (z −0.9) for depths 2, 3, −1; the earlier
    9–16 % all-orders gap of the first estimator is gone within the ~3.5 % error bars."""
    import mitsuba as mi

    from groundtruth.backend import use_variant
    from groundtruth.equiangular import equiangular_scene
    from groundtruth.mitsuba_scene import render_moments, storm_scene_dict
    from groundtruth.volume import sample_cloud
    use_variant(mitsuba_variant)
    storm = scene.build_storm(scene.with_overrides(tiny_scene, {"camera.width": 24, "camera.height": 18}))
    vol = sample_cloud(storm, 3)
    a1, a2 = render_moments(mi.load_dict(storm_scene_dict(storm, vol, max_depth=depth, spp=8192, width=24,
                                                          height=18, seed=1)), 8192, 1)
    spp = 2048 if depth < 0 else 1024
    scn, keep = equiangular_scene(storm, vol, max_depth=depth, width=24, height=18, spp=spp, seed=2)
    b1, b2 = render_moments(scn, spp, 2)
    assert_same_mean(a1, b1, (b2 - b1 * b1) / (spp - 1), (a2 - a1 * a1) / 8191, mask=volpath_finite(storm, 24, 18))


@pytest.mark.parametrize("depth", [2, 3])
def test_ground_agrees_with_volpath(mitsuba_variant, tiny_scene, depth):
    """The Lambertian ground (Fig. 7's terrain) in both integrators, the air alone: the camera sees it lit
    (depth 2: its direct light) and lighting the air (depth 3). Measured: image sums within 0.7 %."""
    import mitsuba as mi

    from groundtruth.backend import use_variant
    from groundtruth.equiangular import equiangular_scene
    from groundtruth.mitsuba_scene import render_moments, storm_scene_dict
    use_variant(mitsuba_variant)
    s = scene.with_overrides(tiny_scene, {"camera.width": 16, "camera.height": 12, "ground.enabled": True,
                                          "ground.albedo": [0.3, 0.2, 0.1], "camera.look_at": [0.0, 0.0, 0.3],
                                          "cloud.generator": "none"})
    storm = scene.build_storm(s)
    a1, a2 = render_moments(mi.load_dict(storm_scene_dict(storm, None, max_depth=depth, spp=16384, width=16,
                                                          height=12, seed=1)), 16384, 1)
    scn, keep = equiangular_scene(storm, None, max_depth=depth, width=16, height=12, spp=1024, seed=2)
    b1, b2 = render_moments(scn, 1024, 2)
    # the ground is seen: the lower third differs from the same scene without it by many standard errors
    # (darker here: the ground ends the rays whose air would glow beyond it)
    bare, kb = equiangular_scene(scene.build_storm(scene.with_overrides(s, {"ground.enabled": False})), None,
                                 max_depth=depth, width=16, height=12, spp=1024, seed=3)
    c1, c2 = render_moments(bare, 1024, 3)
    rows = slice(8, 12)
    diff = b1[rows].sum() - c1[rows].sum()
    assert abs(diff) > 10 * np.sqrt(((b2 - b1 * b1)[rows].sum() + (c2 - c1 * c1)[rows].sum()) / 1023)
    assert_same_mean(a1, b1, (b2 - b1 * b1) / 1023, (a2 - a1 * a1) / 16383, mask=volpath_finite(storm, 16, 12))
