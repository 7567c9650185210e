"""Hierarchical impostors (paper §4.3): the Eq. (13) cut, the textures, their reuse, against NumPy oracles."""

import math

import numpy as np
import pytest

import scene
from fastpath.paper import lod
from scene.settings import ImpostorSettings
from fastpath.paper.impostors import ImpostorCache, auto_texture_size, sphere_in_frustum, view_cut
from fastpath.oracles.impostors import impostor_view_oracle
from fastpath.paper.octree import build_octree


@pytest.fixture(scope="module")
def tree(tiny_storm):
    return build_octree(tiny_storm.field)


def test_eq13_cut_is_the_coarsest_level_that_holds(tiny_storm, tree):
    eye = np.asarray(tiny_storm.scene.camera.position)
    for c in (0.05, 0.1, 0.2, 0.5):
        cut = view_cut(tree, eye, c)
        assert cut.count.sum() == len(tree.leaves)                        # a partition of the leaves
        assert np.all(np.diff(cut.start) > 0)
        r = np.linalg.norm(cut.centres - eye, axis=1)
        imp = cut.level >= 1
        assert np.all(cut.radius[imp] / r[imp] < c)                       # Eq. (13) holds where chosen
        # ... and fails at every ancestor: the parent of a chosen node (or of a leaf) does not satisfy it
        for l, n in zip(cut.level, cut.node):
            if l + 1 <= tree.depth:
                up = tree.levels[l + 1]
                parent = np.searchsorted(up.start, tree.levels[l].start[n], side="right") - 1
                assert up.radius / np.linalg.norm(up.centres[parent] - eye) >= c


