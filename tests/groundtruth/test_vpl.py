"""The virtual point lights (groundtruth.estimators.vpl): the gather against the path tracer's double
scattering, and the vpl estimator's three parts against the product path tracer."""

import numpy as np
import pytest

import scene

from ..stats import assert_same_mean
from .test_light_tracing import _path_traced, _setup, batch_stats, thin_cloud_parts


def _gathered(integ, storm, photons, seed, *, max_depth, width=16, height=12):
    """The gather's image, its per-pixel variance and its image sum's (:func:`.test_light_tracing.batch_stats`)."""
    from groundtruth.estimators.vpl import gathered_batches
    return batch_stats(np.stack(gathered_batches(integ, storm.scene.camera, width, height, photons, seed,
                                                 max_depth=max_depth)))


def test_gather_is_the_double_scattering_the_path_tracer_gives_away(mitsuba_variant, tiny_scene):
    """Without a cloud the gather has every path of order 2 whose first vertex lies at D or farther: the vpl
    path tracer plus the gather is the product path tracer's orders ≤ 2, pixel by pixel, and the gather
    carries a real share. (D > 0 keeps the lights near the eye out: there each one's 1/h covers the whole
    image, a heavy tail that the spread of 8 batches understates.)"""
    from groundtruth.backend import use_variant
    use_variant(mitsuba_variant)
    storm, vol = _setup(tiny_scene, {"cloud.generator": "none"})
    two, var_two, _ = _path_traced(storm, vol, 2048, 1, max_depth=3)
    one, _, _ = _path_traced(storm, vol, 256, 2, max_depth=2)
    pt, var_pt, integ = _path_traced(storm, vol, 1024, 3, max_depth=3, sampling="vpl", options={"near": 1.0})
    g, var_g, var_sum_g = _gathered(integ, storm, 16000, 5, max_depth=3)
    assert g.sum() > 0.3 * one.sum()  # measured: 0.70 of single scattering
    assert_same_mean(two, pt + g, var_pt + var_g, var_two, var_sum=var_pt.sum() + var_sum_g + var_two.sum())


@pytest.mark.parametrize("depth", [3, -1])
def test_vpl_matches_the_path_tracer(mitsuba_variant, tiny_scene, depth):
    """The vpl estimator (its path tracer, the light tracer and the gather) against the product path tracer,
    cloud and air, on a cloud thin enough (κ = 1 km⁻¹) for the path tracer to converge: a path counted
    twice or missed by the partition shows here."""
    p = thin_cloud_parts(mitsuba_variant, tiny_scene, depth, "vpl")
    g, var_g, var_sum_g = _gathered(p.integ, p.storm, 8000, 31, max_depth=depth)
    assert g.sum() > 0.05 * p.ref.sum()  # the gather carries a real share (measured: 20 % at depth 3)
    assert_same_mean(p.ref, p.pt + p.lt + g, p.var_pt + p.var_lt + var_g, p.var_ref,
                     var_sum=p.var_pt.sum() + p.var_sum_lt + var_sum_g + p.var_sum_ref)


GROUND = {"ground.enabled": True, "ground.albedo": [0.3, 0.2, 0.1], "ground.extent": 50.0,
          "camera.look_at": [0.0, 0.0, 1.2]}
SUNSET = {"atmosphere.bounded": True, "atmosphere.top": 8.0, "atmosphere.extent": 60.0,
          "atmosphere.sky_radiance": [0.02, 0.04, 0.08], "sun.enabled": True, "sun.elevation_deg": 10.0,
          "sun.azimuth_deg": 60.0}


@pytest.mark.parametrize("over", [GROUND, {**GROUND, **SUNSET}], ids=["ground", "sunset-over-ground"])
def test_vpl_matches_the_path_tracer_over_the_ground_and_at_sunset(mitsuba_variant, tiny_scene, over):
    """As above at every order, with the ground (its hits are virtual lights; the pairs end on it) and with
    the bounded air, the sun and the sky (the path tracer keeps their paths whole; the pairs end at the air's
    box)."""
    p = thin_cloud_parts(mitsuba_variant, tiny_scene, -1, "vpl", over)
    g, var_g, var_sum_g = _gathered(p.integ, p.storm, 8000, 31, max_depth=-1)
    assert g.sum() > 0.2 * p.ref.sum()  # measured: 0.50 over the ground, 0.46 at sunset
    assert_same_mean(p.ref, p.pt + p.lt + g, p.var_pt + p.var_lt + var_g, p.var_ref,
                     var_sum=p.var_pt.sum() + p.var_sum_lt + var_sum_g + p.var_sum_ref)


