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


@pytest.mark.slow
@pytest.mark.parametrize("depth", [2, 3])
def test_agrees_with_volpath_through_the_cloud(mitsuba_variant, tiny_scene, depth):
    """Single and double scattering through cloud and air (all orders, max_depth −1, are not checked yet:
    at 4096 / 256 spp they differed by 9–16 % with a global z of 6.3, unresolved, issue #4)."""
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
    scn, keep = equiangular_scene(storm, vol, max_depth=depth, width=24, height=18, spp=1024, seed=2)
    b1, b2 = render_moments(scn, 1024, 2)
    assert_same_mean(a1, b1, (b2 - b1 * b1) / 1023, (a2 - a1 * a1) / 8191)
