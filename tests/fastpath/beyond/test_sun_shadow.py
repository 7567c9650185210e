"""The cloud's shadow on the sunlit air (fastpath.beyond.sun_shadow): the deep shadow map against the closed-form line
integrals of the metaball field, and the sky pass that reads it against its NumPy oracle."""

import numpy as np
import pytest

import scene

from .test_sky import SUNSET


@pytest.fixture(scope="module")
def sunset_storm(tiny_scene):
    return scene.build_storm(scene.with_overrides(tiny_scene, SUNSET))


def test_the_map_holds_the_optical_depth_toward_the_sun(sunset_storm):
    """τ_c(x) from the map against Eq. (10)'s exact line integral from x to the cloud's bounds along ω_s
    (:func:`scene.field.line_integral`), at random points of the cloud's box."""
    from fastpath.beyond.sun_shadow import sun_shadow_map
    from fastpath.beyond.sunlight import ray_ends
    from scene.field import line_integral
    st = sunset_storm
    m = sun_shadow_map(st)
    np.testing.assert_allclose(m.axes @ m.axes.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(m.axes[2], -np.asarray(st.scene.sun.direction()), atol=1e-12)
    lo, hi = st.field.bounds()
    x = lo + np.random.default_rng(1).random((1500, 3)) * (hi - lo)
    c, q = st.field.centres()
    exact = st.cloud.kappa * line_integral(x, ray_ends(st, x, np.asarray(st.scene.sun.direction())), c, q,
                                           st.field.radius)
    assert (exact > 0.1).mean() > 0.1  # measured 0.20: the points see the cloud between them and the sun
    dT = np.abs(np.exp(-exact) - m.transmittance(x))
    # tiny's lattice is coarse (0.25 km, R = 0.375 km: h = 0.1875 km); fig6e's map (h = 0.075 km) is finer
    assert dT.mean() < 0.02 and np.percentile(dT, 95) < 0.12  # measured 0.012, 0.075
    # and by the map's refinement: the error falls with the node spacing
    fine = sun_shadow_map(st, h=0.5 * m.h)
    assert np.abs(np.exp(-exact) - fine.transmittance(x)).mean() < 0.6 * dT.mean()  # measured 0.27


def test_the_map_casts_no_shadow_on_the_sun_side_nor_beside_the_cloud(sunset_storm):
    from fastpath.beyond.sun_shadow import sun_shadow_map
    m = sun_shadow_map(sunset_storm)
    lo, hi = sunset_storm.field.bounds()
    centre = 0.5 * (lo + hi)
    w = np.asarray(sunset_storm.scene.sun.direction())
    assert m.lookup(centre + 50.0 * w) == 0.0                      # between the cloud and the sun
    assert m.lookup(centre + 50.0 * m.axes[0]) == 0.0              # beside it, across the light
    far = m.lookup(centre - 50.0 * w)                              # in its shadow, past the map's far end
    assert far > 1.0 and far == pytest.approx(m.lookup(centre - 20.0 * w))


def test_the_map_refuses_bad_input(tiny_storm, sunset_storm):
    from fastpath.beyond.sun_shadow import sun_shadow_map
    with pytest.raises(ValueError, match="sun.enabled"):
        sun_shadow_map(tiny_storm)
    with pytest.raises(ValueError, match=r"h = 0.0: must be > 0 km"):
        sun_shadow_map(sunset_storm, h=0.0)
    with pytest.raises(ValueError, match="more than"):
        sun_shadow_map(sunset_storm, h=1e-3)


def test_sky_pass_with_the_shadow_matches_its_oracle(gl_ctx, tiny_scene):
    """The GL pass samples the map as a trilinear 3D texture; the oracle interpolates the same nodes in float64.
    The shadowed air is darker, and nowhere brighter."""
    from fastpath.beyond.sky import render_sky
    from fastpath.oracles.sky import sky_oracle
    from fastpath.beyond.sun_shadow import sun_shadow_map
    # the camera looks across the cloud's shadow: the sun behind it, low
    over = {**SUNSET, "sun.azimuth_deg": 90.0, "camera.look_at": [0.0, 0.0, 0.8]}
    st = scene.build_storm(scene.with_overrides(tiny_scene, over))
    m = sun_shadow_map(st)
    cam = st.scene.camera
    gl = render_sky(gl_ctx, st, cam, 40, 30, shadow=m)
    ref = sky_oracle(st, cam, 40, 30, shadow=m)
    lit = sky_oracle(st, cam, 40, 30)
    assert np.all(ref <= lit * (1 + 1e-6)) and np.mean(ref < 0.99 * lit) > 0.05  # measured 0.079
    # texture filtering in float32 (weights and coordinates) against float64
    assert np.max(np.abs(gl - ref) / ref) < 1e-4  # measured 2.9e-6


def test_the_renderer_makes_the_sky_inputs_once_per_storm(gl_ctx, sunset_storm, tiny_scene):
    from fastpath.renderer import FastRenderer
    r = FastRenderer(ctx=gl_ctx)
    table, shadow = r.sky_inputs(sunset_storm)
    assert shadow is not None and shadow.tau.max() > 1.0
    again = r.sky_inputs(sunset_storm)
    assert again[0] is table and again[1] is shadow   # cached, not rebuilt
    clear = scene.build_storm(scene.with_overrides(tiny_scene, {**SUNSET, "cloud.generator": "none"}))
    assert r.sky_inputs(clear)[1] is None        # no cloud, no shadow