def test_frustum_test_keeps_every_visible_sphere(tiny_scene):
    cam = tiny_scene.camera
    rng = np.random.default_rng(3)
    c = rng.uniform(-10, 10, (4000, 3))
    R = rng.uniform(0.05, 1.0, 4000)
    ok = sphere_in_frustum(cam, 64, 48, c, R)
    # brute force: sample points on each sphere; one inside the frustum means the sphere is visible
    from scene.camera import camera_frame
    fr = camera_frame(cam)
    d = rng.normal(size=(64, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    for i in range(len(c)):
        p = c[i] + R[i] * d - fr.origin
        x, y, z = p @ fr.right, p @ fr.up, p @ fr.forward
        inside = (z > 0) & (np.abs(x) < z * fr.tan_half_fov * 64 / 48) & (np.abs(y) < z * fr.tan_half_fov)
        if inside.any():
            assert ok[i]
    assert 0 < ok.mean() < 1


def test_settings_reject_bad_values():
    for kw, field in (({"c_dist": 0.0}, "c_dist"), ({"c_dist": 1.5}, "c_dist"), ({"c_ang_deg": -1.0}, "c_ang_deg"),
                      ({"texture_size": 4}, "texture_size"), ({"crossfade_frames": -1}, "crossfade_frames")):
        with pytest.raises(ValueError, match=field):
            ImpostorSettings(**kw)


def test_auto_texture_size_matches_the_largest_impostor(tiny_scene):
    s = ImpostorSettings(c_dist=0.1)
    size = auto_texture_size(s, tiny_scene.camera, 480)
    px = 480 * 0.1 / math.sqrt(0.99) / math.tan(math.radians(tiny_scene.camera.fov_deg) / 2)
    assert px <= size < 2 * px


def _frame(gl_ctx, storm, tree, settings, cam, w, h, cache=None):
    from fastpath.renderer import FastRenderer
    r = FastRenderer(ctx=gl_ctx)
    cache = cache or r.impostor_cache(settings, cam, h)
    f = r.render(storm, w, h, camera=cam, reuse_lighting=True, impostors=cache)
    return r, cache, f


def test_fresh_impostors_match_the_grouped_oracle(gl_ctx, tiny_storm, tree):
    """Textures made from this eye: the GL view pass equals the oracle that composites each impostor's
    leaves exactly and then the impostors by centre distance (the impostors' only approximation here)."""
    from fastpath.paper.cloud_light import light_cloud
    from fastpath.renderer import FastRenderer

    st = tiny_storm
    cam = st.scene.camera
    w, h = 48, 36
    settings = ImpostorSettings(c_dist=0.2, texture_size=256)
    r = FastRenderer(ctx=gl_ctx)
    cache = r.impostor_cache(settings, cam, h)
    f = r.render(st, w, h, camera=cam, reuse_lighting=True, impostors=cache)
    assert f.info["impostors"]["impostors"] > 3 and f.info["impostors"]["rendered"] == f.info["impostors"]["impostors"]
    # the same plan again, for the oracle (the cache decides deterministically)
    oracle_cache = ImpostorCache(gl_ctx, settings, 256)
    vp = oracle_cache.prepare(tree, cam, w, h, "oracle")
    kernel, _ = r.kernel(st, st.scene.fastpath.transmittance)
    light = light_cloud(tree, st, kernel, np.asarray(cam.position), st.scene.fastpath.epsilon)
    L, T = impostor_view_oracle(cam, w, h, vp, tree.leaves, light.source_term, st.cloud.kappa, st.air.sigma_t)
    rel = np.sum((f.cloud - L) ** 2) / np.sum(L ** 2)
    print("fresh impostors vs grouped oracle: rel MSE", rel)
    assert rel < 2e-4, rel  # measured 1.6e-5 (bilinear texture reads at 256² against exact per-pixel chords)
    assert np.max(np.abs(f.layers["transmittance"][..., 0] - T)) < 0.02  # measured 0.007, at silhouettes
    cache.release()


def test_textures_are_reused_within_c_ang_and_remade_past_it(gl_ctx, tiny_storm, tree):
    st = tiny_storm
    cam = st.scene.camera
    settings = ImpostorSettings(c_dist=0.2, c_ang_deg=5.0, texture_size=32)
    r, cache, f0 = _frame(gl_ctx, st, tree, settings, cam, 32, 24)
    n = f0.info["impostors"]["impostors"]
    assert f0.info["impostors"]["rendered"] == n
    # the same eye: everything reused, and the image is the same
    _, _, f1 = _frame(gl_ctx, st, tree, settings, cam, 32, 24, cache)
    assert f1.info["impostors"]["reused"] == n and f1.info["impostors"]["rendered"] == 0
    np.testing.assert_allclose(f1.cloud, f0.cloud, rtol=1e-5, atol=1e-6 * f0.cloud.max())
    # turn the eye about the cloud's centre by 2° (reuse) and by 30° (every texture remade)
    def turned(deg):
        c = np.array([0.0, 0.0, 3.5])
        p = np.asarray(cam.position) - c
        a = math.radians(deg)
        q = np.array([p[0] * math.cos(a) - p[1] * math.sin(a), p[0] * math.sin(a) + p[1] * math.cos(a), p[2]])
        return scene.CameraSpec(**{**vars(cam), "position": tuple(c + q)})
    _, _, f2 = _frame(gl_ctx, st, tree, settings, turned(2.0), 32, 24, cache)
    s2 = f2.info["impostors"]
    assert s2["reused"] > s2["rendered"]              # most nodes turned by ~2° (the eye moved 2° about the cloud)
    _, _, f3 = _frame(gl_ctx, st, tree, settings, turned(30.0), 32, 24, cache)
    assert f3.info["impostors"]["reused"] == 0
    _, _, f4 = _frame(gl_ctx, st, tree, settings, turned(30.0), 32, 24, cache)
    assert f4.info["impostors"]["reused"] == f4.info["impostors"]["impostors"]
    # a change of lighting invalidates every texture
    vp = cache.prepare(tree, turned(30.0), 32, 24, "other lighting")
    assert len(vp.build) == len(vp.impostors) > 0
    cache.release()


def test_view_cut_is_the_generic_top_down_cut(tiny_storm, tree):
    eye = np.asarray(tiny_storm.scene.camera.position)
    a = view_cut(tree, eye, 0.15)
    b = lod.top_down(tree, lambda lv, n: lv.radius / np.linalg.norm(lv.centres[n] - eye, axis=1) < 0.15)
    np.testing.assert_array_equal(a.start, b.start)
    np.testing.assert_array_equal(a.level, b.level)
