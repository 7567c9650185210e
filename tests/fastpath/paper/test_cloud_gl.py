"""The cloud kernels on the GPU against their NumPy oracles: transmittance (splat, ray march), the
source terms of Eq. (9) and the view pass (billboards back to front, glow at its depth)."""

import numpy as np
import pytest

from fastpath.paper import lod
from fastpath.paper.cloud_light import gather
from fastpath.oracles.cloud_light import source_term_oracle
from fastpath.paper.cloud_textures import chord_table, chord_texture, density_volume
from fastpath.paper.cloud_view import render_view
from fastpath.oracles.cloud_view import view_oracle
from fastpath.paper.glow import GlowSplat
from fastpath.paper.glow_table import build_table
from fastpath.paper.octree import build_octree
from fastpath.paper.transmittance import RaymarchKernel, SplatKernel, splat_instances
from scene.settings import KernelSettings
from fastpath.oracles.transmittance import optical_depth_oracle
from scene.field import chord_integral


@pytest.fixture(scope="module")
def tree(tiny_storm):
    return build_octree(tiny_storm.field)


def test_chord_table_is_the_cumulative_chord():
    t = chord_table(65)
    beta = np.linspace(0, 1, 65)
    np.testing.assert_allclose(t[-1], chord_integral(beta, 1.0), rtol=1e-6, atol=1e-7)
    assert np.all(t[0] == 0) and np.all(np.diff(t, axis=0) >= -1e-7)


def _sample(cut, n=200):
    return np.random.default_rng(1).choice(len(cut), min(n, len(cut)), replace=False)


@pytest.mark.parametrize("eps", [0.0, 0.2])
def test_splat_transmittance_matches_the_line_integral(gl_ctx, tiny_storm, tree, eps):
    """Measured on tiny (face 128, 32 shells): mean |ΔT| 2e-4…4e-4, max 0.03; τ within 0.1–0.3 %."""
    st = tiny_storm
    k = [0, len(st.sources) - 1]
    cuts = [lod.select(tree, st.sources.position[i], st.sources.intensity[i], eps) for i in k]
    tex = chord_texture(gl_ctx)
    try:
        taus = SplatKernel(gl_ctx, tex, KernelSettings(face_size=128, shells=32)).optical_depth(st.sources.position[k], cuts, st.cloud.kappa)
    finally:
        tex.release()
    for i, cut, tau in zip(k, cuts, taus):
        sel = _sample(cut)
        # the occluders are the cut's own metaballs (the LOD coarsens them, as in the paper)
        ex = optical_depth_oracle(st.sources.position[i], cut.centres[sel], cut.centres, cut.q, cut.radius, st.cloud.kappa)
        dT = np.abs(np.exp(-tau[sel]) - np.exp(-ex))
        assert dT.mean() < 2e-3 and dT.max() < 0.08
        assert np.abs(tau[sel] - ex).mean() < 0.01 * ex.mean()


def test_raymarch_transmittance_matches_the_line_integral(gl_ctx, tiny_storm, tree):
    """Measured on tiny (oversample 2, step h/4): mean |ΔT| ≤ 1e-3, max 0.09; mean |Δτ| 3.8 % of the mean τ
    where τ < 20 (trilinear interpolation flattens the peaks of metaballs sampled at 3 texels per radius)."""
    st = tiny_storm
    rho, lo, hi = density_volume(st.field, 2.0)
    kern = RaymarchKernel(gl_ctx, rho, lo, hi, float(st.field.spacing.min()) / 4)
    try:
        k = [0, len(st.sources) - 1]
        cuts = [lod.select(tree, st.sources.position[i], st.sources.intensity[i], 0.0) for i in k]
        taus = kern.optical_depth(st.sources.position[k], cuts, st.cloud.kappa)
    finally:
        kern.release()
    lv = tree.leaves
    for i, cut, tau in zip(k, cuts, taus):
        sel = _sample(cut)
        ex = optical_depth_oracle(st.sources.position[i], cut.centres[sel], lv.centres, lv.q, lv.radius, st.cloud.kappa)
        dT = np.abs(np.exp(-tau[sel]) - np.exp(-ex))
        assert dT.mean() < 3e-3 and dT.max() < 0.15
        thin = ex < 20.0  # the march stops past τ = TAU_MAX (25)
        assert np.abs(tau[sel][thin] - ex[thin]).mean() < 0.05 * ex[thin].mean()
        assert np.all(tau[sel][~thin] > 15.0)  # transmittance < 3e-7 either way


