"""The density-independent (whole-ray) glow table against the uncut quadrature of Eq. 2, and its GL pass."""

import numpy as np
import pytest

import scene
from fastpath.glow import render_glow_sun
from fastpath.glow_sun import build_sun_table, fit_phase, sun_lookup
from scene.camera import far_from_points, pixel_directions
from scene.optics import air_optics
from scene.quadrature import single_scattering_point_lights


AIRS = {
    "isotropic": (scene.AirSpec(rayleigh=False, haze_g=0.0, haze_beta_550=0.4), 0, 5e-4),
    "rayleigh": (scene.AirSpec(density=30.0, haze_beta_550=0.0), 2, 1e-3),
    # Henyey–Greenstein g = 0.7 is only approximated by the degree-12 polynomial phase: measured
    # max 0.6 %, mean 0.1 % on this scene (K = 10 gave 1.5 % max).
    "hg": (scene.AirSpec(rayleigh=True, haze_beta_550=0.3, haze_g=0.7), 12, 1e-2),
}


def _storm(air):
    s = scene.Scene(camera=scene.CameraSpec(position=(0.0, -2.0, 1.2), look_at=(0.0, 0.0, 1.0), fov_deg=60.0,
                                            width=40, height=30),
                    air=air, cloud=scene.CloudSpec(generator="none"),
                    strokes=(scene.StrokeSpec(start=(0.0, 0.0, 2.0), target=(0.3, 0.2, 0.0), seed=2,
                                              segment_length=0.2),),
                    sources=scene.SourcesSpec(count=8))
    return scene.build_storm(s)


@pytest.mark.parametrize("name", sorted(AIRS))
def test_whole_ray_glow_matches_uncut_quadrature(name):
    air_spec, K, tol = AIRS[name]
    storm = _storm(air_spec)
    cam, src = storm.scene.camera, storm.sources
    d, o = pixel_directions(cam), np.asarray(cam.position)
    ref = single_scattering_point_lights(o, d, src.position, src.intensity, storm.air)
    got = sun_lookup(build_sun_table(storm.air, K, 128, 128), o, d, src.position, src.intensity)
    m = far_from_points(cam, src.position, 1.0)
    rel = np.abs(got - ref)[m] / ref[m]
    assert rel.max() < tol, rel.max()


def test_phase_fit_is_exact_for_polynomial_phases():
    air = air_optics(scene.AirSpec(density=30.0, haze_beta_550=0.0))
    c = fit_phase(air, 2)
    mu = np.linspace(-1, 1, 11)
    np.testing.assert_allclose(np.polynomial.polynomial.polyval(mu, c.T).T, air.scattering_phase(mu), rtol=1e-10)


def test_gl_pass_equals_its_numpy_oracle(gl_ctx, tiny_storm):
    cam, src = tiny_storm.scene.camera, tiny_storm.sources
    tab = build_sun_table(tiny_storm.air, 6, 64, 64)
    got = render_glow_sun(gl_ctx, tab, cam, src.position, src.intensity, cam.width, cam.height)
    want = sun_lookup(tab, np.asarray(cam.position), pixel_directions(cam), src.position, src.intensity)
    np.testing.assert_allclose(got, want, rtol=1e-4)
