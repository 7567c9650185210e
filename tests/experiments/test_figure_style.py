"""The figures' common style (experiments.figure_style): legible fonts, PDF and 2× PNG, the tone-mapping
policy's clipping test, labelled colour bars and caption lines."""

import numpy as np
import pytest
from PIL import Image

from experiments import figure_style as fs


def test_no_font_below_8_pt():
    sizes = [v for k, v in fs.RC.items() if k.endswith("size")]
    assert sizes and min(sizes) >= 8 and fs.FONT_PT >= 8


def test_a_figure_is_a_pdf_and_a_2x_png(tmp_path):
    with fs.style() as plt:
        fig, ax = plt.subplots(1, 2, figsize=(4, 2))
        img = np.random.default_rng(0).gamma(2.0, 1.0, (6, 8, 3))
        fs.show(ax[0], img, fs.auto_exposure(img), "panel", fs.caption("fast path", "diffusion", None, (8, 6), 0.5))
        im = ax[1].imshow(img[..., 0])
        fs.colourbar(fig, im, ax[1], "relative error")
        assert fig.axes[-1].get_ylabel() == "relative error"  # the colour bar says what it shows
        pdf, png = fs.save(fig, tmp_path / "f")
        plt.close(fig)
    assert pdf.read_bytes()[:5] == b"%PDF-"
    dpi = Image.open(png).info["dpi"]
    assert dpi[0] == pytest.approx(fs.PNG_DPI, rel=0.01)


def test_clipping_is_judged_at_the_rows_exposure():
    ref = np.ones((10, 10, 3))
    exp = fs.row_exposure(ref)
    assert exp == pytest.approx(1.0) and not fs.clips(ref, exp)
    bright = ref.copy()
    bright[:3] *= 5.0  # 30 % of the pixels five times the reference's white
    assert fs.clips(bright, exp) and not fs.clips(bright, fs.auto_exposure(bright))
    assert "W km⁻² sr⁻¹" in fs.exposure_label(exp)


def test_caption_names_what_a_reader_needs():
    c = fs.caption("Mitsuba equiangular hybrid", "all orders", 4096, (720, 480), 1800.0, "per-pixel error 0.03")
    assert c == "Mitsuba equiangular hybrid, all orders, 4096 spp, 720×480, 1.8e+03 s, per-pixel error 0.03"



def test_a_kernel_panels_caption_states_its_error_and_radius():
    """The multiple-scattering panel is the kernel estimate (experiments.references.kernel_panel): its caption
    says so, with the per-pixel error that includes the estimated bias."""
    from experiments.figures import _panel_caption
    ref = {"integrator": "equiangular", "sampling": "hybrid", "spp": 64, "wall_time_s": 12.0,
           "rel_std_error": {"median": 0.3}}
    row = {"resolution": [90, 60], "references": {"multiple": {
        "reference": ref, "kernel": {"median": 0.071, "p95": 0.2, "radius_median": 3.0}}}}
    cap = _panel_caption(row, "mitsuba_multiple")
    assert "image-space kernel" in cap and "0.071" in cap and "3 px" in cap and "0.3" not in cap


def test_a_multiple_scattering_panels_caption_says_its_error_is_a_few_passes_estimate():
    """A heavy tail makes a few passes' error estimate read low (convergence --group-passes): the caption of
    a multiple-scattering reference says how many passes it is from; a single-scattering one does not."""
    from experiments.figures import _panel_caption
    ref = {"integrator": "equiangular", "sampling": "vpl", "scattering": "multiple", "spp": 144, "passes": 9,
           "wall_time_s": 12.0, "rel_std_error": {"median": 0.058}}
    row = {"resolution": [180, 120], "references": {"multiple": {"reference": ref},
                                                    "single": {"reference": {**ref, "scattering": "single"}}}}
    cap = _panel_caption(row, "mitsuba_multiple")
    assert "0.058 (median; estimated from 9 passes, low where their tail is heavy)" in cap
    assert _panel_caption(row, "mitsuba_single").endswith("0.058 (median)")
    row["references"]["multiple"]["kernel"] = {"median": 0.083, "p95": 0.2, "radius_median": 12.0}
    assert "bias; estimated from 9 passes, low where" in _panel_caption(row, "mitsuba_multiple")


