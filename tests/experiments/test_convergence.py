"""The convergence rows (experiments.convergence): errors from the passes' spread, the parts, the kernel rows,
the held-out check of a short run's error and the agreement of two estimators."""

import numpy as np
import pytest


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
    # 6 passes: at 4 the kernel's gain is within the noise of the passes (either order, by seed)
    rows = converge(tiny_storm, [ConvEstimator("hybrid"), ConvEstimator("hybrid", kernel=True)], width=16,
                    height=12, spp=2, passes=6)
    plain, kern = rows
    assert kern["name"] == "hybrid-kernel" and kern["seconds_single"] > 0
    assert kern["seconds"] == pytest.approx(plain["seconds"] + kern["seconds_single"])
    assert kern["rel_std_error_median"] < plain["rel_std_error_median"]
    # 6 passes of 2 spp: the bias bound keeps 3 % out of reach at these radii, 30 % is not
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
    e = _estimator("vpl-tr0-lobe", scene.ReferenceSettings())
    assert (e.eye_lobe, e.tr_roulette, e.name) == (True, 0.0, "vpl-tr0-lobe")
    assert not _estimator("vpl-tr0", scene.ReferenceSettings()).eye_lobe
    e = _estimator("vpl-lt0.3-tl32", scene.ReferenceSettings())
    assert (e.track_samples, e.photons_per_sample, e.name) == (32, 0.3, "vpl-lt0.3-tl32")
    assert _estimator("hybrid", scene.ReferenceSettings()).track_samples is None


def _passes(values: np.ndarray):
    """Passes of channel-summed values (passes, H, W) as convergence's Passes, the sum in the first channel."""
    from experiments.convergence import Passes
    img = np.zeros(values.shape + (3,))
    img[..., 0] = values
    return Passes(img, img ** 2, 1, [1.0] * values.shape[0])


def test_the_held_out_check_finds_a_short_run_honest_when_its_tail_is_light():
    """Gaussian passes: a group reports its error low only by the median sample deviation of 8 values,
    √(median χ²₇ / 7) of σ, and its z against the other groups is Gaussian."""
    from scipy.stats import chi2

    from experiments.convergence import held_out
    rng = np.random.default_rng(1)
    ho = held_out(_passes(10.0 + rng.normal(size=(256, 20, 20))).images, 8)
    assert ho["groups"] == 32
    # measured 1.041 against 1.050: the 32 groups' spread estimates σ within about 1/√62
    assert ho["understatement"] == pytest.approx(1 / np.sqrt(chi2.median(7) / 7), abs=0.03)
    assert ho["actual_rel_std_error_median"] == pytest.approx(1 / 10 / np.sqrt(8), rel=0.05)
    assert ho["z_by_reported"]["median_abs_z"] == pytest.approx(0.67, abs=0.05)
    assert ho["z_by_actual"]["within_2"] == pytest.approx(0.95, abs=0.02)


def test_the_held_out_check_sees_the_rare_events_a_short_run_misses():
    """A pass that carries a large value once in 64: most groups of 8 see none and report a small error,
    while their means spread by the tail; the mean of their variances still matches."""
    from experiments.convergence import held_out
    rng = np.random.default_rng(2)
    v = 1.0 + 0.1 * rng.normal(size=(512, 20, 20)) + 64.0 * (rng.random((512, 20, 20)) < 1 / 64)
    ho = held_out(_passes(v).images, 8)
    assert ho["understatement"] > 3.0  # measured 73: a group with no event reports the 0.1 noise alone
    assert ho["rms_reported_rel_std_error_median"] == pytest.approx(ho["actual_rel_std_error_median"], rel=0.15)
    assert ho["z_by_reported"]["within_2"] < 0.9


def test_the_held_out_check_needs_four_groups():
    from experiments.convergence import held_out
    with pytest.raises(ValueError, match="4 groups"):
        held_out(np.ones((24, 2, 2, 3)), 8)


def test_two_estimators_of_one_mean_agree_and_of_two_do_not():
    from experiments.convergence import agreement
    rng = np.random.default_rng(3)
    a = _passes(5.0 + rng.normal(size=(64, 16, 16)))
    same = agreement(a, _passes(5.0 + rng.normal(size=(64, 16, 16))))
    assert same["median_abs_z"] == pytest.approx(0.67, abs=0.08) and abs(same["image_sum_z"]) < 4
    off = agreement(a, _passes(5.5 + rng.normal(size=(64, 16, 16))))
    assert off["image_sum_ratio"] == pytest.approx(5 / 5.5, rel=0.01) and off["image_sum_z"] < -10
    assert off["median_abs_z"] > 2


def test_a_run_with_groups_checks_each_row_and_each_pair(mitsuba_variant, tiny_storm):
    from experiments.convergence import Estimator, measure
    rows = measure(tiny_storm, [Estimator("product"), Estimator("directed")], width=8, height=6, spp=1,
                   passes=8, group_passes=2)
    assert rows[0]["held_out"]["groups"] == 4 and rows[0]["agreement"] == {}
    assert set(rows[1]["agreement"]) == {"product"}
