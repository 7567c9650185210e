"""The multiple-scattering references against the exact fluence in grey air (experiments.infinite_medium):
the probe's solid angles, and each estimator's collided fluence against Case & Zweifel's solution."""

import math

import numpy as np
import pytest

from experiments.infinite_medium import Estimator, face_solid_angles, grey_air, measure


def test_cube_faces_cover_the_sphere():
    for n in (1, 4, 16):
        assert 6 * face_solid_angles(n).sum() == pytest.approx(4 * math.pi, rel=1e-12)
    om = face_solid_angles(8)
    assert om.max() == pytest.approx(om[3, 3]) and om.min() == pytest.approx(om[0, 0])


def test_grey_air_is_grey_and_isotropic(tiny_scene):
    import scene
    st = scene.build_storm(grey_air(tiny_scene, 0.9))
    np.testing.assert_allclose(st.air.sigma_t, 1.0, rtol=1e-12)
    np.testing.assert_allclose(st.air.sigma_s, 0.9, rtol=1e-12)
    assert st.n_metaballs == 0 and st.air.haze_g == 0.0


def test_volpath_cannot_take_a_survival_cap():
    with pytest.raises(ValueError, match="rr_max"):
        Estimator(integrator="volpath", rr_max=0.99)


@pytest.mark.parametrize("albedo, r, spp", [(0.9, 1.0, 16), (0.99, 3.0, 32)])
def test_reference_reaches_the_exact_fluence(mitsuba_variant, tiny_scene, albedo, r, spp):
    """Every order of the product path tracer around the source, within 4 standard errors of its passes
    and 4 %: the deficit of the 0.95 survival cap is gone (docs/multiple-scattering.md)."""
    row = measure(tiny_scene, albedo, r, Estimator(), face=8, spp=spp, passes=16)
    assert abs(row["z"]) < 4.0
    assert row["ratio"] == pytest.approx(1.0, abs=0.04)


@pytest.mark.slow
@pytest.mark.parametrize("est", [Estimator(), Estimator(sampling="directed")], ids=lambda e: e.name)
def test_reference_at_albedo_0999(mitsuba_variant, tiny_scene, est):
    row = measure(tiny_scene, 0.999, 3.0, est, face=8, spp=32, passes=16)
    assert abs(row["z"]) < 4.0 and row["ratio"] == pytest.approx(1.0, abs=0.04)


def test_convergence_reports_the_passes_spread(mitsuba_variant, tiny_storm):
    """The convergence rows (experiments.convergence): errors from the passes, projections by 1/√t."""
    from experiments.convergence import Estimator as ConvEstimator
    from experiments.convergence import TARGET_MEDIAN, measure as converge
    rows = converge(tiny_storm, [ConvEstimator("product")], width=8, height=6, spp=1, passes=3)
    r = rows[0]
    assert r["passes"] == 3 and len(r["pass_sums"]) == 3 and r["rel_std_error_median"] > 0
    assert r["seconds_to_median_target"] == pytest.approx(r["seconds"] * (r["rel_std_error_median"] / TARGET_MEDIAN) ** 2)


def test_convergence_keeps_the_estimators_parts_apart(mitsuba_variant, tiny_storm):
    """vpl's passes are the sum of its three parts (path tracer, light tracer, gather), each timed, and the
    rows say where the error is; with one part (product) that part's error is the row's."""
    from experiments.convergence import Estimator as ConvEstimator
    from experiments.convergence import measure as converge, render_passes
    p = render_passes(tiny_storm, ConvEstimator("vpl", vpl_photons=400), width=16, height=12, spp=2, passes=3)
    assert list(p.parts) == ["path tracer", "light tracer", "gather"]
    np.testing.assert_allclose(sum(v.astype(np.float64) for v in p.parts.values()), p.images.sum(-1),
                               rtol=1e-5, atol=1e-9)
    assert all(len(v) == 3 for v in p.part_seconds.values())
    assert sum(map(sum, p.part_seconds.values())) <= sum(p.seconds)
    (row,) = converge(tiny_storm, [ConvEstimator("product")], width=8, height=6, spp=1, passes=3)
    assert list(row["parts"]) == ["path tracer"]
    assert row["parts"]["path tracer"]["rel_std_error_median"] == pytest.approx(row["rel_std_error_median"], rel=1e-5)