def test_the_kernel_panel_is_the_estimate_of_the_two_references():
    from types import SimpleNamespace

    from experiments.references import kernel_panel
    from groundtruth.kernel_estimate import estimate
    from scene.settings import ImageKernelSettings
    rng = np.random.default_rng(0)
    single = SimpleNamespace(mean=rng.random((12, 16, 3)), variance=np.full((12, 16, 3), 1e-4))
    full = SimpleNamespace(mean=single.mean + 1.0 + 0.1 * rng.random((12, 16, 3)), variance=np.full((12, 16, 3), 0.01))
    settings = ImageKernelSettings(gamma=1.5)
    img, var, rec = kernel_panel(single, full, settings)
    est = estimate(single.mean, single.variance, full.mean, full.variance, settings)
    assert np.array_equal(img, est.mean) and np.array_equal(var, est.variance)
    # the filter pools pixels: the panel's noise is below the unfiltered reference's, and its record has the bias
    assert np.median(var) < 0.5 * np.median(full.variance)
    assert rec["method"] == "groundtruth.kernel_estimate" and rec["median"] > 0 and rec["radius_median"] > 0
    assert rec["settings"]["gamma"] == 1.5
    # disabled: the unfiltered reference, no kernel record
    img, var, rec = kernel_panel(single, full, ImageKernelSettings(enabled=False))
    assert np.array_equal(img, full.mean) and np.array_equal(var, full.variance) and rec is None


def test_a_smaller_multiple_scattering_reference_is_measured_and_shown_at_its_own_size(tmp_path):
    """``--ms-width``: the fast path is box-filtered by the integer factor to the reference's size (the
    references' box filter makes a block's mean the pixel over it), the panel repeats each pixel over its
    block, and the captions say the size."""
    from experiments.figures import _panel_caption, _panels, ms_factor
    from experiments.metrics import pool
    from scene.exr import write_exr
    assert (ms_factor(720, 480, None), ms_factor(720, 480, 720), ms_factor(720, 480, 180),
            ms_factor(180, 120, 45)) == (1, 1, 4, 4)
    for w, h, bad in ((720, 480, 200), (720, 480, 1440), (30, 20, 10)):
        with pytest.raises(ValueError, match=f"--ms-width {bad}"):
            ms_factor(w, h, bad)
    fine = np.random.default_rng(1).random((8, 12, 3))
    assert np.allclose(pool(fine, 4)[1, 2], fine[4:8, 8:12].mean(axis=(0, 1)))
    (tmp_path / "images").mkdir()
    write_exr(tmp_path / "images" / "s.mitsuba_multiple.exr", pool(fine, 4).astype(np.float32))
    write_exr(tmp_path / "images" / "s.fastpath.exr", fine.astype(np.float32))
    row = {"scene": "s", "resolution": [12, 8], "fastpath_ms": {"model": "diffusion", "times_s": {"total": 1.0}},
           "references": {"multiple": {"resolution": [3, 2], "reference": {"integrator": "volpath", "spp": 4},
                                       "metrics_ms_approximation": {"rel_mse": 0.1}}}}
    shown = _panels(tmp_path, row, ("fastpath", "mitsuba_multiple"))
    assert shown["mitsuba_multiple"].shape == fine.shape
    assert np.allclose(shown["mitsuba_multiple"][4:8, 8:12], pool(fine, 4)[1, 2], atol=1e-6)
    assert "3×2" in _panel_caption(row, "mitsuba_multiple")
    assert "box-filtered to its 3×2" in _panel_caption(row, "fastpath_ms")
