"""The GL glow pass against its NumPy oracle (≤ 1e-4 relative)."""

from contextlib import contextmanager

import numpy as np
import pytest

from fastpath.paper.glow import render_glow
from fastpath.paper.glow_table import build_table, glow_lookup
from scene.camera import pixel_directions


@pytest.mark.parametrize("method", ["splat", "fullscreen"])
@pytest.mark.parametrize("spacing,n_sources", [("uniform", 10), ("quadratic", 10), ("geometric", 10), ("uniform", 500)])
def test_gl_glow_equals_numpy_oracle(gl_ctx, tiny_storm, spacing, n_sources, method):
    cam = tiny_storm.scene.camera
    rng = np.random.default_rng(n_sources)
    if n_sources == len(tiny_storm.sources):
        pos, power = tiny_storm.sources.position, tiny_storm.sources.intensity
    else:  # many sources scattered around the stroke
        pos = tiny_storm.sources.position[rng.integers(0, len(tiny_storm.sources), n_sources)]
        pos = pos + rng.normal(0, 0.5, pos.shape)
        power = rng.uniform(0.1, 2.0, (n_sources, 3))
    tab = build_table(tiny_storm.air, 1.5, 64, 48, spacing)
    got = render_glow(gl_ctx, tab, cam, pos, power, cam.width, cam.height, method=method)
    want = glow_lookup(tab, np.asarray(cam.position), pixel_directions(cam), pos, power)
    assert got.shape == (cam.height, cam.width, 3) and want.max() > 0
    lit = want > 1e-6 * want.max()
    np.testing.assert_allclose(got[lit], want[lit], rtol=1e-4)
    assert np.all(np.abs(got[~lit]) <= 1e-5 * want.max())


def test_splat_footprints_miss_no_pixel(gl_ctx, fig5_scene):
    """Sources far away, near the edges and close to the eye: splat and full screen agree everywhere."""
    import scene as sc
    storm = sc.build_storm(fig5_scene)
    cam = sc.CameraSpec(**{**fig5_scene.camera.__dict__, "width": 96, "height": 64})
    rng = np.random.default_rng(3)
    eye = np.asarray(cam.position)
    pos = np.concatenate([storm.sources.position, eye + rng.normal(0, 1.0, (20, 3)),
                          rng.uniform([-8, -10, 0], [8, 0, 8], (40, 3))])
    power = rng.uniform(0.5, 1.5, (len(pos), 3))
    tab = build_table(storm.air, 1.5, 64, 64)
    a = render_glow(gl_ctx, tab, cam, pos, power, 96, 64, method="splat")
    b = render_glow(gl_ctx, tab, cam, pos, power, 96, 64, method="fullscreen")
    np.testing.assert_allclose(a, b, rtol=2e-5, atol=1e-7 * b.max())


