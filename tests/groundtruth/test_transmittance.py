"""The cloud's ratio-tracked transmittance (groundtruth.estimators.shared.Medium.cloud_tr) against a NumPy
quadrature of the same trilinear grid, with and without the tracker's Russian roulette."""

import numpy as np
import pytest

import scene

LANES = 1 << 15


@pytest.fixture
def thick(mitsuba_variant, tiny_scene):
    from groundtruth.volume import sample_cloud
    storm = scene.build_storm(scene.with_overrides(tiny_scene, {"cloud.kappa": 2.0}))
    return storm, sample_cloud(storm, 2)


def _rays(vol, n_rays=6):
    """Rays from a point outside the box through points inside it (NumPy origins and unit directions): at
    κ = 2 their optical depths run from 0.3 to 7."""
    rng = np.random.default_rng(4)
    o = vol.lo - 0.3 * (vol.hi - vol.lo)
    targets = vol.lo + (vol.hi - vol.lo) * rng.uniform(0.3, 0.7, (n_rays, 3))
    d = targets - o
    return np.broadcast_to(o, d.shape), d / np.linalg.norm(d, axis=1, keepdims=True)


def _exact(storm, vol, o, d, n=4000):
    """exp(−κ ∫ ρ dt) through the whole box by the midpoint rule."""
    t0, t1 = (vol.lo - o) / d, (vol.hi - o) / d
    tn, tf = max(np.minimum(t0, t1).max(), 0.0), np.maximum(t0, t1).min()
    dt = (tf - tn) / n
    pts = o + (tn + (np.arange(n) + 0.5) * dt)[:, None] * d
    inside = np.all((pts >= vol.lo) & (pts <= vol.hi), axis=1)
    return float(np.exp(-storm.cloud.kappa * (vol.interpolate(pts) * inside).sum() * dt))


def _tracked(storm, vol, o, d, q0):
    import drjit as dr
    import mitsuba as mi

    from groundtruth.estimators.shared import Medium
    med = Medium(storm, vol, tr_roulette=q0)
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(7, LANES)
    tr = med.cloud_tr(mi.Point3f(*[float(v) for v in o]), mi.Vector3f(*[float(v) for v in d]),
                      mi.Float(dr.inf), sampler, mi.Bool(True))
    return np.asarray(tr, dtype=np.float64)


@pytest.mark.parametrize("q0", [0.0, 0.05])
def test_ratio_tracking_is_unbiased_with_and_without_its_roulette(thick, q0):
    storm, vol = thick
    os_, ds = _rays(vol)
    acted = 0
    for o, d in zip(os_, ds):
        exact = _exact(storm, vol, o, d)
        t = _tracked(storm, vol, o, d, q0)
        se = t.std() / np.sqrt(t.size)
        assert abs(t.mean() - exact) < 4 * se + 1e-3 * exact, (o, d, t.mean(), se, exact)
        acted += exact < q0 and np.mean(t == 0) > 0.5
    if q0 > 0:
        assert acted >= 1  # the roulette ended most lanes of a ray whose T is below q0


def test_the_roulette_must_be_a_probability(mitsuba_variant, tiny_storm):
    from groundtruth.estimators.shared import Medium
    with pytest.raises(ValueError, match="tr_roulette"):
        Medium(tiny_storm, None, tr_roulette=1.0)
