"""The white furnace (experiments.furnace): a closed conservative scene under a uniform sky, whose image must
be the sky's radiance, for each reference estimator and stock volpath."""

import numpy as np
import pytest

import scene
from experiments.furnace import SKY, furnace_scene, render_furnace, summarise


@pytest.fixture(scope="module")
def furnace_storm(tiny_scene):
    return scene.build_storm(furnace_scene(tiny_scene))


def test_furnace_is_closed_and_conservative(furnace_storm):
    s = furnace_storm.scene
    a, g = s.atmosphere, s.ground
    assert a.bounded and g.enabled and g.extent == a.extent and a.bottom < g.height
    assert g.height < s.camera.position[2] and g.height < s.cloud.box_min[2]
    np.testing.assert_allclose(furnace_storm.air.sigma_s, furnace_storm.air.sigma_t)
    assert tuple(s.cloud.albedo) == (1.0, 1.0, 1.0) and tuple(g.albedo) == (1.0, 1.0, 1.0)
    assert tuple(a.sky_radiance) == SKY and not s.sun.enabled and furnace_storm.n_metaballs > 0


@pytest.mark.parametrize("integrator, sampling, rr_depth", [
    ("equiangular", "product", None), ("equiangular", "hybrid", None), ("equiangular", "directed", None),
    ("equiangular", "vpl", None), ("volpath", "", 1_000_000)])
def test_the_image_is_the_sky(mitsuba_variant, furnace_storm, integrator, sampling, rr_depth):
    """The image mean per channel within 4 standard errors of the passes, and 6 %, of L_sky (the passes'
    spread, not the per-pixel variance: the walks through an albedo-1 cloud are heavy-tailed). Stock
    volpath runs without Russian roulette: its 0.95 survival cap gives an infinite variance at albedo 1
    (its sample means read low: 0.93–0.94, z −5.4, at this size with it)."""
    images, var, _ = render_furnace(furnace_storm, integrator, sampling, width=16, height=12, spp=16, passes=8,
                                    rr_depth=rr_depth)
    res = summarise(images, var)
    assert max(abs(z) for z in res["z"]) < 4.0, res
    np.testing.assert_allclose(res["ratio"], 1.0, atol=0.06)
