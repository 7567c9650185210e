"""The ground pass (Fig. 7's terrain) against its NumPy oracle, and in the frame."""

import numpy as np

import scene
from scene.spec import GroundSpec


def test_ground_pass_matches_oracle(gl_ctx):
    from fastpath.beyond.ground import render_ground
    from fastpath.oracles.ground import ground_oracle
    cam = scene.CameraSpec(position=(0.0, -6.0, 0.8), look_at=(0.0, 0.0, 0.2), width=48, height=32)
    ground = GroundSpec(enabled=True, height=0.1, albedo=(0.3, 0.2, 0.1), extent=20.0)
    rng = np.random.default_rng(1)
    lights = rng.uniform([-2, -2, 0.1], [2, 2, 3], (7, 3))
    power = rng.uniform(0.5, 2.0, (7, 3))
    sig = np.array([0.05, 0.08, 0.12])
    gl = render_ground(gl_ctx, cam, 48, 32, ground, sig, lights, power)
    ref = ground_oracle(cam, 48, 32, ground, sig, lights, power)
    hit = ref.sum(axis=2) > 0
    assert 0.3 < hit.mean() < 0.9  # the frame holds ground and sky
    assert np.all(gl[~hit] == 0.0)
    assert np.max(np.abs(gl - ref)) <= 1e-4 * np.max(ref)  # measured 9.5e-7 (llvmpipe): float32 summation


def test_ground_under_a_sun_matches_oracle(gl_ctx, tiny_scene):
    """The ground's sun and sky terms (bounded atmosphere) in GL against the oracle, and against the
    formula at one pixel."""
    from fastpath.beyond.ground import ground_hits, render_ground
    from fastpath.oracles.ground import ground_oracle
    s = scene.with_overrides(tiny_scene, {"atmosphere.bounded": True, "atmosphere.top": 12.0,
                                          "atmosphere.extent": 100.0, "atmosphere.sky_radiance": [0.1, 0.2, 0.3],
                                          "sun.enabled": True, "sun.elevation_deg": 20.0,
                                          "sun.irradiance": [3.0, 2.0, 1.0], "ground.enabled": True,
                                          "ground.extent": 50.0, "camera.look_at": [0.0, 0.0, 0.3]})
    cam, g = s.camera, s.ground
    sig = np.array([0.05, 0.08, 0.12])
    none = np.zeros((0, 3))
    gl = render_ground(gl_ctx, cam, 32, 24, g, sig, none, none, scene=s)
    ref = ground_oracle(cam, 32, 24, g, sig, none, none, scene=s)
    assert ref.max() > 0
    assert np.max(np.abs(gl - ref)) <= 1e-4 * np.max(ref)
    t, x = ground_hits(cam, 32, 24, g)
    j, i = np.unravel_index(np.argmin(np.where(np.isfinite(t), t, np.inf)), t.shape)
    e = np.radians(20.0)
    E = np.array([3.0, 2.0, 1.0]) * np.exp(-sig * (12.0 - g.height) / np.sin(e))
    L = np.array(g.albedo) * (E * np.sin(e) / np.pi + np.array([0.1, 0.2, 0.3]) * np.exp(-sig * 12.0))
    assert np.allclose(ref[j, i], L * np.exp(-sig * t[j, i]), rtol=1e-5)


def test_ground_in_the_frame(gl_ctx, tiny_scene):
    from fastpath.renderer import FastRenderer
    s = scene.with_overrides(tiny_scene, {"ground.enabled": True, "camera.look_at": [0.0, 0.0, 0.3],
                                          "camera.width": 32, "camera.height": 24})
    frame = FastRenderer(ctx=gl_ctx).render(scene.build_storm(s))
    g = frame.layers["ground"]
    assert g.sum() > 0 and np.all(g[:4] == 0)  # the top rows see the sky and the cloud only
    assert np.allclose(frame.composite, frame.layers["view"] + frame.layers["strokes"])
    assert "ground" in frame.times


def test_ground_bad_input():
    import pytest
    with pytest.raises(scene.SceneError, match="albedo"):
        GroundSpec(enabled=True, albedo=(0.1, 1.5, 0.1))
    with pytest.raises(scene.SceneError, match="below the camera"):
        scene.Scene(camera=scene.CameraSpec(position=(0, -5, 0.5)), ground=GroundSpec(enabled=True, height=0.6),
                    cloud=scene.CloudSpec(generator="none"))
    with pytest.raises(scene.SceneError, match="below the cloud"):
        scene.Scene(ground=GroundSpec(enabled=True, height=1.0), cloud=scene.CloudSpec(box_min=(-1, -1, 0.5)),
                    camera=scene.CameraSpec(position=(0, -5, 2.0)))


def test_ground_matches_the_reference_in_vacuum(gl_ctx, mitsuba_variant, tiny_scene):
    """Without air and cloud the fast path's ground is exact (no glow, no shadow): it must match the
    equiangular reference's ground, pixel centre against pixel footprint (a smooth image)."""
    from fastpath.renderer import FastRenderer
    from groundtruth.backend import use_variant
    from groundtruth.equiangular import equiangular_scene
    from groundtruth.mitsuba_scene import render_moments
    use_variant(mitsuba_variant)
    s = scene.with_overrides(tiny_scene, {"ground.enabled": True, "camera.look_at": [0.0, 0.0, 0.3],
                                          "camera.width": 32, "camera.height": 24, "air.density": 0.0,
                                          "cloud.generator": "none"})
    storm = scene.build_storm(s)
    fast = FastRenderer(ctx=gl_ctx).render(storm).layers["view"].astype(np.float64)
    scn, keep = equiangular_scene(storm, None, width=32, height=24, spp=1024, seed=1)
    m1, m2 = render_moments(scn, 1024, 1)
    ground = fast.sum(axis=2) > 0
    assert ground.mean() > 0.2
    # Pixel centre against pixel footprint: they differ where the image is not smooth on the pixel's scale,
    # next to the horizon (one pixel spans kilometres of ground) and below the sources (the lowest is
    # 0.18 km up); measured there: ratios 0.46–1.12. Elsewhere (341 pixels) measured: sum ratio 1.014,
    # median per-pixel |ratio − 1| 0.014.
    from scene.camera import far_from_points
    first = np.argmax(ground.any(axis=1))
    keep = ground & far_from_points(s.camera, storm.sources.position, 3.0)
    keep[: first + 3] = False
    assert keep.sum() > 100
    assert abs(fast[keep].sum() / m1[keep].sum() - 1.0) < 0.02
    ratio = fast[keep].sum(axis=1) / m1[keep].sum(axis=1)
    assert np.median(np.abs(ratio - 1.0)) < 0.03
