"""The density-independent (whole-ray) glow table against the uncut quadrature of Eq. 2, and its GL pass."""

import numpy as np
import pytest

import scene
from fastpath.paper.glow import render_glow_sun
from fastpath.beyond.glow_sun import G_MAX, MAX_XI_NODES, build_sun_table, fit_phase, sun_lookup, xi_nodes
from scene.camera import far_from_points, pixel_directions
from scene.optics import air_optics
from scene.quadrature import single_scattering_point_lights


AIRS = {  # (air, the Rayleigh polynomial's degree K, the bound on the per-pixel relative error)
    "isotropic": (scene.AirSpec(rayleigh=False, haze_g=0.0, haze_beta_550=0.4), 0, 5e-4),
    "rayleigh": (scene.AirSpec(density=30.0, haze_beta_550=0.0), 2, 1e-3),
    "hg": (scene.AirSpec(rayleigh=True, haze_beta_550=0.3, haze_g=0.7), 2, 2e-3),  # measured 1.0e-3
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


def _haze_storm(g: float):
    """Issue #27's scene: one stroke 4 km from the camera in haze of β = 0.5 km⁻¹, no cloud, 24×18."""
    s = scene.Scene(camera=scene.CameraSpec(position=(0.0, -4.0, 1.0), look_at=(0.0, 0.0, 2.4), width=24, height=18),
                    air=scene.AirSpec(haze_beta_550=0.5, haze_g=g), cloud=scene.CloudSpec(generator="none"),
                    strokes=(scene.StrokeSpec(start=(0.2, 0.0, 2.2), target=(0.6, -0.3, 0.0), seed=1,
                                              segment_length=0.2),),
                    sources=scene.SourcesSpec(count=10))
    return scene.build_storm(s)


@pytest.mark.parametrize("g", [-G_MAX, pytest.param(-0.95, marks=pytest.mark.slow),
                               pytest.param(0.95, marks=pytest.mark.slow), G_MAX])
def test_whole_ray_glow_is_exact_in_the_phase_up_to_the_supported_g(g):
    """The haze's lobe as its own layer: at the edges of the supported range the glow matches a fine
    quadrature of Eq. 2 (a polynomial phase cannot follow such a lobe)."""
    storm = _haze_storm(g)
    cam, src = storm.scene.camera, storm.sources
    d, o = pixel_directions(cam), np.asarray(cam.position)
    ref = single_scattering_point_lights(o, d, src.position, src.intensity, storm.air, n_nodes=2048)
    got = sun_lookup(build_sun_table(storm.air), o, d, src.position, src.intensity)
    m = far_from_points(cam, src.position, 3.0)
    rel = np.abs(got - ref)[m] / ref[m]
    assert rel.mean() < 1e-3 and rel.max() < 5e-3, (rel.mean(), rel.max())  # measured ≤ 2e-4 and 2.3e-3
    assert abs(got[m].sum() / ref[m].sum() - 1) < 2e-3


def test_a_sharper_lobe_than_supported_is_refused_by_name():
    with pytest.raises(scene.SceneError, match=r"air\.haze_g.*sun2005"):
        build_sun_table(_haze_storm(0.5 * (1 + G_MAX)).air)
    assert build_sun_table(_haze_storm(0.0).air).G.shape[0] == 4  # three Rayleigh layers and the lobe


def test_xi_nodes_follow_the_lobe():
    assert xi_nodes(0.0) == 128 and xi_nodes(0.95) > 3 * xi_nodes(0.7) and xi_nodes(G_MAX) == MAX_XI_NODES


def test_phase_fit_is_exact_for_polynomial_phases():
    air = air_optics(scene.AirSpec(density=30.0, haze_beta_550=0.0))
    c = fit_phase(air, 2)
    mu = np.linspace(-1, 1, 11)
    np.testing.assert_allclose(np.polynomial.polynomial.polyval(mu, c.T).T, air.scattering_phase(mu), rtol=1e-10)


@pytest.mark.parametrize("g", [0.7, 0.99])
def test_gl_pass_equals_its_numpy_oracle(gl_ctx, tiny_storm, g):
    """At g = 0.99 the table stacks 4 × 2515 rows of ξ in one texture."""
    storm = scene.build_storm(scene.with_overrides(tiny_storm.scene, {"air.haze_g": g}))
    cam, src = storm.scene.camera, storm.sources
    tab = build_sun_table(storm.air, 2, 64)
    got = render_glow_sun(gl_ctx, tab, cam, src.position, src.intensity, cam.width, cam.height)
    want = sun_lookup(tab, np.asarray(cam.position), pixel_directions(cam), src.position, src.intensity)
    np.testing.assert_allclose(got, want, rtol=1e-4)