def test_the_gather_in_chunks_is_the_gather_at_once(mitsuba_variant, tiny_scene, monkeypatch):
    """The gather runs PAIRS_PER_KERNEL ray–light pairs at a time; in chunks of five rays it gives the same
    image (its random numbers are keyed by global ray and pair indices), with the lights drawn (8 a ray, from
    more), also without a cloud, the ground or a bounded air (where no ray's segment end depends on it)."""
    from groundtruth.backend import use_variant
    from groundtruth.estimators import vpl
    use_variant(mitsuba_variant)
    storm, vol = _setup(tiny_scene, {"cloud.generator": "none"})
    _, _, integ = _path_traced(storm, vol, 4, 3, max_depth=-1, sampling="vpl", options={"near": 1.0})
    gather, counts = vpl.gather, []

    def drawing(integ, splat, lights, n, seed):
        counts.append(len(lights))
        return gather(integ, splat, lights, n, seed, per_ray=8)
    monkeypatch.setattr(vpl, "gather", drawing)
    at_once = np.stack(vpl.gathered_batches(integ, storm.scene.camera, 16, 12, 2000, 5, max_depth=-1))
    monkeypatch.setattr(vpl, "PAIRS_PER_KERNEL", 5 * 8)
    chunked = np.stack(vpl.gathered_batches(integ, storm.scene.camera, 16, 12, 2000, 5, max_depth=-1))
    assert at_once.sum() > 0 and min(counts) > 8
    np.testing.assert_allclose(chunked, at_once, rtol=1e-6)


def _bounds_oracle(pos, wbar, eye, d, t_end):
    """The light draw's bounds b_j (rays × lights) in float64 NumPy, as two angles: W̄_j (θ_b − θ_a) / h."""
    rel = pos - eye
    t0 = d @ rel.T
    h = np.sqrt(np.maximum((rel * rel).sum(axis=1)[None, :] - t0 * t0, 1e-14))
    return wbar[None, :] * (np.arctan2(t_end[:, None] - t0, h) - np.arctan2(-t0, h)) / h


def test_the_light_draw_is_stratified_in_the_bounds_of_a_numpy_oracle(mitsuba_variant):
    """The Dr.Jit light draw against the bounds computed in NumPy: each draw's weight is 1 / (k P(j)) with
    P(j) = b_j / Σ b, a ray's k draws are stratified (light j is drawn within 2 of k P(j) times, in order),
    a light with k P(j) > 2 is always drawn, and a ray with no bound (t_end = 0) weighs 0. Over many copies
    of one ray each light is drawn k P(j) times on average, which holds only if every stratum is jittered
    apart (one ξ for all strata, or ξ = ½, fails it where k P(j) < 1)."""
    import mitsuba as mi

    from groundtruth.backend import use_variant
    from groundtruth.estimators import vpl
    use_variant(mitsuba_variant)
    rng = np.random.default_rng(3)
    n, rays, k = 300, 40, 16
    pos = rng.normal(size=(n, 3)) * [4.0, 4.0, 2.0] + [0.0, 10.0, 1.0]
    wbar = rng.random(n) ** 3
    eye = np.array([0.0, 0.0, 1.0])
    d = rng.normal(size=(rays, 3)) * 0.2 + [0.0, 1.0, 0.0]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t_end = np.where(np.arange(rays) % 3 == 0, np.inf, rng.uniform(2.0, 20.0, rays))
    t_end[-1] = 0.0
    p3 = lambda a, cls: cls(*np.asarray(a, dtype=np.float32).T)  # noqa: E731
    j, w = vpl._draw_lights(p3(pos, mi.Point3f), mi.Float(wbar.astype(np.float32)), mi.Point3f(*eye.tolist()),
                            p3(d, mi.Vector3f), mi.Float(t_end.astype(np.float32)), k, vpl._rng(1, 7, 0, rays))
    j, w = np.asarray(j).reshape(rays, k), np.asarray(w).reshape(rays, k)
    b = _bounds_oracle(pos, wbar, eye, d, np.minimum(t_end, 1e30))
    p = b / b.sum(axis=1, keepdims=True).clip(1e-300)
    live = slice(0, rays - 1)
    # measured 1.3e-6: float32 bounds against the oracle's float64
    np.testing.assert_allclose(w[live], 1.0 / (k * np.take_along_axis(p[live], j[live], axis=1)), rtol=1e-5)
    assert np.all(np.diff(j[live], axis=1) >= 0)
    counts = np.stack([np.bincount(r, minlength=n) for r in j[live]])
    assert np.abs(counts - k * p[live]).max() < 2.0
    assert (k * p[live] > 2.0).any() and (counts[k * p[live] > 2.0] >= 1).all()
    assert np.all(w[-1] == 0.0)
    copies = 4000
    jc, _ = vpl._draw_lights(p3(pos, mi.Point3f), mi.Float(wbar.astype(np.float32)), mi.Point3f(*eye.tolist()),
                             p3(np.repeat(d[:1], copies, axis=0), mi.Vector3f),
                             mi.Float(np.full(copies, t_end[0], dtype=np.float32)), k, vpl._rng(2, 7, 0, copies))
    mean = np.bincount(np.asarray(jc), minlength=n) / copies
    assert np.abs(mean - k * p[0]).max() < 0.05  # a count's std ≤ ½: the mean's is ≤ 0.008


