"""The light tracer and the hybrid reference: against the equiangular path tracer on the same scene."""

import math

import numpy as np
import pytest

import scene

from ..stats import assert_same_mean


def _setup(tiny_scene, overrides, width=16, height=12):
    from groundtruth.volume import sample_cloud
    storm = scene.build_storm(scene.with_overrides(tiny_scene, {"camera.width": width, "camera.height": height,
                                                                **overrides}))
    return storm, (sample_cloud(storm, 2) if storm.n_metaballs else None)


def _path_traced(storm, vol, spp, seed, *, max_depth=None, sampling="product", options=None, width=16, height=12):
    from groundtruth.equiangular import equiangular_scene
    from groundtruth.mitsuba_scene import render_moments
    scn, keep = equiangular_scene(storm, vol, scattering="multiple", width=width, height=height, spp=spp, seed=seed,
                                  max_depth=max_depth, sampling=sampling, options=options)
    m1, m2 = render_moments(scn, spp, seed)
    return m1, (m2 - m1 * m1) / (spp - 1), keep[0]


def _light_traced(integ, storm, photons, batches, seed, *, max_depth, partition, near=0.0, width=16, height=12):
    from groundtruth.estimators.light_tracing import PinholeSplat, trace_photons
    splat = PinholeSplat(storm.scene.camera, width, height)
    imgs = np.stack([trace_photons(integ, splat, photons, seed + b, max_depth=max_depth, partition=partition,
                                   near=near) for b in range(batches)])
    return batch_stats(imgs)


def batch_stats(imgs):
    """Independent batch images (B, H, W, 3): their mean, its per-pixel variance and its image sum's (the
    pixels share photons, so the sum's variance is not the pixels' sum)."""
    n = len(imgs)
    return imgs.mean(axis=0), imgs.var(axis=0, ddof=1) / n, float(np.var(imgs.sum(axis=(1, 2, 3)), ddof=1) / n)


def _path_traced_renders(storm, vol, spp, renders, seed, **kw):
    """The mean of ``renders`` independent path-traced images, its per-pixel variance and the variance of its
    image sum: the larger of the pixels' sum and the renders' spread (multiple scattering from point lights
    is heavy-tailed, so the renders' spread can exceed what the per-pixel variances say)."""
    runs = [_path_traced(storm, vol, spp, seed + i, **kw)[:2] for i in range(renders)]
    mean = np.mean([m for m, _ in runs], axis=0)
    var = np.sum([v for _, v in runs], axis=0) / renders**2
    spread = np.var([m.sum() for m, _ in runs], ddof=1) / renders
    return mean, var, max(float(var.sum()), float(spread))


def thin_cloud_parts(variant, tiny_scene, depth, sampling, overrides=None):
    """On tiny (with ``overrides``) and a cloud thin enough (κ = 1 km⁻¹) for the path tracer to converge: the
    product path tracer's image, variance and image-sum variance (``ref``, ``var_ref``, ``var_sum_ref``),
    then the path tracer's and the light tracer's parts of ``sampling`` (hybrid, vpl; ``pt``, ``var_pt``,
    ``lt``, ``var_lt``, ``var_sum_lt``), its integrator and the storm."""
    from types import SimpleNamespace

    from groundtruth.backend import use_variant
    from groundtruth.estimators.light_tracing import near_distance
    use_variant(variant)
    storm, vol = _setup(tiny_scene, {"cloud.kappa": 1.0, **(overrides or {})})
    near = near_distance(storm.scene.camera.position, vol.lo, vol.hi)
    ref, var_ref, var_sum_ref = _path_traced_renders(storm, vol, 512, 6, 3, max_depth=depth)
    pt, var_pt, integ = _path_traced(storm, vol, 512, 4, max_depth=depth, sampling=sampling, options={"near": near})
    lt, var_lt, var_sum_lt = _light_traced(integ, storm, 50_000, 8, 21, max_depth=depth, partition=True, near=near)
    return SimpleNamespace(ref=ref, var_ref=var_ref, var_sum_ref=var_sum_ref, pt=pt, var_pt=var_pt, lt=lt,
                           var_lt=var_lt, var_sum_lt=var_sum_lt, integ=integ, storm=storm)