def random_cloud(w: int, h: int, seed: int, t_min: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A cloud's view-pass output of random transmittance in [t_min, 1) and depth (km): (h, w, 4) colour
    (alpha: transmittance) and (h, w) depth, GL row order."""
    rng = np.random.default_rng(seed)
    colour = np.zeros((h, w, 4))
    colour[..., 3] = rng.uniform(t_min, 1.0, (h, w))
    return colour, rng.uniform(1.0, 9.0, (h, w)) * (1.0 - colour[..., 3])


@contextmanager
def cloud_textures(ctx, colour: np.ndarray, depth: np.ndarray):
    """The (colour, depth) textures of the split glow (:class:`fastpath.paper.glow.GlowSplat`'s ``cloud``)."""
    ht, wt = depth.shape
    ct = ctx.texture((wt, ht), 4, data=colour.astype(np.float32).tobytes(), dtype="f4")
    d4 = np.zeros((ht, wt, 4), np.float32)
    d4[..., 0] = depth
    dt = ctx.texture((wt, ht), 4, data=d4.tobytes(), dtype="f4")
    try:
        yield ct, dt
    finally:
        ct.release()
        dt.release()


def _split_glow(ctx, tab, cam, pos, power, w, h, colour, depth, scale):
    """The glow split at a cloud given as (h', w', 4) colour (alpha: transmittance) and (h', w') depth arrays
    (GL row order), drawn at w × h with ``cloud_scale``."""
    from fastpath.paper.glow import render_split_glow
    with cloud_textures(ctx, colour, depth) as cloud:
        return render_split_glow(ctx, tab, cam, pos, power, w, h, cloud, scale, "test_split")


def test_a_coarse_glow_pass_reads_the_cloud_at_its_pixels_centres(gl_ctx, tiny_storm):
    """cloud_scale = s: pixel (x, y) of the coarse pass reads the fine cloud texel (s x + s/2, s y + s/2), so it
    equals a pass at the coarse size against the cloud subsampled there (the virtual sources' glow)."""
    from fastpath.paper.glow import coarse_size, upsample
    cam = tiny_storm.scene.camera
    tab = build_table(tiny_storm.air, 1.5, 64, 48)
    pos, power = tiny_storm.sources.position, tiny_storm.sources.intensity
    rng = np.random.default_rng(5)
    W, H, s = 64, 48, 4
    colour = np.zeros((H, W, 4))
    colour[..., 3] = rng.uniform(0.0, 1.0, (H, W))
    depth = rng.uniform(1.0, 9.0, (H, W)) * (1.0 - colour[..., 3])
    w, h = coarse_size(W, H, s)
    iy = np.minimum(np.arange(h) * s + s // 2, H - 1)
    ix = np.minimum(np.arange(w) * s + s // 2, W - 1)
    coarse = _split_glow(gl_ctx, tab, cam, pos, power, w, h, colour, depth, s)
    want = _split_glow(gl_ctx, tab, cam, pos, power, w, h, colour[iy][:, ix], depth[iy][:, ix], 1)
    assert want.max() > 0
    np.testing.assert_allclose(coarse, want, rtol=1e-6, atol=1e-9 * want.max())
    # bilinear upsampling keeps a linear ramp (inside the clamped border)
    ramp = np.broadcast_to(np.arange(w, dtype=np.float64)[None, :, None], (h, w, 3))
    up = upsample(ramp, W, H, s)
    x = (np.arange(W) + 0.5) / s - 0.5
    inner = (x >= 0) & (x <= w - 1)
    np.testing.assert_allclose(up[:, inner, 0], np.broadcast_to(x[inner], (H, inner.sum())), atol=1e-12)


def two_passes(storm, seed: int) -> tuple[list, list]:
    """Two (table, lights, intensity, shadow) glow passes over a storm's sources: all of them on the uniform
    table, every other one with random powers on the quadratic one."""
    t1 = build_table(storm.air, 1.5, 32, 32)
    t2 = build_table(storm.air, 1.5, 32, 32, "quadratic")
    pos = storm.sources.position
    p2 = np.random.default_rng(seed).uniform(0.1, 1.0, pos.shape)
    return [(t1, pos, storm.sources.intensity, None)], [(t2, pos[::2], p2[::2], None)]


def glow_frame_oracle(ctx, fine, coarse, cam, width, height, cloud, scale):
    """What render_glow_frame must give: the fine passes, plus the coarse ones drawn at coarse_size and
    upsampled by the NumPy oracle."""
    from fastpath.paper.glow import coarse_size, render_split_glows, upsample
    cw, ch = coarse_size(width, height, scale)
    return (render_split_glows(ctx, fine, cam, width, height, cloud)
            + upsample(render_split_glows(ctx, coarse, cam, cw, ch, cloud, scale, "test_coarse"), width, height,
                       scale))


def test_several_passes_in_one_target_sum_their_glows(gl_ctx, tiny_storm):
    """render_split_glows draws several (table, sources) sets into one target: their sum, as drawn one by one
    (the renderer's coarse pass holds the channel sources' higher orders and the virtual sources)."""
    from fastpath.paper.glow import render_split_glows
    cam = tiny_storm.scene.camera
    W, H = 48, 36
    colour, depth = random_cloud(W, H, 2)
    one, two = two_passes(tiny_storm, 2)
    a = _split_glow(gl_ctx, one[0][0], cam, *one[0][1:3], W, H, colour, depth, 1)
    b = _split_glow(gl_ctx, two[0][0], cam, *two[0][1:3], W, H, colour, depth, 1)
    with cloud_textures(gl_ctx, colour, depth) as cloud:
        both = render_split_glows(gl_ctx, one + two, cam, W, H, cloud)
    assert a.max() > 0 and b.max() > 0
    np.testing.assert_allclose(both, a + b, rtol=1e-5, atol=1e-9 * (a + b).max())


@pytest.mark.parametrize("W,H,s", [(70, 45, 4), (64, 48, 1), (33, 20, 6)])
def test_the_gpu_upsample_of_a_coarse_pass_is_its_numpy_oracle(gl_ctx, tiny_storm, W, H, s):
    """render_glow_frame (fine passes + coarse passes upsampled on the GPU, one read-back) equals
    render_split_glows of the fine passes + upsample of the coarse ones drawn at coarse_size, sizes that s
    does not divide included (the edges' clamp). Measured on llvmpipe: 6e-8 of the peak at most."""
    from fastpath.paper.glow import render_glow_frame
    cam = tiny_storm.scene.camera
    fine, coarse = two_passes(tiny_storm, 11)
    with cloud_textures(gl_ctx, *random_cloud(W, H, 11)) as cloud:
        got = render_glow_frame(gl_ctx, fine, coarse, cam, W, H, cloud, s)
        want = glow_frame_oracle(gl_ctx, fine, coarse, cam, W, H, cloud, s)
    assert want.max() > 0
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-6 * want.max())


def test_exitant_profile_factor_is_the_rays_mean_of_the_faces_profile():
    """The closed form of glow.exitant_profile_factor against the quadrature of f(n·ω) / r² along the whole
    line (over that of 1 / r²; t = t_c + v tan θ, so dt / r² = dθ / v), f(c) = 2c (1 + 3c/2) for c > 0; and
    f's mean over the sphere is 1 (the source's power is kept). Measured: within 1e-6 of the quadrature."""
    from fastpath.paper.glow import exitant_profile_factor
    rng = np.random.default_rng(7)
    th = (np.arange(200000) + 0.5) / 200000 * np.pi - 0.5 * np.pi
    for _ in range(12):
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        rel = rng.normal(size=3) * 2.0
        n = np.eye(3)[rng.integers(3)] * rng.choice([-1.0, 1.0])
        tc = float(e @ rel)                                # the ray's closest point to the source
        v = float(np.linalg.norm(tc * e - rel))
        pts = (tc + v * np.tan(th))[:, None] * e[None] - rel[None]   # ray point − source
        c = pts @ n / np.linalg.norm(pts, axis=1)
        want = np.mean(np.where(c > 0, 2 * c * (1 + 1.5 * c), 0.0))
        assert exitant_profile_factor(e, rel, n) == pytest.approx(want, abs=1e-6)
    # a ray straight below a downward face, one above it
    assert exitant_profile_factor(np.array([1.0, 0, 0]), np.array([0, 0, 1.0]), np.array([0, 0, -1.0])) == \
        pytest.approx((4 + 1.5 * np.pi) / np.pi)
    assert exitant_profile_factor(np.array([1.0, 0, 0]), np.array([0, 0, -1.0]), np.array([0, 0, -1.0])) == 0.0
    mu = np.linspace(0.0, 1.0, 100001)
    assert np.trapezoid(2 * mu * (1 + 1.5 * mu), mu) / 2 == pytest.approx(1.0)


def test_gl_glow_of_sources_with_normals_is_the_isotropic_glow_times_the_profile(gl_ctx, tiny_storm):
    """A splat with ``normals`` (the diffusion's virtual sources) is the isotropic splat times
    exitant_profile_factor per pixel ray (float32: measured within 1.1e-4 relative)."""
    from fastpath.paper.glow import exitant_profile_factor, render_split_glows
    cam = tiny_storm.scene.camera
    W, H = 48, 36
    rng = np.random.default_rng(3)
    pos = tiny_storm.sources.position[::3] + rng.normal(0, 0.3, tiny_storm.sources.position[::3].shape)
    n = np.eye(3)[rng.integers(0, 3, len(pos))] * rng.choice([-1.0, 1.0], (len(pos), 1))
    tab = build_table(tiny_storm.air, 1.5, 32, 32)
    colour = np.zeros((H, W, 4), np.float32)
    colour[..., 3] = 1.0                                   # no cloud in front
    ct = gl_ctx.texture((W, H), 4, data=colour.tobytes(), dtype="f4")
    dt = gl_ctx.texture((W, H), 4, data=np.zeros((H, W, 4), np.float32).tobytes(), dtype="f4")
    from dataclasses import replace
    c = replace(cam, width=W, height=H)
    e = pixel_directions(c)
    eye = np.asarray(cam.position)
    try:
        got = render_split_glows(gl_ctx, [(tab, pos, np.ones((len(pos), 3)), None, n)], cam, W, H, (ct, dt))
        want = 0.0
        for k in range(len(pos)):
            iso = render_split_glows(gl_ctx, [(tab, pos[k:k + 1], np.ones((1, 3)), None)], cam, W, H, (ct, dt))
            want = want + iso * exitant_profile_factor(e, np.broadcast_to(pos[k] - eye, e.shape),
                                                       np.broadcast_to(n[k], e.shape))[..., None]
    finally:
        ct.release()
        dt.release()
    assert want.max() > 0
    np.testing.assert_allclose(got, want, rtol=3e-4, atol=1e-7 * want.max())


def _low_sky(tiny_scene):
    """tiny without its cloud in a bounded atmosphere whose top (2.5 km) and bottom (−0.1 km) cut through the glow's window."""
    import scene
    return scene.build_storm(scene.with_overrides(tiny_scene, {"atmosphere.bounded": True, "atmosphere.top": 2.5,
                                                               "atmosphere.bottom": -0.1, "atmosphere.extent": 50.0,
                                                               "cloud.generator": "none"}))


def test_the_glow_ends_where_the_air_ends(gl_ctx, tiny_scene):
    """With ``air_box`` each source's glow is the table's from the eye to where the pixel's ray leaves the air
    (:func:`glow_between_lookup` from 0 to that exit): less than the whole window where the ray leaves it early,
    the same where it does not."""
    from fastpath.paper.glow_table import glow_between_lookup
    from scene.atmosphere import air_box, exit_distance
    st = _low_sky(tiny_scene)
    cam = st.scene.camera
    eye = np.asarray(cam.position)
    tab = build_table(st.air, 1.5, 64, 48)
    pos, power = st.sources.position, st.sources.intensity
    box = air_box(st.scene)
    got = render_glow(gl_ctx, tab, cam, pos, power, cam.width, cam.height, air_box=box)
    d = pixel_directions(cam)
    tend = exit_distance(*box, np.broadcast_to(eye, d.shape), d)
    want = sum(glow_between_lookup(tab, eye, d, x, p, 0.0, tend) for x, p in zip(pos, power))
    whole = glow_lookup(tab, eye, d, pos, power)
    lit = want > 1e-6 * want.max()
    # G(0) − G(t_end) in float32 loses digits where the box takes most of the glow
    np.testing.assert_allclose(got[lit], want[lit], rtol=1e-3)  # measured 9.2e-5
    cut = whole.sum(-1) > 1.01 * want.sum(-1)
    assert cut.mean() > 0.05 and (~cut).mean() > 0.5    # measured 0.091 of the pixels lose over 1 %
    assert np.all(want <= whole * (1 + 1e-9))


def test_the_glow_split_at_the_cloud_ends_where_the_air_ends(gl_ctx, tiny_scene):
    """Split at the cloud as well: [0, t̄') whole and T_c [t̄', t_end), t̄' = min(t̄, t_end)."""
    from fastpath.paper.glow import render_split_glow
    from fastpath.paper.glow_table import glow_between_lookup
    from scene.atmosphere import air_box, exit_distance
    st = _low_sky(tiny_scene)
    cam = st.scene.camera
    eye = np.asarray(cam.position)
    W, H = cam.width, cam.height
    tab = build_table(st.air, 1.5, 64, 48)
    pos, power = st.sources.position, st.sources.intensity
    box = air_box(st.scene)
    colour, depth = random_cloud(W, H, 7)
    with cloud_textures(gl_ctx, colour, depth) as cloud:
        got = render_split_glow(gl_ctx, tab, cam, pos, power, W, H, cloud, 1, "test_box", air_box=box)
    d = pixel_directions(cam)
    tend = exit_distance(*box, np.broadcast_to(eye, d.shape), d)
    Tc = colour[::-1, :, 3].astype(np.float32)            # GL rows to the image's
    one_minus = (1 - Tc).astype(np.float32)
    tbar = np.minimum((depth[::-1].astype(np.float32) / one_minus).astype(np.float64), tend)
    want = sum(glow_between_lookup(tab, eye, d, x, p, 0.0, tbar)
               + Tc[..., None] * glow_between_lookup(tab, eye, d, x, p, tbar, tend) for x, p in zip(pos, power))
    lit = want > 1e-6 * want.max()
    np.testing.assert_allclose(got[lit], want[lit], rtol=1e-3)  # measured 1.0e-4 (float32 differences)


def test_a_bounded_glow_needs_the_splat_method(gl_ctx, tiny_scene):
    from scene.atmosphere import air_box
    st = _low_sky(tiny_scene)
    tab = build_table(st.air, 1.5, 16, 16)
    with pytest.raises(ValueError, match="needs method = 'splat'"):
        render_glow(gl_ctx, tab, st.scene.camera, st.sources.position, st.sources.intensity, 8, 6,
                    method="fullscreen", air_box=air_box(st.scene))


def test_the_glow_ends_at_the_ground(gl_ctx, tiny_scene):
    """With ``ground`` each source's glow is the table's from the eye to where the pixel's ray meets the ground
    square (the ground is opaque: the reference sees no air beyond it); rays that miss it keep their glow."""
    import scene
    from fastpath.paper.glow_table import glow_between_lookup
    from scene.atmosphere import ground_distance
    st = scene.build_storm(scene.with_overrides(tiny_scene, {"ground.enabled": True, "ground.height": 0.0,
                                                             "ground.extent": 20.0, "camera.look_at": [0.0, 0.0, 0.8]}))
    cam = st.scene.camera
    eye = np.asarray(cam.position)
    tab = build_table(st.air, 1.5, 64, 48)
    pos, power = st.sources.position, st.sources.intensity
    g = st.scene.ground
    got = render_glow(gl_ctx, tab, cam, pos, power, cam.width, cam.height, ground=(g.height, g.extent))
    d = pixel_directions(cam)
    tg = ground_distance(g, eye, d)
    want = sum(glow_between_lookup(tab, eye, d, x, p, 0.0, np.minimum(tg, 1e30)) for x, p in zip(pos, power))
    whole = glow_lookup(tab, eye, d, pos, power)
    lit = want > 1e-6 * want.max()
    np.testing.assert_allclose(got[lit], want[lit], rtol=1e-3)  # measured 1.6e-5
    assert np.all(np.abs(got[~lit]) <= 1e-5 * want.max())
    hit = np.isfinite(tg)
    cut = whole.sum(-1) > 1.01 * want.sum(-1)
    assert not np.any(cut & ~hit) and cut.mean() > 0.03  # measured 0.066 (of the 46 % that see the ground)
