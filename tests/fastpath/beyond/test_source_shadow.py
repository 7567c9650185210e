"""The cloud's shadow on each source's direct glow (fastpath.beyond.source_shadow): the octahedral maps, their optical
depths and mean extinction distances against a slab's closed forms, the ray mean against its exact form, and
the GL pass (glow_splat.frag's DIRECT_SHADOW) against the NumPy oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fastpath.beyond.source_shadow import (ShadowMaps, build_shadow_maps, exact_mean_visibility, mean_visibility,
                                    octahedral_decode, octahedral_directions, octahedral_encode, sample_maps,
                                    solid_angle_shadowed)

from ..paper.test_glow_gl import cloud_textures, glow_frame_oracle, random_cloud

Z0, Z1, SIGMA = 1.0, 3.0, 2.0
BOUNDS = (np.array([-50.0, -50.0, Z0]), np.array([50.0, 50.0, Z1]))


def slab_depth(a, b, kappa):
    """κ σ × the length of each segment a→b inside the slab Z0 ≤ z ≤ Z1 (exact; stands in for the kernel)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    L = np.linalg.norm(b - a, axis=-1)
    dz = b[..., 2] - a[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = np.clip((Z0 - a[..., 2]) / dz, 0, 1)
        t1 = np.clip((Z1 - a[..., 2]) / dz, 0, 1)
    inside_flat = (a[..., 2] >= Z0) & (a[..., 2] <= Z1)
    frac = np.where(np.abs(dz) > 1e-12, np.abs(t1 - t0), np.where(inside_flat, 1.0, 0.0))
    return kappa * SIGMA * frac * L


def test_octahedral_map_round_trips_and_covers_the_sphere():
    rng = np.random.default_rng(0)
    w = rng.normal(size=(2000, 3))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    uv = octahedral_encode(w)
    assert uv.min() >= 0.0 and uv.max() <= 1.0
    np.testing.assert_allclose(octahedral_decode(uv), w, atol=1e-12)
    d = octahedral_directions(16).reshape(-1, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
    assert abs(d.mean(axis=0)).max() < 0.02         # no hemisphere favoured
    assert (d[:, 2] > 1e-9).sum() == (d[:, 2] < -1e-9).sum()     # the fold is symmetric


def test_maps_of_a_source_below_a_slab_match_its_closed_forms():
    """Straight up through the slab from below: τ_∞ = σ (Z1 − Z0)/μ; d̄ = Z0/μ + 1/σ' − L e^{−σ'L}/(1 − e^{−σ'L})
    (the mean of the exponential truncated at the slab's far side, σ' = σ along the ray). Downward: nothing."""
    maps = build_shadow_maps(np.array([[0.0, 0.0, 0.0]]), BOUNDS, slab_depth, 1.0, size=16, segments=64)
    w = octahedral_directions(16)
    up = w[..., 2] > 0.2
    mu = w[..., 2][up]
    L = (Z1 - Z0) / mu
    np.testing.assert_allclose(maps.tau[0][up], SIGMA * L, rtol=1e-9)
    # the mean depth is measured from the source, at the pieces' midpoints of the ray to the slab's far side
    x = SIGMA * L
    want = Z0 / mu + (1.0 / SIGMA - L * np.exp(-x) / (1.0 - np.exp(-x)))
    exit_len = Z1 / mu
    assert np.max(np.abs(maps.depth[0][up] - want) / exit_len) < 0.5 / 64 + 1e-3
    down = w[..., 2] < 0
    np.testing.assert_allclose(maps.tau[0][down], 0.0, atol=1e-12)


def test_the_maps_solid_angle_matches_the_closed_form_and_the_fibonacci_estimate():
    """The map's Ω = ∫ (1 − e^{−τ_∞}) dω of a source under the slab: 2π ∫ (1 − e^{−σ(Z1−Z0)/μ}) dμ over the
    directions that reach the slab inside the box (μ > 1/50), and fastpath.beyond.cloud_diffusion's estimate on
    4096 Fibonacci directions. The map's texels on the horizon make an O(1/N) error (measured: −7 % at
    N = 16, −2.2 % at 32, −0.04 % at 64)."""
    from fastpath.beyond.cloud_diffusion import captured_solid_angle
    pos = np.array([[0.0, 0.0, 0.0]])
    om = solid_angle_shadowed(build_shadow_maps(pos, BOUNDS, slab_depth, 1.0, size=64, segments=2))
    mu = (np.arange(200000) + 0.5) / 200000
    closed = 2 * math.pi * np.mean(np.where(mu > 1 / 50, 1.0 - np.exp(-SIGMA * (Z1 - Z0) / mu), 0.0))
    assert om[0] == pytest.approx(closed, rel=0.005)
    assert om[0] == pytest.approx(captured_solid_angle(pos, BOUNDS, slab_depth, 1.0, 4096)[0], rel=0.01)


def test_sampling_is_bilinear_between_texel_centres():
    n = 8
    j, i = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    maps = ShadowMaps(tau=(2.0 * i + 3.0 * j)[None].astype(float), depth=np.ones((1, n, n)))
    uv = np.array([[(2 + 0.5 + 0.25) / n, (4 + 0.5 + 0.5) / n], [0.01, 0.99]])
    tau, _ = sample_maps(maps, np.int64(0), uv)
    assert tau[0] == pytest.approx(2 * 2.25 + 3 * 4.5)
    assert tau[1] == pytest.approx(2 * 0 + 3 * (n - 1))       # clamped at the edges


def test_mean_visibility_is_one_without_a_cloud_and_matches_the_exact_mean(tiny_storm):
    """V̄ (8 quantiles of the table's glow, the maps' step at d̄) against the exact e^{−τ(x_k → x)} on 256 Gauss
    nodes, for sources below and inside a slab and rays that pass under, through and over it. Measured: mean
    0.043, max 0.30 (12 nodes equal in θ: 0.11, 0.38)."""
    air = tiny_storm.air
    eye = np.array([0.0, -12.0, 0.5])
    pos = np.array([[0.3, 0.0, 0.2], [-0.5, 0.4, 0.6], [0.0, 0.0, 2.0]])
    el = np.radians(np.linspace(-5, 25, 9))
    az = np.radians(np.linspace(-10, 10, 5))
    A, E = np.meshgrid(az, el)
    dirs = np.stack([np.sin(A) * np.cos(E), np.cos(A) * np.cos(E), np.sin(E)], axis=-1)
    T = 15.0
    from fastpath.paper.glow_table import build_table
    tab = build_table(air, T, 128, 128)
    empty = ShadowMaps(tau=np.zeros((3, 16, 16)), depth=np.full((3, 16, 16), 100.0))
    np.testing.assert_allclose(mean_visibility(empty, tab, pos, eye, dirs), 1.0)
    maps = build_shadow_maps(pos, BOUNDS, slab_depth, 1.0, size=32, segments=48)
    got = mean_visibility(maps, tab, pos, eye, dirs)
    exact = exact_mean_visibility(pos, eye, dirs, T, air, slab_depth, 1.0)
    assert 0.05 < exact.mean() < 0.95                       # the slab shadows part of every window
    err = np.abs(got - exact)
    assert err.mean() < 0.06 and err.max() < 0.35, (err.mean(), err.max())


def test_the_gl_pass_multiplies_each_sources_glow_by_the_oracles_mean(gl_ctx, tiny_storm):
    """GlowSplat with a shadow: per source, the shadowed glow over the unshadowed one is the NumPy V̄ at the
    coarse pixels' centres, upsampled bilinearly. Measured on llvmpipe: 2.3e-6 at most; the bound, 2e-3, is what
    a texture unit with 8-bit filter weights (some GPUs, see fastpath.paper.glow) may give between texels whose V̄
    differs by 0.5."""
    from dataclasses import replace

    from fastpath.core.gl_util import float_target, read_rgb
    from fastpath.paper.glow import GlowSplat, ShadowedGlow, coarse_size, upsample
    from fastpath.paper.glow_table import build_table
    from scene.camera import pixel_directions
    ctx = gl_ctx
    W, H, s = 64, 48, 4
    cam = replace(tiny_storm.scene.camera, width=W, height=H)
    T = 15.0
    tab = build_table(tiny_storm.air, T, 64, 64)
    eye = np.asarray(cam.position, float)
    pos = np.array([[0.3, 0.0, 0.4], [-0.8, 0.5, 1.2]])
    power = np.array([[1.0, 1.0, 1.0], [2.0, 1.5, 1.0]])
    bounds = (np.array([-5.0, -5.0, 1.0]), np.array([5.0, 5.0, 3.0]))
    maps = build_shadow_maps(pos, bounds, slab_depth, 0.3, size=32, segments=32)
    cw, ch = coarse_size(W, H, s)
    dc = pixel_directions(replace(cam, width=cw, height=ch))
    vbar = mean_visibility(maps, tab, pos, eye, dc)
    assert 0.1 < vbar.mean() < 0.9
    for k in range(len(pos)):
        outs = []
        for shadow in (None, ShadowedGlow(ShadowMaps(maps.tau[k:k + 1], maps.depth[k:k + 1]), s)):
            splat = GlowSplat(ctx, tab, cam, pos[k:k + 1], power[k:k + 1], W, H, shadow=shadow)
            _, fbo = float_target(ctx, W, H, "test_shadow")
            try:
                fbo.use()
                fbo.clear(0.0, 0.0, 0.0, 0.0)
                splat.draw(target=fbo)
                outs.append(read_rgb(fbo, W, H).astype(np.float64))
            finally:
                splat.release()
        plain, shadowed = outs
        want = upsample(np.repeat(vbar[k][..., None], 3, axis=2), W, H, s)[..., 1]
        lit = plain[..., 1] > 1e-3 * plain[..., 1].max()
        ratio = shadowed[..., 1][lit] / plain[..., 1][lit]
        np.testing.assert_allclose(ratio, want[lit], atol=2e-3)


def test_the_shadowed_glow_needs_its_target_and_matching_maps(gl_ctx, tiny_storm):
    from fastpath.paper.glow import GlowSplat, ShadowedGlow
    from fastpath.paper.glow_table import build_table
    tab = build_table(tiny_storm.air, 5.0, 16, 16)
    maps = ShadowMaps(tau=np.zeros((1, 4, 4)), depth=np.ones((1, 4, 4)))
    pos, power = np.zeros((2, 3)), np.ones((2, 3))
    with pytest.raises(ValueError, match="1 maps for 2 sources"):
        GlowSplat(gl_ctx, tab, tiny_storm.scene.camera, pos, power, 16, 12, shadow=ShadowedGlow(maps))
    splat = GlowSplat(gl_ctx, tab, tiny_storm.scene.camera, pos[:1], power[:1], 16, 12,
                      shadow=ShadowedGlow(maps))
    try:
        with pytest.raises(ValueError, match="target framebuffer"):
            splat.draw()
    finally:
        splat.release()
    with pytest.raises(ValueError, match="shadow scale"):
        ShadowedGlow(maps, 0)
    with pytest.raises(ValueError, match="map size"):
        build_shadow_maps(pos, BOUNDS, slab_depth, 1.0, size=1)


def test_the_diffuse_shadow_keeps_the_mean_visibility_and_blurs_the_edge():
    """diffuse_shadow_maps: a uniform map stays itself; the mean of e^{−τ} over the sphere (1 − Ω/4π, what the
    isotropic factor keeps) is kept within 0.5 % (measured 2e-6); a hemisphere's sharp edge becomes a ramp
    (measured with g = 0.7: 0.46 just inside the shadow, 0.63 just outside, 0.10 under the zenith, 0.92 at the
    nadir: the HG spread's tails are long)."""
    from fastpath.beyond.source_shadow import (ShadowMaps, diffuse_shadow_maps, octahedral_directions,
                                        texel_solid_angles)
    n = 32
    d = octahedral_directions(n)
    dw = texel_solid_angles(n)
    assert dw.sum() == pytest.approx(4 * np.pi, rel=1e-3)
    tau = np.stack([np.full((n, n), 0.7), np.where(d[..., 2] > 0, 30.0, 0.0)])
    maps = ShadowMaps(tau, np.ones_like(tau))
    out = diffuse_shadow_maps(maps, 0.7)
    np.testing.assert_allclose(out.tau[0], 0.7, rtol=1e-9)
    assert np.all(out.depth == 0.0)
    for k in range(2):
        v0, v1 = np.exp(-maps.tau[k]), np.exp(-out.tau[k])
        assert (v1 * dw).sum() == pytest.approx((v0 * dw).sum(), rel=5e-3)
    v = np.exp(-out.tau[1])
    z = d[..., 2]
    assert 0.3 < v[(z > 0.05) & (z < 0.15)].mean() < 0.6 and v[z > 0.9].mean() < 0.15
    assert 0.5 < v[(z < -0.05) & (z > -0.15)].mean() < 0.8 and v[z < -0.9].mean() > 0.85


def test_splats_sharing_a_program_each_draw_with_their_own_camera_and_table(gl_ctx, tiny_storm):
    """Programs are cached by (file, defines), so a fine and a coarse shadowed pass share the V̄ program:
    render_glow_frame makes every splat before it draws any, and each must draw with its own camera size and
    table. The frame equals the two passes drawn one at a time (fine + upsampled coarse). Before each draw set
    its own uniforms this failed on llvmpipe (the coarse V̄ drawn with the fine pass's camera size and table:
    99.8 % of the pixels off, by up to 106 %); the renderer's tiny frame at 180 px, 2.2 % of its peak at a pixel)."""
    from dataclasses import replace

    from fastpath.paper.glow import ShadowedGlow, render_glow_frame
    from fastpath.paper.glow_table import build_table
    W, H, s = 64, 48, 4
    cam = replace(tiny_storm.scene.camera, width=W, height=H)
    pos = np.array([[0.3, 0.0, 0.4], [-0.8, 0.5, 1.2]])
    power = np.array([[1.0, 1.0, 1.0], [2.0, 1.5, 1.0]])
    bounds = (np.array([-5.0, -5.0, 1.0]), np.array([5.0, 5.0, 3.0]))
    maps = build_shadow_maps(pos, bounds, slab_depth, 0.3, size=32, segments=32)
    t_fine, t_coarse = build_table(tiny_storm.air, 15.0, 64, 64), build_table(tiny_storm.air, 6.0, 64, 64)
    fine = [(t_fine, pos, power, ShadowedGlow(maps, 2))]
    coarse = [(t_coarse, pos, 0.5 * power, ShadowedGlow(maps, 1))]
    with cloud_textures(gl_ctx, *random_cloud(W, H, 3, t_min=0.3)) as cloud:
        got = render_glow_frame(gl_ctx, fine, coarse, cam, W, H, cloud, s)
        want = glow_frame_oracle(gl_ctx, fine, coarse, cam, W, H, cloud, s)
    assert want.max() > 0
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-6 * want.max())