def test_splat_instances_cover_the_image_of_each_sphere():
    """Every direction that hits a metaball's sphere lies in one of its instances' boxes on its face."""
    from fastpath.paper.transmittance import FACE_FWD, FACE_RIGHT, FACE_UP
    rng = np.random.default_rng(3)
    rel = rng.normal(size=(40, 3)) * 2.0
    R = rng.uniform(0.05, 1.5, 40)
    inst = splat_instances(rel, np.ones(40), R, 1.02, 0.0, 0.5, 64)
    for j in range(40):
        # random directions inside the cone of the sphere
        d = rel[j] + rng.normal(size=(500, 3)) * R[j] * 0.55
        dn = d / np.linalg.norm(d, axis=1)[:, None]
        d = d[(np.linalg.norm(np.cross(dn, rel[j]), axis=1) < R[j]) & (dn @ rel[j] > 0)]
        d /= np.linalg.norm(d, axis=1)[:, None]
        mine = inst[np.all(np.isclose(inst[:, :3], rel[j], rtol=1e-6, atol=1e-6), axis=1)]
        for x in d:
            f = int(np.argmax(np.abs(x)) * 2 + (x[np.argmax(np.abs(x))] < 0))
            u, v = x @ FACE_RIGHT[f] / (x @ FACE_FWD[f]), x @ FACE_UP[f] / (x @ FACE_FWD[f])
            box = mine[mine[:, 11] == f]
            assert len(box) and np.any((box[:, 4] <= u) & (u <= box[:, 6]) & (box[:, 5] <= v) & (v <= box[:, 7]))


def test_source_terms_match_the_oracle(tiny_storm, tree):
    st = tiny_storm
    eye = np.asarray(st.scene.camera.position)
    cuts = [lod.select(tree, p, i, 0.0) for p, i in zip(st.sources.position, st.sources.intensity)]
    lv = tree.leaves
    taus = [optical_depth_oracle(p, lv.centres, lv.centres, lv.q, lv.radius, st.cloud.kappa) for p in st.sources.position]
    got = gather(tree, st, cuts, taus, eye)
    want = source_term_oracle(st, eye, lv.centres, lv.radius, np.array(taus))
    np.testing.assert_allclose(got, want, rtol=2e-5, atol=1e-7 * want.max())


@pytest.mark.parametrize("inside", [False, True])
def test_view_pass_matches_the_oracle(gl_ctx, tiny_storm, tree, inside):
    """Billboards with random source terms, and the glow split at the cloud's depth: ≤ 1e-4 of the peak
    (measured 1.6e-5: float32 and the chord polynomial); also with the eye inside the cloud (the exact
    per-pixel program for the metaballs around the eye)."""
    import dataclasses
    st = tiny_storm
    cam, W, H = st.scene.camera, 32, 24
    if inside:
        cam = dataclasses.replace(cam, position=(0.0, -0.6, 3.0))
    lv = tree.leaves
    S = np.random.default_rng(0).uniform(0.5, 1.5, (len(lv), 3))
    tab = build_table(st.air, 1.5, 32, 32)
    pos, inten = st.sources.position, st.sources.intensity
    tex = chord_texture(gl_ctx)

    def glow(cloud_tex):
        from fastpath.core.gl_util import float_target, read_rgb
        splat = GlowSplat(gl_ctx, tab, cam, pos, inten, W, H, cloud=cloud_tex)
        _, fbo = float_target(gl_ctx, W, H, "test-glow")
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        splat.draw()
        splat.release()
        return read_rgb(fbo, W, H)
    try:
        got, trans = render_view(gl_ctx, cam, W, H, lv.centres, lv.q, lv.radius, S, st.cloud.kappa, st.air.sigma_t,
                                 tex, glow=glow)
    finally:
        tex.release()
    want, want_t = view_oracle(cam, W, H, lv.centres, lv.q, lv.radius, S, st.cloud.kappa, st.air.sigma_t,
                               glow=(tab, pos, inten))
    assert np.abs(got - want).max() < 1e-4 * want.max()
    assert np.abs(trans - want_t).max() < 1e-3
    if not inside:
        assert 0.0 < trans.min() < 0.5 < trans.max() <= 1.0  # the cloud is in view and not everywhere
    else:
        from fastpath.paper.cloud_view import near_eye
        assert near_eye(cam, lv.centres, lv.radius).sum() > 0



