"""The light tracer's track-length connections along a photon's flight outside the occupied cells
(groundtruth.estimators.light_tracing._connect_along) against its connections at the photon's collisions
alone (``track_samples`` 0): the same paths, so the same image (a 10 % error in the flight's weight fails
it: checked by mutation); and the points' frustum clipping against a
NumPy projection."""

import numpy as np
import pytest

from ..stats import assert_same_mean
from .test_eye_lobe import _integrator
from .test_light_tracing import _light_traced, _setup
from .test_vpl import GROUND, SUNSET  # sunset: over the ground, in bounded air with sun and sky


@pytest.mark.parametrize("sampling,depth,over,photons", [
    ("hybrid", 3, {}, 10_000), ("vpl", -1, {}, 10_000), ("vpl", -1, {**GROUND, **SUNSET}, 10_000)],
    ids=["hybrid-3", "vpl", "vpl-sunset"])
def test_the_flight_connection_is_the_collision_connection(mitsuba_variant, tiny_scene, sampling, depth, over,
                                                           photons):
    """On 2×2 blocks and on the image sum, on tiny's cloud in its haze (the air outside the occupied cells
    carries a share of the light tracer's image)."""
    from groundtruth.backend import use_variant
    from groundtruth.estimators.light_tracing import near_distance
    use_variant(mitsuba_variant)
    storm, vol = _setup(tiny_scene, over)
    near = near_distance(storm.scene.camera.position, vol.lo, vol.hi)
    integ = _integrator(storm, vol, sampling, depth, near)
    runs = {}
    for k, n, batches in ((0, 4 * photons, 48), (16, photons, 16)):
        integ.track_samples = k
        runs[k] = _light_traced(integ, storm, n, batches, 11 if k else 211, max_depth=depth, partition=True,
                                near=near)
    (a, var_a, sum_a), (b, var_b, sum_b) = runs[0], runs[16]
    assert b.sum() > 0
    # on 2×2 blocks, and many photons for the collisions: a pixel of the sky holds few of them, and few
    # batches understate their spread
    assert_same_mean(*(_blocks(v) for v in (a, b, var_b, var_a)), var_sum=sum_a + sum_b)


@pytest.mark.parametrize("depth", [3, -1])
def test_every_path_in_haze_is_the_collision_connection(mitsuba_variant, tiny_scene, depth):
    """Without a cloud or the partition (every path whose eye vertex lies at D or farther), where the flight
    connects every vertex and the collisions are common enough to converge: per pixel and channel (the
    air's σ_t differs by channel: T_c / T̄) and on the image sum. A 10 % error in the flight's weight fails it
    (image-sum z 6, checked by mutation)."""
    from groundtruth.backend import use_variant
    from groundtruth.estimators.light_tracing import near_distance
    use_variant(mitsuba_variant)
    storm, vol = _setup(tiny_scene, {"cloud.generator": "none", "air.haze_beta_550": 1.0})
    pos = storm.sources.position
    near = near_distance(storm.scene.camera.position, pos.min(axis=0), pos.max(axis=0))
    integ = _integrator(storm, vol, "product", depth, near)
    runs = {}
    for k in (0, 16):
        integ.track_samples = k
        # many batches: a variance from few makes the per-pixel z heavy-tailed (Student's t)
        runs[k] = _light_traced(integ, storm, 10_000, 64, 13 if k else 213, max_depth=depth, partition=False,
                                near=near)
    (a, var_a, sum_a), (b, var_b, sum_b) = runs[0], runs[16]
    assert b.sum() > 0
    assert_same_mean(a, b, var_b, var_a, var_sum=sum_a + sum_b)


def _blocks(img):
    """Sums over 2×2 pixel blocks of an (H, W, 3) image (or its variance: the pixels' batches are
    independent, and their covariance is the photons' and is in the image sum's variance)."""
    h, w, c = img.shape
    return img.reshape(h // 2, 2, w // 2, 2, c).sum(axis=(1, 3))


def test_clip_line_keeps_the_points_that_project_into_the_image(mitsuba_variant, tiny_scene):
    """Points of random segments inside [s_lo, s_hi] project into the image, those outside do not."""
    import mitsuba as mi

    from groundtruth.backend import use_variant
    from groundtruth.estimators.light_tracing import PinholeSplat
    use_variant(mitsuba_variant)
    storm, _ = _setup(tiny_scene, {})
    splat = PinholeSplat(storm.scene.camera, 16, 12)
    rng = np.random.default_rng(3)
    n = 4000
    o = rng.uniform(-6, 6, (n, 3)) + np.array([0.0, 2.0, 2.0])
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t_max = rng.uniform(0.5, 20.0, n)
    O = mi.Point3f(*(np.ascontiguousarray(o[:, i], dtype=np.float32) for i in range(3)))
    D = mi.Vector3f(*(np.ascontiguousarray(d[:, i], dtype=np.float32) for i in range(3)))
    s_lo, s_hi = splat.clip_line(O, D, mi.Float(t_max.astype(np.float32)))
    s_lo, s_hi = np.asarray(s_lo), np.asarray(s_hi)
    u = rng.uniform(0, 1, n)
    for s, want in (((s_lo + (s_hi - s_lo) * (0.02 + 0.96 * u)), True),
                    (np.where(u < 0.5, s_lo - 0.05 - u, s_hi + 0.05 + u), False)):
        keep = s_hi - s_lo > 0.2 if want else np.ones(n, bool)
        keep &= (s >= 0.0) & (s <= t_max)
        y = o + s[:, None] * d
        Y = mi.Point3f(*(np.ascontiguousarray(y[:, i], dtype=np.float32) for i in range(3)))
        inside = np.asarray(splat.project(Y, mi.Bool(True))[4])
        assert keep.sum() > 200
        assert np.all(inside[keep] == want), np.mean(inside[keep] == want)


def test_first_free_is_where_a_ray_leaves_the_occupied_cells(mitsuba_variant, tiny_scene):
    """Medium.first_free against a fine march of Medium.occupied along random rays from inside and outside the
    cloud's box: every point before it is occupied, the point just past it is not (or it lies at tmax)."""
    import mitsuba as mi

    from groundtruth.backend import use_variant
    use_variant(mitsuba_variant)
    storm, vol = _setup(tiny_scene, {})
    med = _integrator(storm, vol, "hybrid", -1, 1.0).medium
    rng = np.random.default_rng(5)
    n = 3000
    o = rng.uniform(np.asarray(vol.lo) - 0.5, np.asarray(vol.hi) + 0.5, (n, 3))
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    tmax = rng.uniform(0.2, 6.0, n)

    def vec(a, cls):
        return cls(*(np.ascontiguousarray(a[:, i], dtype=np.float32) for i in range(3)))

    t = np.asarray(med.first_free(vec(o, mi.Point3f), vec(d, mi.Vector3f), mi.Float(tmax.astype(np.float32))))
    assert ((t > 0) & (t < tmax)).sum() > 300 and (t == 0).sum() > 300
    for f in np.linspace(0.0, 0.995, 40):  # before it: occupied
        s = np.minimum(t, tmax) * f
        occ = np.asarray(med.occupied(vec(o + s[:, None] * d, mi.Point3f), mi.Bool(True)))
        assert occ[(t > 0) & (s < t - 1e-3)].all()
    past = t < tmax - 2e-3  # just past it: free
    occ = np.asarray(med.occupied(vec(o + (t + 1e-3)[:, None] * d, mi.Point3f), mi.Bool(True)))
    assert not occ[past].any()
