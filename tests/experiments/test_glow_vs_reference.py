"""Cloud-free scene: the fast path's glow differs from the Mitsuba single-scattering reference by what T explains.

The reference integrates Eq. 2 over the whole ray; the fast path's table only
over the window |u| ≤ T of sources within v ≤ T (paper Eq. 5). So
reference ≈ fast path + (uncut quadrature − truncated quadrature), within the
reference's noise. All three are averaged over the pixel footprint (6×6
supersampling) as Mitsuba's box filter does.
"""

import numpy as np

import scene
from fastpath.paper.glow import render_glow
from fastpath.paper.glow_table import build_table
from scene.camera import directions_at, far_from_points
from scene.quadrature import single_scattering_point_lights

from ..stats import assert_same_mean

SS = 6


def _storm():
    s = scene.Scene(camera=scene.CameraSpec(position=(0.0, -3.0, 1.0), look_at=(0.2, 0.0, 1.0), fov_deg=50.0,
                                            width=24, height=18),
                    air=scene.AirSpec(density=1.0, haze_beta_550=0.5, haze_g=0.6),
                    cloud=scene.CloudSpec(generator="none"),
                    strokes=(scene.StrokeSpec(start=(0.0, 0.0, 2.0), target=(0.4, 0.3, 0.0), seed=4,
                                              segment_length=0.3, branch_probability=0.0),),
                    sources=scene.SourcesSpec(count=4), fastpath=scene.FastpathSettings(truncation=1.5))
    return scene.build_storm(s)


def _box(img, n):
    h, w = img.shape[0] // n, img.shape[1] // n
    return img.reshape(h, n, w, n, 3).mean(axis=(1, 3))


def test_reference_minus_fast_path_is_the_truncated_part(gl_ctx, mitsuba_variant):
    import mitsuba as mi

    from groundtruth.backend import use_variant
    from groundtruth.mitsuba_scene import render_moments, storm_scene_dict
    use_variant(mitsuba_variant)
    storm = _storm()
    cam, src = storm.scene.camera, storm.sources
    spp = 4096
    m1, m2 = render_moments(mi.load_dict(storm_scene_dict(storm, None, spp=spp, seed=7)), spp, 7)
    var = (m2 - m1 * m1) / (spp - 1)

    W, H = cam.width * SS, cam.height * SS
    fine = scene.CameraSpec(**{**cam.__dict__, "width": W, "height": H})
    tab = build_table(storm.air, storm.scene.fastpath.truncation, 128, 128)
    fast = _box(render_glow(gl_ctx, tab, fine, src.position, src.intensity, W, H).astype(np.float64), SS)
    j, i = np.meshgrid(np.arange(H) + 0.5, np.arange(W) + 0.5, indexing="ij")
    d = directions_at(fine, i, j)
    o = np.asarray(cam.position)
    uncut = _box(single_scattering_point_lights(o, d, src.position, src.intensity, storm.air), SS)
    cut = _box(single_scattering_point_lights(o, d, src.position, src.intensity, storm.air, truncation=1.5), SS)

    mask = far_from_points(cam, src.position, 2.0)
    missing = (uncut - cut)[mask].sum() / uncut[mask].sum()
    assert 0.05 < missing < 0.95, "the scene must have a measurable truncated part"
    # Without the truncated part the fast path is far off; with it, it agrees within noise.
    assert abs(m1[mask].sum() - fast[mask].sum()) / np.sqrt(var[mask].sum()) > 10
    assert_same_mean(m1, fast + (uncut - cut), var, var_expected=(2e-3 * uncut) ** 2, mask=mask)
