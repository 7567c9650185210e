"""The light-directed next event (:mod:`groundtruth.estimators.directed`) at a cloud vertex next to a source.

A next event's segment that passes a light at h = r sin α has an estimate ∝ 1/h, and a direction from the
phase function alone comes within α of the light with probability ∝ α²: the estimate's second moment
diverges logarithmically. The light-directed density (∝ 1 / sin α) cancels the 1/h, in the cloud as in the air.
"""

import numpy as np
import pytest

import scene

N = 1 << 17
"""Next events drawn at the vertex."""


def _next_events(variant, tiny_scene, p_directed: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """N next events from one cloud vertex 36 m from the source with the densest cloud around it, on tiny
    with κ = 50 km⁻¹ (a mean free path of about 10 m there): (weight × the segment's estimate, channel means,
    W km⁻² sr⁻¹; sin α of each direction to that source)."""
    import drjit as dr
    import mitsuba as mi

    from groundtruth.backend import use_variant
    from groundtruth.equiangular import equiangular_scene
    from groundtruth.volume import sample_cloud
    use_variant(variant)
    storm = scene.build_storm(scene.with_overrides(tiny_scene, {"cloud.kappa": 50.0, "camera.width": 4,
                                                                "camera.height": 4}))
    _, keep = equiangular_scene(storm, sample_cloud(storm, 2), scattering="multiple", width=4, height=4, spp=1,
                                sampling="hybrid", options={"p_directed": p_directed})
    integ = keep[0]
    med = integ.medium
    pos = np.stack([np.asarray(c, dtype=np.float64) for c in (integ.lights.pos.x, integ.lights.pos.y,
                                                               integ.lights.pos.z)], axis=-1)
    rho = np.asarray(med.rho(mi.Point3f(*pos.T.astype(np.float32)), True), dtype=np.float64)
    src = pos[int(np.argmax(rho))]
    vertex = src + 0.036 * np.array([0.6, -0.8, 0.0])
    x = mi.Point3f(*[dr.full(mi.Float, float(c), N) for c in vertex])
    d = mi.Vector3f(0.0, 1.0, 0.0)
    act = dr.full(mi.Bool, True, N)
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(seed, N)
    _, sig_s, sc = med.scattering(x, 0.0, act)
    assert float(np.asarray(dr.mean(sc))[0]) > 0.9 * float(np.asarray(dr.mean(sig_s))[0])  # a cloud vertex
    we, _, weight, _ = integ.sample_component(x, d, sig_s, sc, sampler, act, directed=True)
    labels = (mi.Float(float("inf")), mi.Bool(False), mi.Float(0.0), mi.Point3f(*storm.scene.camera.position))
    est = integ._estimate(x, we, sampler, act, med.ground_t(x, we), med.air_exit(x, we), labels)  # all of it
    w = np.stack([np.asarray(c, dtype=np.float64) for c in (we.x, we.y, we.z)], axis=-1)
    to_src = (src - vertex) / np.linalg.norm(src - vertex)
    return np.asarray(dr.mean(weight * est), dtype=np.float64), np.linalg.norm(np.cross(w, to_src), axis=1)


_DRAWN: dict = {}


@pytest.fixture
def next_events(mitsuba_variant, tiny_scene):
    """The next events of phase sampling alone (p_directed 0) and of the default mixture (0.5), drawn once
    per variant."""
    if mitsuba_variant not in _DRAWN:
        _DRAWN[mitsuba_variant] = {p: _next_events(mitsuba_variant, tiny_scene, p, 7) for p in (0.0, 0.5)}
    return _DRAWN[mitsuba_variant]


def test_the_light_directed_density_keeps_the_same_mean_in_the_cloud(next_events):
    (a, _), (b, _) = next_events[0.0], next_events[0.5]
    se = np.sqrt(a.var(ddof=1) / N + b.var(ddof=1) / N)
    assert abs(b.mean() - a.mean()) < 4.0 * se, (a.mean(), b.mean(), se)


def test_cloud_vertices_draw_directions_toward_a_near_source(next_events):
    """Within α < 0.01 of the source, the mixture draws ∝ α (p_directed P(k) α / π of the draws), phase
    sampling alone ∝ α²."""
    near = {p: int(np.sum(sin_a < 0.01)) for p, (_, sin_a) in next_events.items()}
    # measured 237 against 7; the bound takes P(k) ≥ 0.5 for the source 36 m away (the next is 0.2 km)
    assert near[0.5] > 0.5 * 0.5 * 0.01 / np.pi * N, near
    assert near[0.5] > 10 * max(near[0.0], 1), near