def test_children_inherit_their_parents_source_term(tiny_storm, tree):
    """With LOD, every leaf gets the Eq. 9 term (light and phase) of the cut node above it, per source."""
    from scene.optics import phase_hg
    st = tiny_storm
    eye = np.asarray(st.scene.camera.position)
    cuts = [lod.select(tree, p, i, 2.0) for p, i in zip(st.sources.position, st.sources.intensity)]
    assert all(c.level.max() > 0 for c in cuts)
    rng = np.random.default_rng(2)
    taus = [rng.uniform(0, 2, len(c)) for c in cuts]
    want = np.zeros((len(tree.leaves), 3))
    for s, I, cut, tau in zip(st.sources.position, st.sources.intensity, cuts, taus):
        c = cut.to_leaves(cut.centres)
        d = c - s
        r2 = np.maximum(np.sum(d * d, axis=1), cut.to_leaves(cut.radius) ** 2 / 3)
        e = (eye - c) / np.linalg.norm(eye - c, axis=1, keepdims=True)
        cos = np.sum(d * e, axis=1) / np.linalg.norm(d, axis=1)
        want += (I * np.exp(-cut.to_leaves(tau)[:, None] - st.air.sigma_t * np.sqrt(r2)[:, None]) / r2[:, None]
                 * phase_hg(cos, st.cloud.g)[:, None])
    want *= st.cloud.albedo
    np.testing.assert_allclose(gather(tree, st, cuts, taus, eye), want, rtol=3e-5, atol=1e-6 * want.max())


def test_paper_sorted_readback_counts_whole_chords_of_nearer_metaballs():
    from scene.field import chord_integral
    from fastpath.paper.transmittance import optical_depth_sorted_billboards
    c = np.array([[1.0, 0, 0], [2.0, 0, 0], [3.0, 0, 0]])
    q = np.array([1.0, 2.0, 4.0])
    tau = optical_depth_sorted_billboards(np.zeros(3), c, c, q, 0.4, 1.0, own=np.arange(3))
    full = chord_integral(0.0, 0.4)
    np.testing.assert_allclose(tau, [0.0, full, 3 * full])


def test_shell_splat_is_closer_to_the_integral_than_the_papers_sorted_readback(gl_ctx, tiny_storm, tree):
    """Measured on tiny (all sources, 150 metaballs each): mean |ΔT| 1.2e-2 for the paper's readback
    (whole chords of every nearer metaball), 1.4e-4 for the shells (chords split by distance)."""
    from fastpath.paper.transmittance import optical_depth_sorted_billboards
    st, lv = tiny_storm, tree.leaves
    tex = chord_texture(gl_ctx)
    kern = SplatKernel(gl_ctx, tex, KernelSettings(face_size=128, shells=32))
    paper, ours = [], []
    try:
        for k in (0, 5, 9):
            s = st.sources.position[k]
            cut = lod.select(tree, s, st.sources.intensity[k], 0.0)
            sel = np.random.default_rng(k).choice(len(cut), 150, replace=False)
            Te = np.exp(-optical_depth_oracle(s, cut.centres[sel], lv.centres, lv.q, lv.radius, st.cloud.kappa))
            pap = optical_depth_sorted_billboards(s, cut.centres[sel], lv.centres, lv.q, lv.radius, st.cloud.kappa,
                                                  own=cut.node[sel])
            paper.append(np.abs(np.exp(-pap) - Te))
            ours.append(np.abs(np.exp(-kern.optical_depth([s], [cut], st.cloud.kappa)[0][sel]) - Te))
    finally:
        tex.release()
    assert np.concatenate(ours).mean() < 0.2 * np.concatenate(paper).mean()
