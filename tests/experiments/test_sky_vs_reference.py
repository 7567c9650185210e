"""The sunset's air alone: the fast path's sky pass against the Mitsuba references of the same air.

fig6e without its cloud and with its stroke dimmed to nothing (1e-9): what is left is the sun's and the
sky's light in the bounded air. In single scattering the pass is exact for the model but for the midpoint
rule, the sky table's interpolation and the pixel centre standing for the pixel's footprint; with its
higher orders (``fastpath.beyond.sky_transport``: isotropic, from a slab photon Monte Carlo) it is the model's
approximation, measured here. Both references are small and rendered into a temporary cache.
"""

from dataclasses import replace

import numpy as np
import pytest

import scene


def _storm(fig6e):
    return scene.build_storm(scene.with_overrides(fig6e, {"cloud.generator": "none", "strokes.0.intensity": 1e-9}))


def _ratios(storm, settings, sun_ms=None):
    from fastpath.beyond.sky import air_radiance
    from fastpath.beyond.sky_light import sky_table
    from groundtruth.reference import reference
    from scene.camera import pixel_directions
    ref = reference(storm, settings, progress=False).mean.astype(np.float64)
    cam = replace(storm.scene.camera, width=settings.width, height=settings.height)
    fast = air_radiance(storm, cam.position, pixel_directions(cam), sun_ms=sun_ms, table=sky_table(storm))
    return fast.sum((0, 1)) / ref.sum((0, 1)), fast.sum(1) / ref.sum(1)


def test_the_sky_pass_is_the_single_scattering_of_the_air(mitsuba_variant, fig6e_scene, tmp_path, monkeypatch):
    from groundtruth.reference import ReferenceSettings
    monkeypatch.setenv("TESTBED_CACHE", str(tmp_path))
    st = _storm(fig6e_scene)
    image, rows = _ratios(st, ReferenceSettings(scattering="single", spp=256, passes=4, width=45, height=30,
                                                integrator="equiangular", variant=mitsuba_variant))
    # measured 1.003 / 1.004 / 1.004 (the six-axis sky it replaced: 0.987 / 0.955 / 0.902)
    np.testing.assert_allclose(image, 1.0, atol=0.015)
    # rows of 45 pixels, each within the reference's noise (3.6 % per pixel) and the footprint's bias
    np.testing.assert_allclose(rows, 1.0, atol=0.05)  # measured within 2.5 % (the six-axis sky: 40 % in blue)


def test_the_air_s_higher_orders_against_all_orders(mitsuba_variant, fig6e_scene, tmp_path, monkeypatch):
    from fastpath.beyond.sky_transport import sun_source
    from groundtruth.reference import ReferenceSettings
    monkeypatch.setenv("TESTBED_CACHE", str(tmp_path))
    st = _storm(fig6e_scene)
    settings = ReferenceSettings(scattering="multiple", spp=1024, passes=4, width=45, height=30,
                                 integrator="equiangular", sampling="hybrid", variant=mitsuba_variant)
    sun_only, _ = _ratios(st, settings, sun_source(st, sky=False))
    both, _ = _ratios(st, settings, sun_source(st))
    assert both[2] > sun_only[2] + 0.03              # measured 0.921 → 0.979: the sky's own higher orders
    np.testing.assert_allclose(both[1:], 1.0, atol=0.04)   # measured 1.002, 0.979 (G, B)
    # red, where the sun's orders are most of the light, is too bright: their isotropic emission
    assert 1.0 < both[0] < 1.10                      # measured 1.068