def test_pinhole_projection_inverts_the_camera_rays(mitsuba_variant, tiny_scene):
    """A point on the ray through a pixel's centre lands in that pixel, and its importance is
    1 / (r² A_pix cos³ θ) with A_pix the pixel's area on the image plane at focal distance 1."""
    import mitsuba as mi

    from groundtruth.backend import use_variant
    from groundtruth.estimators.light_tracing import PinholeSplat
    from scene.camera import camera_frame, directions_at
    use_variant(mitsuba_variant)
    cam = scene.with_overrides(tiny_scene, {"camera.width": 16, "camera.height": 12}).camera
    splat = PinholeSplat(cam, 32, 18)  # a film aspect other than the camera's: its own horizontal extent
    fr = camera_frame(cam)
    ys, xs = np.mgrid[0:18, 0:32]
    cam32 = scene.CameraSpec(position=cam.position, look_at=cam.look_at, up=cam.up, fov_deg=cam.fov_deg,
                             width=32, height=18)
    d = directions_at(cam32, xs.ravel() + 0.5, ys.ravel() + 0.5)
    r = 3.0 + np.arange(d.shape[0]) % 7
    p = fr.origin + r[:, None] * d
    idx, to_eye, dist, imp, inside = splat.project(mi.Point3f(p[:, 0], p[:, 1], p[:, 2]), mi.Bool(True))
    assert np.all(np.asarray(inside))
    assert np.array_equal(np.asarray(idx), ys.ravel() * 32 + xs.ravel())
    np.testing.assert_allclose(np.asarray(dist), r, rtol=1e-5)
    cos = d @ fr.forward
    a_pix = (2 * fr.tan_half_fov * 32 / 18 / 32) * (2 * fr.tan_half_fov / 18)
    np.testing.assert_allclose(np.asarray(imp), 1.0 / (r * r * a_pix * cos ** 3), rtol=1e-4)
    behind = fr.origin - 2.0 * fr.forward
    *_, inside = splat.project(mi.Point3f(*[float(v) for v in behind]), mi.Bool(True))
    assert not bool(np.asarray(inside)[0])


def test_near_distance():
    from groundtruth.estimators.light_tracing import near_distance
    assert near_distance([0, -8, 0.8], [-2, -2, 1.5], [2, 2, 5.5]) == pytest.approx(0.5 * math.hypot(6, 0.7))
    assert near_distance([0, 0, 3], [-2, -2, 1.5], [2, 2, 5.5]) == 0.0


def test_light_tracing_single_scattering_matches_the_path_tracer(mitsuba_variant, tiny_scene):
    """Every path of order 1 (the cloud alone: no air near the eye, where light tracing's 1/r² has an infinite
    variance): the photons' image against the camera's, pixel by pixel."""
    from groundtruth.backend import use_variant
    use_variant(mitsuba_variant)
    storm, vol = _setup(tiny_scene, {"air.density": 0.0})
    ref, var_ref, integ = _path_traced(storm, vol, 1024, 3, max_depth=2)
    test, var, _ = _light_traced(integ, storm, 100_000, 8, 11, max_depth=2, partition=False)
    # Where a source lies in a pixel's footprint the path tracer's estimate (the footprint average of a 1/h
    # singularity) has an infinite variance: the sum of two such pixels was 11.5 and 3.9 with two seeds,
    # the photons' 7.5 and 7.4. The test keeps the pixels more than 2 px from every source.
    from scene.camera import far_from_points
    mask = far_from_points(storm.scene.camera, storm.sources.position, 2.0)
    assert mask.mean() > 0.8  # 0.86 of the pixels
    assert_same_mean(ref, test, var, var_ref, mask=mask)
    a, b = ref[mask].sum(), test[mask].sum()
    assert abs(b - a) < 4.0 * math.sqrt(var_ref[mask].sum() + var[mask].sum()), (a, b)


@pytest.mark.parametrize("depth", [3, -1])
def test_hybrid_matches_the_path_tracer(mitsuba_variant, tiny_scene, depth):
    """The hybrid (the path tracer's all-air and near-eye paths plus the photons' paths through the cloud)
    against the product path tracer, every path, cloud and air, on a cloud thin enough (κ = 1 km⁻¹) for
    the path tracer to converge: any path counted twice or missed shows here."""
    p = thin_cloud_parts(mitsuba_variant, tiny_scene, depth, "hybrid")
    assert p.lt.sum() > 0.02 * p.pt.sum()  # the photons carry a real share (measured at 32×24: 6.7 %)
    assert_same_mean(p.ref, p.pt + p.lt, p.var_pt + p.var_lt, p.var_ref,
                     var_sum=p.var_pt.sum() + p.var_sum_lt + p.var_sum_ref)


def test_directed_sampling_matches_the_product_sampler(mitsuba_variant, tiny_scene):
    """Scattering directions mixed with the light-directed density (``sampling = "directed"``) give the
    product sampler's double scattering through cloud and air."""
    from groundtruth.backend import use_variant
    use_variant(mitsuba_variant)
    storm, vol = _setup(tiny_scene, {})
    ref, var_ref, _ = _path_traced(storm, vol, 1024, 3, max_depth=3)
    test, var, _ = _path_traced(storm, vol, 1024, 4, max_depth=3, sampling="directed")
    assert_same_mean(ref, test, var, var_ref)


def test_hybrid_reference_pass_without_a_cloud_is_the_path_tracer(mitsuba_variant, tiny_scene):
    from groundtruth.backend import use_variant
    use_variant(mitsuba_variant)
    storm, vol = _setup(tiny_scene, {"cloud.generator": "none"})
    m1, var, integ = _path_traced(storm, vol, 4, 3, max_depth=-1, sampling="hybrid")
    kw = {"photons_per_sample": 0.1, "vpl_photons": 0}
    assert list(integ.photon_parts(storm.scene.camera, 16, 12, 4, 0, **kw)) == []
    a, b = integ.add_photons(storm.scene.camera, 16, 12, 4, 0, m1, m1 * m1, **kw)
    assert a is m1
