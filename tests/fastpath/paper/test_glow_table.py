"""The glow table (Eq. 5) against adaptive quadrature, and its lookup against direct quadrature of Eq. 2."""

import math

import numpy as np
import pytest
from scipy import integrate

import scene
from fastpath.paper.glow_table import build_table, glow_lookup
from scene.camera import far_from_points, pixel_directions
from scene.optics import air_optics
from scene.quadrature import single_scattering_point_lights

AIR = air_optics(scene.AirSpec(density=1.0, haze_beta_550=0.4, haze_g=0.7))
T = 1.5


def eq5(u_eye, v, c):
    """v · I_l by adaptive quadrature of Eq. 5 in u (channel c)."""
    def f(u):
        s = math.hypot(u, v)
        return (AIR.scattering_phase(-u / s)[c] * math.exp(-AIR.sigma_t[c] * (s + u - u_eye)) / (s * s))
    val, _ = integrate.quad(f, u_eye, T, points=[0.0] if u_eye < 0 < T else None, epsabs=0, epsrel=1e-10,
                            limit=500)
    return v * val


@pytest.mark.parametrize("spacing", ["uniform", "quadratic", "geometric"])
def test_table_nodes_match_adaptive_quadrature_of_eq5(spacing):
    tab = build_table(AIR, T, 17, 9, spacing)
    u, v = tab.u_nodes(), tab.v_nodes()
    J = tab.plain()
    for j in range(1, tab.n_v):
        for i in range(0, tab.n_u, 3):
            for c in range(3):
                assert J[j, i, c] == pytest.approx(eq5(u[i], v[j], c), rel=1e-7, abs=1e-12)
    d = np.hypot(u[None, :], v[:, None])
    np.testing.assert_allclose(tab.J, J * np.exp(d[..., None] * AIR.sigma_t), rtol=1e-12)  # what is stored


def test_v_zero_row_is_the_small_v_limit():
    tab = build_table(AIR, T, 33, 9)
    u = tab.u_nodes()
    J = tab.plain()
    for c in range(3):
        limit, _ = integrate.quad(lambda th: AIR.scattering_phase(-math.sin(th))[c], -math.pi / 2, math.pi / 2)
        for i in (0, 5, 12, 15):  # u < 0: the ray meets the source after the eye
            assert J[0, i, c] == pytest.approx(math.exp(AIR.sigma_t[c] * u[i]) * limit, rel=1e-9)
    assert np.all(J[0, u > 0] == 0)
    # Continuity: J at a tiny v approaches the v = 0 row.
    fine = build_table(AIR, T, 33, 4097, "quadratic")
    assert fine.v_nodes()[1] < 1e-6
    np.testing.assert_allclose(fine.plain()[1, u < -0.1], fine.plain()[0, u < -0.1], rtol=1e-4)


def _scene(n_sources=10, width=48, height=36):
    s = scene.Scene(camera=scene.CameraSpec(position=(0.0, -2.0, 1.2), look_at=(0.0, 0.0, 1.0), fov_deg=60.0,
                                            width=width, height=height),
                    air=scene.AirSpec(density=1.0, haze_beta_550=0.4, haze_g=0.7),
                    cloud=scene.CloudSpec(generator="none"),
                    strokes=(scene.StrokeSpec(start=(0.0, 0.0, 2.0), target=(0.3, 0.2, 0.0), seed=2,
                                              segment_length=0.2),),
                    sources=scene.SourcesSpec(count=n_sources))
    return scene.build_storm(s)


@pytest.mark.parametrize("spacing", ["uniform", "quadratic", "geometric"])
def test_lookup_matches_direct_quadrature_within_half_a_percent(spacing):
    storm = _scene()
    cam = storm.scene.camera
    d = pixel_directions(cam)
    o = np.asarray(cam.position)
    tab = build_table(storm.air, T, 128, 128, spacing)
    got = glow_lookup(tab, o, d, storm.sources.position, storm.sources.intensity)
    want = single_scattering_point_lights(o, d, storm.sources.position, storm.sources.intensity, storm.air,
                                          truncation=T)
    mask = far_from_points(cam, storm.sources.position, 1.0) & (want > 0).all(axis=-1)
    rel = np.abs(got - want)[mask] / want[mask]
    assert mask.sum() > 0.5 * mask.size
    assert rel.max() < 5e-3, rel.max()


def test_truncation_is_what_separates_the_table_from_the_uncut_integral():
    storm = _scene(n_sources=4, width=16, height=12)
    cam = storm.scene.camera
    d, o = pixel_directions(cam), np.asarray(cam.position)
    src = storm.sources
    uncut = single_scattering_point_lights(o, d, src.position, src.intensity, storm.air)
    huge = single_scattering_point_lights(o, d, src.position, src.intensity, storm.air, truncation=1e5)
    cut = single_scattering_point_lights(o, d, src.position, src.intensity, storm.air, truncation=T)
    np.testing.assert_allclose(huge, uncut, rtol=1e-9)
    assert np.all(cut <= uncut * (1 + 1e-12)) and cut.sum() < uncut.sum()