def test_vpl_photons_is_validated():
    with pytest.raises(scene.SceneError, match="vpl_photons"):
        scene.ReferenceSettings(vpl_photons=4)


def test_first_occupied_is_where_a_ray_first_meets_a_cell_that_may_hold_cloud(mitsuba_variant, tiny_scene):
    """The occupancy grid's traversal against a NumPy march in steps of a fiftieth of a cell, on rays from
    outside and inside the cloud's box; before that point the interpolated density is exactly 0."""
    import mitsuba as mi

    from groundtruth.backend import use_variant
    from groundtruth.estimators.shared import OCCUPANCY_BLOCK, Medium, occupancy
    use_variant(mitsuba_variant)
    storm, vol = _setup(tiny_scene, {})
    med = Medium(storm, vol)
    occ = occupancy(vol.rho, OCCUPANCY_BLOCK)
    assert 0.1 < occ.mean() < 0.9  # both kinds of cell on these rays
    rng = np.random.default_rng(4)
    centre, size = 0.5 * (vol.lo + vol.hi), vol.hi - vol.lo
    o = centre + (rng.random((300, 3)) - 0.5) * size * np.where(np.arange(300)[:, None] < 150, 2.5, 0.9)
    d = rng.normal(size=(300, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    got = np.asarray(med.first_occupied(mi.Point3f(*o.T.astype(np.float32)), mi.Vector3f(*d.T.astype(np.float32))))
    cell = vol.cell * OCCUPANCY_BLOCK
    step = cell.min() / 50
    ts = np.arange(0.0, 3.0 * size.max(), step)
    for i in range(len(o)):
        p = o[i] + ts[:, None] * d[i]
        inside = np.all((p >= vol.lo) & (p <= vol.hi), axis=1)
        idx = np.clip(((p - vol.lo) / cell).astype(int), 0, np.array(occ.shape) - 1)
        hit = inside & occ[idx[:, 0], idx[:, 1], idx[:, 2]]
        expect = ts[np.argmax(hit)] if hit.any() else np.inf
        if np.isinf(expect):
            assert np.isinf(got[i]) or got[i] > ts[-1] - step, (i, got[i])
        else:
            assert abs(got[i] - expect) <= 1.5 * step, (i, got[i], expect)
        before = ts < min(got[i], ts[-1])
        assert np.all(vol.interpolate(p[before]) == 0.0)


def test_a_vpl_reference_pass_adds_the_gather(mitsuba_variant, tiny_scene, tmp_path, monkeypatch):
    """Through the reference's passes (groundtruth.reference): a multiple-scattering vpl reference renders,
    keyed apart from the hybrid's, and its image sum agrees with the hybrid's."""
    from groundtruth.reference import ReferenceSettings, reference
    monkeypatch.setenv("TESTBED_CACHE", str(tmp_path))
    storm = scene.build_storm(scene.with_overrides(tiny_scene, {"camera.width": 16, "camera.height": 12,
                                                                "cloud.kappa": 1.0}))
    refs = {}
    for sampling in ("hybrid", "vpl"):
        st = ReferenceSettings(scattering="multiple", integrator="equiangular", sampling=sampling, spp=64,
                               passes=2, width=16, height=12, variant=mitsuba_variant, vpl_photons=2000)
        refs[sampling] = reference(storm, st, progress=False)
    h, v = refs["hybrid"], refs["vpl"]
    assert h.path != v.path and "equiangular.vpl" in v.path.name
    diff = v.mean.sum() - h.mean.sum()
    assert abs(diff) < 4.0 * np.sqrt(h.variance.sum() + v.variance.sum()), diff
