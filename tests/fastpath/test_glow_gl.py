"""The GL glow pass against its NumPy oracle (≤ 1e-4 relative)."""

import numpy as np
import pytest

from fastpath.glow import render_glow
from fastpath.glow_table import build_table, glow_lookup
from scene.camera import pixel_directions


@pytest.mark.parametrize("method", ["splat", "fullscreen"])
@pytest.mark.parametrize("spacing,n_sources", [("uniform", 10), ("quadratic", 10), ("uniform", 500)])
def test_gl_glow_equals_numpy_oracle(gl_ctx, tiny_storm, spacing, n_sources, method):
    cam = tiny_storm.scene.camera
    rng = np.random.default_rng(n_sources)
    if n_sources == len(tiny_storm.sources):
        pos, power = tiny_storm.sources.position, tiny_storm.sources.intensity
    else:  # many sources scattered around the stroke
        pos = tiny_storm.sources.position[rng.integers(0, len(tiny_storm.sources), n_sources)]
        pos = pos + rng.normal(0, 0.5, pos.shape)
        power = rng.uniform(0.1, 2.0, (n_sources, 3))
    tab = build_table(tiny_storm.air, 1.5, 64, 48, spacing)
    got = render_glow(gl_ctx, tab, cam, pos, power, cam.width, cam.height, method=method)
    want = glow_lookup(tab, np.asarray(cam.position), pixel_directions(cam), pos, power)
    assert got.shape == (cam.height, cam.width, 3) and want.max() > 0
    lit = want > 1e-6 * want.max()
    np.testing.assert_allclose(got[lit], want[lit], rtol=1e-4)
    assert np.all(np.abs(got[~lit]) <= 1e-5 * want.max())


def test_splat_footprints_miss_no_pixel(gl_ctx, fig5_scene):
    """Sources far away, near the edges and close to the eye: splat and full screen agree everywhere."""
    import scene as sc
    storm = sc.build_storm(fig5_scene)
    cam = sc.CameraSpec(**{**fig5_scene.camera.__dict__, "width": 96, "height": 64})
    rng = np.random.default_rng(3)
    eye = np.asarray(cam.position)
    pos = np.concatenate([storm.sources.position, eye + rng.normal(0, 1.0, (20, 3)),
                          rng.uniform([-8, -10, 0], [8, 0, 8], (40, 3))])
    power = rng.uniform(0.5, 1.5, (len(pos), 3))
    tab = build_table(storm.air, 1.5, 64, 64)
    a = render_glow(gl_ctx, tab, cam, pos, power, 96, 64, method="splat")
    b = render_glow(gl_ctx, tab, cam, pos, power, 96, 64, method="fullscreen")
    np.testing.assert_allclose(a, b, rtol=2e-5, atol=1e-7 * b.max())