def test_a_kernel_row_reuses_its_estimators_passes_and_adds_single_scattering(mitsuba_variant, tiny_storm):
    """The kernel row (groundtruth.kernel_estimate) is made from the hybrid's own passes plus a single-scattering
    render: its time includes both, its error is below the unfiltered one, its calibration is recorded."""
    from experiments.convergence import Estimator as ConvEstimator
    from experiments.convergence import measure as converge
    rows = converge(tiny_storm, [ConvEstimator("hybrid"), ConvEstimator("hybrid", kernel=True)], width=16,
                    height=12, spp=2, passes=4)
    plain, kern = rows
    assert kern["name"] == "hybrid-kernel" and kern["seconds_single"] > 0
    assert kern["seconds"] == pytest.approx(plain["seconds"] + kern["seconds_single"])
    assert kern["rel_std_error_median"] < plain["rel_std_error_median"]
    # 4 passes of 2 spp: the bias bound keeps 3 % out of reach at these radii, 30 % is not
    assert kern["seconds_to_median"]["0.3"] < plain["seconds_to_median"]["0.3"]
    assert {"median_abs_z", "within_2", "mean_z"} <= set(kern["calibration"])


def test_the_kernel_projection_stops_at_the_bias_of_its_radii():
    """With k× the passes the noise falls as 1/√k and each pixel keeps the radius it has now: a pixel whose
    radius is biased never gets below that bias; an unbiased one (radius 0) does."""
    from experiments.convergence import _kernel_error
    means = np.ones((3, 2, 2))
    ses = np.stack([np.full((2, 2), v) for v in (0.3, 0.1, 0.05)])  # wider kernels, less noise
    bias2 = np.stack([np.zeros((2, 2)), np.full((2, 2), 0.05 ** 2), np.full((2, 2), 0.2 ** 2)])
    lit = np.ones((2, 2), dtype=bool)
    limit = np.array([[2, 2], [1, 0]])
    now = _kernel_error(means, ses, bias2, lit, limit, 1.0)
    assert now == pytest.approx([np.hypot(0.05, 0.2)] * 2 + [np.hypot(0.1, 0.05), 0.3])
    later = _kernel_error(means, ses, bias2, lit, limit, 1e6)
    assert later == pytest.approx([0.2, 0.2, 0.05, 3e-4], rel=1e-3)


def test_an_estimators_name_sets_its_photons_and_the_scene_the_rest():
    """``convergence``'s names: -vplN and -ltX set the photons, otherwise the scene's [reference] does; the
    row's name says a count that is not the default."""
    import scene
    from experiments.verbs.convergence import _estimator
    base = scene.ReferenceSettings(vpl_photons=600, photons_per_sample=0.5)
    e = _estimator("vpl-vpl1000", scene.ReferenceSettings())
    assert (e.sampling, e.vpl_photons, e.name) == ("vpl", 1000, "vpl-vpl1000")
    e = _estimator("vpl", base)
    assert (e.vpl_photons, e.photons_per_sample, e.name) == (600, 0.5, "vpl-lt0.5-vpl600")
    assert _estimator("hybrid-lt1", base).photons_per_sample == 1.0


def test_directed_next_events_keep_the_exact_fluence_at_albedo_0999(mitsuba_variant, tiny_scene):
    """The light-directed density in the path's throughput made the variance infinite over ~1000 vertices
    (docs/multiple-scattering.md, Finding 3); as each vertex's next event it cannot."""
    row = measure(tiny_scene, 0.999, 1.0, Estimator(sampling="directed"), face=8, spp=32, passes=16)
    # measured 0.9987 ± 0.0048; the old path tracer 0.948 ± 0.0088 (z −5.9)
    assert abs(row["z"]) < 4.0 and row["ratio"] == pytest.approx(1.0, abs=0.015)
