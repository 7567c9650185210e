"""The light tracer's connection through a lobe vertex (groundtruth.estimators.light_tracing._connect_via_lobe)
against its connection at the photon's own vertex: the same paths, so the same image, on a cloud dense
enough (tiny's κ) for most of the photons' paths to end in it; both at the collisions alone
(``track_samples`` 0: tests/groundtruth/test_track_length.py checks the flights)."""

import numpy as np
import pytest

from ..stats import assert_same_mean
from .test_light_tracing import _light_traced, _setup
from .test_vpl import GROUND


def _integrator(storm, vol, sampling, depth, near):
    from groundtruth.equiangular import equiangular_scene
    _, keep = equiangular_scene(storm, vol, scattering="multiple", width=16, height=12, spp=1, max_depth=depth,
                                sampling=sampling, options={"near": near, "track_samples": 0})
    return keep[0]


@pytest.mark.parametrize("sampling,depth,over,photons,quieter", [
    ("hybrid", 3, {}, 40_000, False), ("hybrid", -1, {}, 120_000, True), ("vpl", -1, {}, 40_000, False),
    ("vpl", -1, GROUND, 40_000, False)], ids=["hybrid-3", "hybrid", "vpl", "vpl-ground"])
def test_the_lobe_connection_is_the_vertex_connection(mitsuba_variant, tiny_scene, sampling, depth, over, photons,
                                                      quieter):
    """Per pixel and on the image sum: a 10 % error in the lobe connection's weight fails it (image-sum z 7
    to 9, checked by mutation)."""
    from groundtruth.backend import use_variant
    from groundtruth.estimators.light_tracing import near_distance
    use_variant(mitsuba_variant)
    storm, vol = _setup(tiny_scene, over)
    near = near_distance(storm.scene.camera.position, vol.lo, vol.hi)
    integ = _integrator(storm, vol, sampling, depth, near)
    runs = {}
    for lobe in (False, True):
        integ.eye_lobe = lobe
        runs[lobe] = _light_traced(integ, storm, photons, 8, 5 if lobe else 105, max_depth=depth, partition=True,
                                   near=near)
    (a, var_a, sum_a), (b, var_b, sum_b) = runs[False], runs[True]
    assert b.sum() > 0
    assert_same_mean(a, b, var_b, var_a, var_sum=sum_a + sum_b)
    if quieter:  # the point of it, on the hybrid's cloud: less per-pixel noise
        ratio = float(np.median(var_b[b > 0] / np.maximum(var_a[b > 0], 1e-30)))
        assert ratio < 0.8, ratio  # measured 0.51 (a probe with other seeds, 40 000 photons)


def test_every_path_through_the_lobe_is_the_vertex_connection(mitsuba_variant, tiny_scene):
    """Without the partition (every path of every label; the cloud alone, since the air near the eye has an
    infinite variance for either connection)."""
    from groundtruth.backend import use_variant
    use_variant(mitsuba_variant)
    storm, vol = _setup(tiny_scene, {"air.density": 0.0})
    integ = _integrator(storm, vol, "product", -1, 0.0)
    runs = {}
    for lobe in (False, True):
        integ.eye_lobe = lobe
        runs[lobe] = _light_traced(integ, storm, 40_000, 8, 7 if lobe else 107, max_depth=-1, partition=False)
    (a, var_a, sum_a), (b, var_b, sum_b) = runs[False], runs[True]
    assert_same_mean(a, b, var_b, var_a, var_sum=sum_a + sum_b)
