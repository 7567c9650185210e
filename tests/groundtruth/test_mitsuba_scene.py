"""The Mitsuba scene matches the model: transforms, empty boxes, black media, linearity."""

import numpy as np
import pytest

import scene
from groundtruth.volume import CloudVolume, converged_cloud, medium_grids, sample_cloud, transmittance_error

from ..stats import assert_same_mean

CAM = scene.CameraSpec(position=(0.0, -6.0, 2.5), look_at=(0.0, 0.0, 2.5), fov_deg=45.0, width=20, height=15)


def _render(d, spp, seed):
    import mitsuba as mi

    from groundtruth.mitsuba_scene import render_moments
    m1, m2 = render_moments(mi.load_dict(d), spp, seed)
    return m1, (m2 - m1 * m1) / (spp - 1)


def test_grid_volume_transform_matches_the_box(mitsuba_variant, tiny_storm):
    """Mitsuba's gridvolume lookup at world points equals our trilinear model of it (layout and to_world)."""
    import mitsuba as mi

    from groundtruth.backend import use_variant
    use_variant(mitsuba_variant)
    vol = sample_cloud(tiny_storm, 2)
    grids = medium_grids(tiny_storm, vol)
    to_world = mi.ScalarTransform4f().translate(vol.lo.tolist()).scale((vol.hi - vol.lo).tolist())
    gv = mi.load_dict({"type": "gridvolume", "grid": mi.VolumeGrid(grids["sigma_t"]), "to_world": to_world})
    rng = np.random.default_rng(0)
    pts = rng.uniform(vol.lo + 0.05, vol.hi - 0.05, size=(2000, 3))
    it = mi.Interaction3f()
    it.p = mi.Point3f(pts[:, 0], pts[:, 1], pts[:, 2])
    got = np.array(mi.Color3f(gv.eval(it))).T
    want = tiny_storm.air.sigma_t + tiny_storm.cloud.kappa * vol.interpolate(pts)[:, None]
    np.testing.assert_allclose(got, want, rtol=2e-4, atol=1e-4)
    cube = mi.load_dict({"type": "cube", "to_world": mi.ScalarTransform4f().translate(((vol.lo + vol.hi) / 2).tolist())
                         .scale(((vol.hi - vol.lo) / 2).tolist())})
    bb = cube.bbox()
    np.testing.assert_allclose([bb.min.x, bb.min.y, bb.min.z], vol.lo, atol=1e-5)
    np.testing.assert_allclose([bb.max.x, bb.max.y, bb.max.z], vol.hi, atol=1e-5)


def test_converged_grid_meets_its_tolerance(tiny_storm):
    vol, factor, err = converged_cloud(tiny_storm, tolerance=0.02)
    assert err["mean_rel_T_error"] <= 0.02 and factor >= 2
    coarse = transmittance_error(tiny_storm, sample_cloud(tiny_storm, 1))
    assert coarse["mean_rel_T_error"] > err["mean_rel_T_error"], "refinement converges"


@pytest.fixture
def clear_storm():
    s = scene.Scene(camera=CAM, cloud=scene.CloudSpec(generator="none", resolution=(8, 8, 8),
                                                      box_min=(-1.0, -1.0, 1.5), box_max=(1.0, 1.0, 3.5)),
                    strokes=(scene.StrokeSpec(start=(0.3, 0.5, 3.0), length=1.0, seed=1),),
                    sources=scene.SourcesSpec(count=5), air=scene.AirSpec(haze_beta_550=0.4))
    return scene.build_storm(s)


def test_empty_cloud_box_gives_the_same_image_as_no_box(mitsuba_variant, clear_storm):
    from groundtruth.backend import use_variant
    from groundtruth.mitsuba_scene import storm_scene_dict
    use_variant(mitsuba_variant)
    lo, hi = clear_storm.field.bounds()
    empty = CloudVolume(rho=np.zeros((8, 8, 8), dtype=np.float32), lo=lo, hi=hi)
    a, va = _render(storm_scene_dict(clear_storm, None, spp=2048, seed=1), 2048, 1)
    b, vb = _render(storm_scene_dict(clear_storm, empty, spp=2048, seed=2), 2048, 2)
    assert a.mean() > 0
    assert_same_mean(a, b, vb, va)


@pytest.mark.parametrize("scattering", ["single", "multiple"])
def test_nothing_scatters_gives_black(mitsuba_variant, tiny_scene, scattering):
    from groundtruth.backend import use_variant
    from groundtruth.mitsuba_scene import storm_scene_dict
    use_variant(mitsuba_variant)
    s = scene.with_overrides(tiny_scene, {"cloud.albedo": [0.0, 0.0, 0.0], "air.haze_albedo": 0.0,
                                          "air.rayleigh": False, "camera.width": 16, "camera.height": 12})
    storm = scene.build_storm(s)
    vol = sample_cloud(storm, 2)
    img, _ = _render(storm_scene_dict(storm, vol, scattering=scattering, spp=16, seed=0), 16, 0)
    assert np.all(img == 0.0)


def test_doubling_the_intensities_doubles_the_image(mitsuba_variant, tiny_storm):
    from groundtruth.backend import use_variant
    from groundtruth.mitsuba_scene import Lights, scene_dict
    use_variant(mitsuba_variant)
    vol = sample_cloud(tiny_storm, 2)
    cam = scene.CameraSpec(**{**tiny_storm.scene.camera.__dict__, "width": 16, "height": 12})
    kw = dict(cloud=tiny_storm.cloud, volume=vol, storm=tiny_storm, spp=32, seed=4)
    src = tiny_storm.sources
    a, _ = _render(scene_dict(cam, tiny_storm.air, Lights(src.position, src.intensity), **kw), 32, 4)
    b, _ = _render(scene_dict(cam, tiny_storm.air, Lights(src.position, 2 * src.intensity), **kw), 32, 4)
    assert a.mean() > 0
    np.testing.assert_allclose(b, 2 * a, rtol=1e-5, atol=1e-12)
