"""The sunset in the fast path: the sky pass and the sun's light on the metaballs against their NumPy oracles,
and the oracle against the quadrature of the model (Fig. 6e,f)."""

import numpy as np
import pytest

import scene

SUNSET = {"atmosphere.bounded": True, "atmosphere.top": 12.0, "atmosphere.extent": 300.0,
          "atmosphere.sky_radiance": [0.01, 0.02, 0.04], "sun.enabled": True, "sun.elevation_deg": 4.0,
          "sun.azimuth_deg": 200.0, "air.haze_beta_550": 0.01, "camera.width": 40, "camera.height": 30}


@pytest.fixture(scope="module")
def sunset_storm(tiny_scene):
    return scene.build_storm(scene.with_overrides(tiny_scene, SUNSET))


@pytest.mark.parametrize("ground", [False, True])
def test_sky_pass_matches_oracle(gl_ctx, tiny_scene, ground):
    from fastpath.beyond.sky import render_sky
    from fastpath.oracles.sky import sky_oracle
    over = {**SUNSET, "ground.enabled": ground, "camera.look_at": [0.0, 0.0, 0.8]}
    st = scene.build_storm(scene.with_overrides(tiny_scene, over))
    cam = st.scene.camera
    gl = render_sky(gl_ctx, st, cam, 40, 30)
    ref = sky_oracle(st, cam, 40, 30)
    assert ref.min() > 0
    assert np.max(np.abs(gl - ref) / ref) < 1e-5  # measured 9.4e-7: float32 against float64 over 64 steps


def test_sky_oracle_converges_to_the_quadrature(tiny_scene):
    """Without a sky the pass is the sun's single scattering, whose quadrature (split where the sun's exit
    face changes) is exact for the model: 64 midpoint steps are within 0.5 %."""
    from fastpath.oracles.sky import sky_oracle
    from scene.camera import pixel_directions
    from scene.quadrature import single_scattering_sun
    s = scene.with_overrides(tiny_scene, {**SUNSET, "atmosphere.sky_radiance": [0.0, 0.0, 0.0],
                                          "camera.width": 24, "camera.height": 16})
    st = scene.build_storm(s)
    q = single_scattering_sun(s, st.air, np.asarray(s.camera.position), pixel_directions(s.camera))
    assert np.max(np.abs(sky_oracle(st, s.camera, 24, 16) / q - 1)) < 5e-3  # measured 1.0e-3 (1.3e-3 on fig6e)
    assert np.max(np.abs(sky_oracle(st, s.camera, 24, 16, n_steps=1024) / q - 1)) < 1e-4  # measured 4.0e-6


def test_sun_sky_depths_match_oracle(gl_ctx, sunset_storm):
    from fastpath.renderer import FastRenderer
    from fastpath.beyond.sunlight import sun_sky_depths
    from fastpath.oracles.sunlight import sun_sky_depth_oracle
    r = FastRenderer(ctx=gl_ctx)
    march, _ = r.kernel(sunset_storm, "raymarch")
    c = r.octree(sunset_storm)[0].leaves.centres
    pick = np.random.default_rng(0).choice(len(c), 40, replace=False)
    gl = sun_sky_depths(sunset_storm, c[pick], march.optical_depth_pairs)
    ref = sun_sky_depth_oracle(sunset_storm, c[pick])
    assert ref.max() > 1.0  # the rays cross the cloud
    # the kernel's own error, as for the point sources (test_cloud_gl): trilinear interpolation flattens
    # metaballs sampled at 3 texels per radius; it stops marching at τ = 25 (a transmittance of 1e-11)
    dT = np.abs(np.exp(-gl) - np.exp(-ref))
    assert dT.mean() < 3e-3 and dT.max() < 0.15  # measured 1.2e-3, 0.040
    thin = ref < 20.0
    assert np.abs(gl[thin] - ref[thin]).mean() < 0.05 * ref[thin].mean()  # measured 2.0 %
    assert np.all(gl[~thin] > 15.0)


def test_sun_source_term_formula(sunset_storm):
    """S_j^sun + S_j^sky against the formula written out for one metaball."""
    from scene.atmosphere import exit_distance
    from scene.optics import phase_hg
    from fastpath.beyond.sunlight import sun_sky_source_term
    c = np.array([[0.3, -0.2, 3.0]])
    eye = np.array([0.0, -8.0, 0.8])
    tau = np.array([[0.7], [1.9]])
    S = sun_sky_source_term(sunset_storm, c, eye, tau)[0]
    sc = sunset_storm.scene
    w = np.asarray(sc.sun.direction())
    sig = sunset_storm.air.sigma_t
    lo, hi = (np.asarray(v) for v in sc.atmosphere.box())
    e = (eye - c[0]) / np.linalg.norm(eye - c[0])
    E = np.exp(-sig * exit_distance(lo, hi, c[0], w)) * np.exp(-0.7)
    sky = np.asarray(sc.atmosphere.sky_radiance) * np.exp(-sig * (12.0 - 3.0) - 1.9)
    expect = sunset_storm.cloud.albedo * (E * phase_hg(-w @ e, sc.cloud.g) + sky)
    assert np.allclose(S, expect)


