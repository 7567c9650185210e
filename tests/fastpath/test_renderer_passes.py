"""FastRenderer as a list of passes over one frame context, with one precompute cache (issue 28)."""

import numpy as np
import pytest

import scene
from fastpath.passes import PrecomputeCache, default_passes
from fastpath.renderer import FastRenderer
from fastpath.paper.transmittance import RaymarchKernel

W, H = 24, 18


@pytest.fixture()
def march_storm(tiny_storm):
    """tiny with the ray-marching kernel: its density volume is a GL object the cache owns."""
    return scene.with_fastpath(tiny_storm, transmittance="raymarch")


def test_render_runs_the_passes_in_order_and_times_each(gl_ctx, march_storm):
    r = FastRenderer(gl_ctx)
    ran = []
    for p in r.passes:
        run = p.run
        p.run = lambda fc, run=run, name=p.name: (ran.append(name), run(fc))[1]
    frame = r.render(march_storm, W, H)
    # tiny has a cloud, no ground and no sky: those two passes do not apply
    assert ran == ["table", "cloud_light", "view", "strokes"]
    assert list(frame.pass_times) == ran
    assert all(t >= 0.0 for t in frame.pass_times.values())
    assert sum(frame.pass_times.values()) <= frame.times["total"]
    assert [p.name for p in default_passes()] == ["table", "cloud_light", "view", "strokes", "ground", "sky"]


def test_the_cache_is_reused_by_a_second_frame_of_the_storm(gl_ctx, march_storm):
    r = FastRenderer(gl_ctx)
    first = r.render(march_storm, W, H)
    second = r.render(march_storm, W, H)
    assert second.times["table"] == 0.0 and second.times["octree"] == 0.0 and second.times["volume"] == 0.0
    assert r.table(march_storm, march_storm.scene.fastpath.table_spacing)[1] == 0.0
    np.testing.assert_array_equal(first.composite, second.composite)


def test_release_frees_the_cache_and_a_later_frame_is_the_same(gl_ctx, march_storm, monkeypatch):
    r = FastRenderer(gl_ctx)
    a = r.render(march_storm, W, H)
    sizes = r.cache.sizes()
    assert sizes["table"] == sizes["octree"] == sizes["volume"] == 1
    released = []
    real = RaymarchKernel.release
    monkeypatch.setattr(RaymarchKernel, "release", lambda self: (released.append(self), real(self))[1])
    kernel, _ = r.kernel(march_storm, "raymarch")
    r.release()
    assert released == [kernel]
    assert not any(r.cache.sizes().values())
    b = r.render(march_storm, W, H)
    assert b.times["table"] > 0.0 and b.times["volume"] > 0.0  # made again
    for k in a.layers:
        np.testing.assert_array_equal(a.layers[k], b.layers[k])


def test_a_keep_latest_slot_holds_one_entry(gl_ctx):
    cache = PrecomputeCache(gl_ctx)
    cache.put("sky_inputs", 1, "a")
    cache.put("sky_inputs", 2, "b")
    cache.put("table", 1, "a")
    cache.put("table", 2, "b")
    assert cache.sizes()["sky_inputs"] == 1 and cache.peek("sky_inputs", 2) == "b"
    assert cache.sizes()["table"] == 2
    value, dt = cache.get("table", 1, lambda: pytest.fail("a cached entry is not made again"))
    assert value == "a" and dt == 0.0


def test_a_frame_is_the_sum_of_its_lightning_and_its_sky(gl_ctx, tiny_scene):
    """Radiance is linear in the emitters: the storm under a sky is its lightning alone (no sky) plus the sky
    alone (:func:`scene.storm.unlit`), pass by pass, as the flight's frames between flashes assume."""
    sky = {"atmosphere.bounded": True, "atmosphere.top": 12.0, "atmosphere.extent": 50.0}
    both = scene.build_storm(scene.with_overrides(tiny_scene, {**sky, "atmosphere.sky_radiance": [0.02, 0.03, 0.05]}))
    lightning = scene.build_storm(scene.with_overrides(tiny_scene, sky))
    r = FastRenderer(gl_ctx)
    a, b, c = (r.render(s, W, H).composite for s in (both, lightning, scene.unlit(both)))
    assert c.max() > 0.0 and (b - c).max() > 0.0
    np.testing.assert_allclose(a, b + c, rtol=1e-5, atol=1e-6 * float(a.max()))  # measured 1.2e-7: float32 rounding