def _haze(beta: float, density: float = 1.0) -> scene.Storm:
    """Issue #27's cloud-free scene: one stroke 4 km from the camera, T = 15 km, 32×24."""
    s = scene.Scene(camera=scene.CameraSpec(position=(0.0, -4.0, 1.0), look_at=(0.0, 0.0, 2.4), width=32, height=24),
                    air=scene.AirSpec(haze_beta_550=beta, density=density), cloud=scene.CloudSpec(generator="none"),
                    strokes=(scene.StrokeSpec(start=(0.2, 0.0, 2.2), target=(0.6, -0.3, 0.0), seed=1,
                                              segment_length=0.2),),
                    sources=scene.SourcesSpec(count=10), fastpath=scene.FastpathSettings(truncation=15.0))
    return scene.build_storm(s)


@pytest.mark.parametrize("beta,density,spacing,bound", [
    (2.0, 1.0, "uniform", 3e-3),      # measured 1.7e-3 (plain J: 2.4e-2)
    (100.0, 1.0, "uniform", 8e-3),    # σ_t ≈ 100 km⁻¹; measured 6.4e-3
    (100.0, 1.0, "quadratic", 3e-3),  # measured 1.8e-3
    (100.0, 1.0, "geometric", 3e-3),  # measured 2.2e-3
    (0.0, 1.0, "uniform", 3e-4),      # clear Rayleigh air
])
def test_the_table_follows_dense_air(beta, density, spacing, bound):
    """J e^{σ_t d} is what is interpolated: in haze whose mean free path is a fraction of the node spacing the
    lookup still matches the truncated quadrature of Eq. 5, per pixel and over the image."""
    storm = _haze(beta, density)
    cam, src, T = storm.scene.camera, storm.sources, storm.scene.fastpath.truncation
    d, o = pixel_directions(cam), np.asarray(cam.position)
    ref = single_scattering_point_lights(o, d, src.position, src.intensity, storm.air, truncation=T)
    got = glow_lookup(build_table(storm.air, T, 128, 128, spacing), o, d, src.position, src.intensity)
    m = far_from_points(cam, src.position, 3.0)
    rel = got[m] / ref[m] - 1.0
    assert np.all(np.isfinite(got))
    assert np.abs(rel).mean(axis=0).max() < bound and np.abs(got[m].sum(0) / ref[m].sum(0) - 1).max() < bound


def test_auto_spacing_is_the_papers_unless_the_window_is_thick():
    from fastpath.paper.glow_table import OPTICALLY_THICK, resolve_spacing
    thin, thick = _haze(0.3).air, _haze(100.0).air
    assert resolve_spacing("auto", thin, 15.0) == "uniform"        # σ_t T ≈ 6: every preset's regime
    assert resolve_spacing("auto", thick, 15.0) == "geometric"     # σ_t T ≈ 1800
    assert max(thin.sigma_t) * 15.0 < OPTICALLY_THICK < max(thick.sigma_t) * 15.0
    assert resolve_spacing("uniform", thick, 15.0) == "uniform"


@pytest.mark.parametrize("beta,bound", [(0.3, 2e-3), (100.0, 5e-3)])  # measured 5e-4 and 2.8e-3 (uniform: 1.8 %, 16 %)
def test_geometric_nodes_follow_an_eye_near_the_source(beta, bound):
    """A camera 0.5 km from the stroke with T = 15 km: a uniform node step (0.24 km in u) is half the eye's
    distance; the geometric step is proportional to it."""
    s = _haze(beta).scene
    storm = scene.build_storm(scene.with_overrides(s, {"camera.position": [0.0, -0.5, 1.0]}))
    cam, src, T = storm.scene.camera, storm.sources, storm.scene.fastpath.truncation
    d, o = pixel_directions(cam), np.asarray(cam.position)
    ref = single_scattering_point_lights(o, d, src.position, src.intensity, storm.air, truncation=T)
    got = glow_lookup(build_table(storm.air, T, 128, 128, "geometric"), o, d, src.position, src.intensity)
    m = far_from_points(cam, src.position, 3.0)
    rel = got[m] / ref[m] - 1.0
    assert np.abs(rel).mean(axis=0).max() < bound and np.abs(got[m].sum(0) / ref[m].sum(0) - 1).max() < bound


def test_geometric_nodes_and_coordinates_agree():
    tab = build_table(AIR, T, 33, 17, "geometric")
    u, v = tab.u_nodes(), tab.v_nodes()
    assert u[0] == -T and u[-1] == pytest.approx(T) and u[16] == 0.0 and v[0] == 0.0
    fu, fv = tab.coords(u[None, :], v[:, None])
    np.testing.assert_allclose(fu, np.broadcast_to(np.arange(33), fu.shape), atol=1e-9)
    np.testing.assert_allclose(fv, np.broadcast_to(np.arange(17)[:, None], fv.shape), atol=1e-9)