def test_sunset_frame(gl_ctx, sunset_storm):
    from fastpath.renderer import FastRenderer
    f = FastRenderer(ctx=gl_ctx).render(sunset_storm)
    night = FastRenderer(ctx=gl_ctx).render(scene.build_storm(scene.with_overrides(
        sunset_storm.scene, {"sun.enabled": False, "atmosphere.bounded": False,
                             "atmosphere.sky_radiance": [0.0, 0.0, 0.0]})))
    assert "sky" in f.layers and "sky" in f.times and "cloud_sun_sky" in f.times
    assert np.allclose(f.composite, f.layers["view"] + f.layers["strokes"])
    assert f.layers["sky"].min() > 0
    # the sun and the sky add to the cloud's light, and only there: the rest of the frame is the night's
    sun = f.layers["view"] - f.layers["sky"] - night.layers["view"]
    opaque = f.layers["transmittance"][..., 0] < 0.05
    assert opaque.sum() > 20  # measured 111 of 1200 pixels
    assert np.mean(sun[opaque].sum(axis=-1) > 1e-6) > 0.5  # measured 0.85; the shadowed side may get almost nothing
    assert sun.min() > -1e-5 * f.layers["view"].max()  # measured −2.8e-8: float32 rounding


def _cloud_textures(ctx, tbar, Tc):
    """The view pass's two RGBA32F textures (alpha: T_c; r: D = t̄ (1 − T_c)) from (H, W) arrays, row 0 at the
    top (GL's row 0 is the bottom)."""
    h, w = Tc.shape
    colour = np.zeros((h, w, 4), np.float32)
    colour[..., 3] = Tc
    depth = np.zeros((h, w, 4), np.float32)
    depth[..., 0] = tbar * (1.0 - Tc)
    return [ctx.texture((w, h), 4, data=np.ascontiguousarray(a[::-1]).tobytes(), dtype="f4") for a in (colour, depth)]


def test_sky_pass_split_at_the_cloud_matches_oracle(gl_ctx, tiny_scene):
    """The pass split at the cloud's mean depth (the air nearer than t̄ whole, the rest and the sky times T_c)
    against :func:`sky_oracle` with the same (t̄, T_c); T_c = 1 is the unsplit pass, and a nearer t̄ lets
    less of the air through."""
    from fastpath.beyond.sky import render_sky
    from fastpath.oracles.sky import sky_oracle
    st = scene.build_storm(scene.with_overrides(tiny_scene, {**SUNSET, "camera.look_at": [0.0, 0.0, 0.8]}))
    cam = st.scene.camera
    h, w = 30, 40
    Tc = np.tile(np.linspace(0.0, 1.0, w, dtype=np.float32), (h, 1))
    tbar = np.tile(np.linspace(0.5, 60.0, h, dtype=np.float32)[:, None], (1, w))
    tex = _cloud_textures(gl_ctx, tbar, Tc)
    try:
        gl = render_sky(gl_ctx, st, cam, w, h, cloud=tuple(tex))
    finally:
        for t in tex:
            t.release()
    # the oracle takes t̄ as the shader computes it, D / (1 − T_c) in float32
    one_minus = (1 - Tc).astype(np.float32)
    tb = np.divide((tbar * one_minus).astype(np.float32), one_minus, out=np.zeros_like(tbar), where=Tc < 1)
    ref = sky_oracle(st, cam, w, h, split=(tb, Tc))
    assert ref.min() > 0
    assert np.max(np.abs(gl - ref) / ref) < 1e-4  # measured 7.1e-7
    whole = sky_oracle(st, cam, w, h)
    np.testing.assert_allclose(ref[:, -1], whole[:, -1], rtol=1e-6)  # T_c = 1
    assert np.all(ref[:, :-1] <= whole[:, :-1] * (1 + 1e-6))
    farther = sky_oracle(st, cam, w, h, split=(2 * tb, Tc))[:, 0]
    # T_c = 0: the farther the cloud, the more air in front (unless the ray ends before it)
    assert np.all(farther >= ref[:, 0] * (1 - 1e-6)) and np.mean(farther > ref[:, 0] * 1.01) > 0.5


def test_air_radiance_from_a_point_matches_the_quadrature(tiny_scene):
    """The pass's integral from any point (the sunlit air's light on the cloud, :mod:`fastpath.beyond.air_light`)
    against the quadrature of the sun's single scattering."""
    from fastpath.beyond.sky import air_radiance
    from scene.quadrature import single_scattering_sun
    s = scene.with_overrides(tiny_scene, {**SUNSET, "atmosphere.sky_radiance": [0.0, 0.0, 0.0]})
    st = scene.build_storm(s)
    x = np.array([1.0, -0.5, 3.0])
    d = np.random.default_rng(0).normal(size=(64, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    q = single_scattering_sun(s, st.air, x, d)
    assert np.max(np.abs(air_radiance(st, x, d, n_steps=1024) / q - 1)) < 1e-4  # measured 6.5e-6
