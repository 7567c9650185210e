"""A point light in a homogeneous medium: the single-scattering reference equals the quadrature of Eq. 2."""

import numpy as np
import pytest

import scene
from scene.camera import directions_at, far_from_points
from scene.optics import air_optics
from scene.quadrature import single_scattering_point_lights

from ..stats import assert_same_mean

CAM = scene.CameraSpec(position=(0.0, -3.0, 0.0), look_at=(0.0, 0.0, 0.0), fov_deg=40.0, width=24, height=18)
LIGHT = np.array([[0.4, 0.5, 0.25]])
POWER = np.array([[1.0, 0.8, 0.6]])

PHASES = {
    "isotropic": scene.AirSpec(rayleigh=False, haze_beta_550=0.5, haze_g=0.0, haze_albedo=0.9),
    "rayleigh": scene.AirSpec(density=50.0, rayleigh=True, haze_beta_550=0.0),
    "hg": scene.AirSpec(rayleigh=False, haze_beta_550=0.5, haze_g=0.7, haze_albedo=0.9),
    "rayleigh+hg": scene.AirSpec(density=20.0, rayleigh=True, haze_beta_550=0.02, haze_g=0.6),
}


def footprint_quadrature(cam, air, lights, power, n=6):
    """Eq. 2 by quadrature, averaged over an n×n grid of points in each pixel (the box filter's footprint)."""
    acc = np.zeros((cam.height, cam.width, 3))
    j, i = np.meshgrid(np.arange(cam.height), np.arange(cam.width), indexing="ij")
    for a in range(n):
        for b in range(n):
            d = directions_at(cam, i + (a + 0.5) / n, j + (b + 0.5) / n)
            acc += single_scattering_point_lights(np.asarray(cam.position), d, lights, power, air)
    return acc / (n * n)


def away_from_lights(cam, lights, radius_px=2.0):
    return far_from_points(cam, lights, radius_px)


@pytest.mark.parametrize("phase", sorted(PHASES))
def test_single_scattering_matches_quadrature(mitsuba_variant, phase):
    import mitsuba as mi

    from groundtruth.backend import use_variant
    from groundtruth.mitsuba_scene import Lights, render_moments, scene_dict

    use_variant(mitsuba_variant)
    air = air_optics(PHASES[phase])
    spp = 4096
    mscene = mi.load_dict(scene_dict(CAM, air, Lights(LIGHT, POWER), scattering="single", spp=spp, seed=3))
    m1, m2 = render_moments(mscene, spp, 3)
    var = (m2 - m1 * m1) / (spp - 1)
    ref = footprint_quadrature(CAM, air, LIGHT, POWER)
    mask = away_from_lights(CAM, LIGHT)
    assert ref[mask].min() > 0
    # The footprint quadrature itself is accurate to ~1e-3 away from the light; add that as model variance.
    assert_same_mean(ref, m1, var, var_expected=(1e-3 * ref) ** 2, mask=mask)
