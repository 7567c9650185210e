"""The light tracer's weight windows (groundtruth.estimators.weight_window): their parts against plain
NumPy, and the windowed light tracer against the plain one on the same scene: windows move the variance,
never the mean."""

import numpy as np
import pytest

import scene

from ..stats import assert_same_mean
from .test_light_tracing import _setup, batch_stats


def test_later_sums_match_a_loop():
    from groundtruth.estimators.weight_window import _later_sums
    rng = np.random.default_rng(3)
    lane = np.sort(rng.integers(0, 40, 300))
    value = rng.random(300)
    want = np.array([value[i + 1:][lane[i + 1:] == lane[i]].sum() for i in range(300)])
    np.testing.assert_allclose(_later_sums(lane, value), want, rtol=1e-12, atol=1e-12)


def test_cells_agree_between_numpy_and_drjit(mitsuba_variant):
    import mitsuba as mi

    from groundtruth.backend import use_variant
    use_variant(mitsuba_variant)
    from groundtruth.estimators.weight_window import WeightWindows, grid_shape
    lo, hi = np.array([-2.0, -1.0, 0.5]), np.array([2.0, 1.0, 2.5])
    shape = grid_shape(lo, hi, 8)
    assert shape == (8, 4, 4)
    win = WeightWindows(lo, hi, shape, np.ones(int(np.prod(shape)) + 1))
    x = np.random.default_rng(1).uniform(lo - 0.5, hi + 0.5, (500, 3))
    got = np.asarray(win._cell(mi.Point3f(*(x[:, k].astype(np.float32) for k in range(3)))))
    want = win.cells(x.astype(np.float32).astype(np.float64))
    assert (want == np.prod(shape)).any() and (want < np.prod(shape)).any()
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("r", [0.1, 0.3, 1.0, 1.9, 2.6, 7.3, 16.5, 40.0])
def test_copies_keep_the_weight_in_expectation(mitsuba_variant, r):
    """E[n · scale] = 1 for every ratio r: left alone within [LOW, HIGH], split or rouletted outside; an
    inactive lane has no copy."""
    import mitsuba as mi

    from groundtruth.backend import use_variant
    use_variant(mitsuba_variant)
    from groundtruth.estimators import weight_window as ww
    win = ww.WeightWindows([0, 0, 0], [1, 1, 1], (1, 1, 1), np.array([r, r]))
    lanes = 200_000
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(7, lanes)
    x = mi.Point3f(0.5, 0.5, 0.5)
    active = np.arange(lanes) % 10 != 0
    n, scale = win.copies(x, mi.Float(1.0), sampler, mi.Bool(active))
    n, scale = np.asarray(n, dtype=np.float64), np.asarray(scale, dtype=np.float64)
    assert (n[~active] == 0).all()
    n, scale = n[active], scale[active]
    kept = n * scale
    if ww.LOW <= r <= ww.HIGH:
        assert (n == 1).all() and (scale == 1).all()
    else:
        assert n.max() <= ww.MAX_COPIES
        assert abs(kept.mean() - 1.0) < 4.0 * kept.std() / np.sqrt(kept.size) + 1e-6, (kept.mean(), r)


def _windowed(tiny_scene, variant, depth, overrides=None):
    from groundtruth.backend import use_variant
    from groundtruth.equiangular import equiangular_scene, scene_options
    use_variant(variant)
    storm, vol = _setup(tiny_scene, overrides or {})
    # the windows as measured: at the collisions alone (test_track_length checks the flights' connections)
    opts = {**scene_options(storm, vol, "vpl"), "weight_windows": True, "track_samples": 0}
    _, keep = equiangular_scene(storm, vol, scattering="multiple", width=16, height=12, spp=4, seed=0,
                                max_depth=depth, sampling="vpl", options=opts)
    return storm, keep[0]


def _batches(integ, storm, photons, batches, seed, depth, windows):
    from groundtruth.estimators.light_tracing import PinholeSplat, trace_photons
    splat = PinholeSplat(storm.scene.camera, 16, 12)
    return np.stack([trace_photons(integ, splat, photons, seed + b, max_depth=depth, partition=True,
                                   near=integ.near, windows=windows) for b in range(batches)])


def _spy(monkeypatch, owner, name):
    """Wrap ``owner.name`` for the test: the list returned receives each call's result."""
    seen, f = [], getattr(owner, name)

    def g(*args, **kw):
        seen.append(f(*args, **kw))
        return seen[-1]
    monkeypatch.setattr(owner, name, g)
    return seen


@pytest.mark.parametrize("depth", [3, 4, -1])
def test_windows_keep_the_light_tracers_mean(mitsuba_variant, tiny_scene, depth, monkeypatch):
    """On tiny's cloud, orders ≤ 2, ≤ 3 and all: the windowed light tracer's image against the plain one's,
    per pixel and image sum, with the windows its own pilot learned."""
    from groundtruth.estimators import light_tracing
    storm, integ = _windowed(tiny_scene, mitsuba_variant, depth)
    assert integ.windows is not None
    table = integ.windows.table
    assert table.min() < 0.5 * table.max()  # the importance differs across the cloud
    ref, var_ref, var_sum_ref = batch_stats(_batches(integ, storm, 40_000, 8, 11, depth, None))
    queues = _spy(monkeypatch, light_tracing, "_split_generation")
    test, var, var_sum = batch_stats(_batches(integ, storm, 10_000, 8, 31, depth, integ.windows))
    assert ref.sum() > 0 and sum(len(q) for q in queues) > 0  # photons were split
    assert_same_mean(ref, test, var, var_ref, var_sum=var_sum + var_sum_ref)


def test_pilot_is_deterministic_and_a_full_queue_changes_nothing(mitsuba_variant, tiny_scene, monkeypatch):
    """The same seed learns the same windows; a generation whose queue overflows is walked again with the
    same numbers, so the image is the one a queue with room gives (to the rounding of atomic adds)."""
    from groundtruth.estimators import light_tracing
    storm, integ = _windowed(tiny_scene, mitsuba_variant, -1)
    _, again = _windowed(tiny_scene, mitsuba_variant, -1)
    np.testing.assert_array_equal(integ.windows.table, again.windows.table)
    roomy = _batches(integ, storm, 2000, 1, 5, -1, integ.windows)
    from groundtruth.estimators.records import Records
    monkeypatch.setattr(light_tracing, "QUEUE_ROOM", 0)
    overflows = _spy(monkeypatch, Records, "overflowed")
    tight = _batches(integ, storm, 2000, 1, 5, -1, integ.windows)
    assert any(overflows)
    np.testing.assert_allclose(roomy, tight, rtol=1e-5, atol=0)  # atomic float adds in any order


def test_weight_windows_setting_is_validated():
    with pytest.raises(scene.SceneError, match="weight_windows"):
        scene.ReferenceSettings(sampling="product", integrator="equiangular", weight_windows=True)
    with pytest.raises(scene.SceneError, match="weight_windows"):
        scene.ReferenceSettings(sampling="vpl", integrator="equiangular", weight_windows=1)


def test_learn_refuses_an_empty_pilot():
    from groundtruth.estimators.weight_window import PILOT_FIELDS, learn
    with pytest.raises(ValueError, match="no photon vertex"):
        learn(np.zeros((0, PILOT_FIELDS)), np.ones((4, 4, 3)), 100, [0, 0, 0], [1, 1, 1])
