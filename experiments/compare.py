"""``compare``: the fast path against the Mitsuba reference, single and multiple scattering.

For each scattering mode the reference comes from the cache (``--render-reference``
renders a missing one): single scattering with the equiangular integrator
(what the paper computes), multiple scattering with ``--ms-estimator`` (the
equiangular vpl estimator by default). With both modes, the multiple-scattering image
compared against is the image-space kernel estimate from the two references
(:mod:`groundtruth.kernel_estimate`), its variance the noise the metrics
subtract (its estimated bias is in the row's ``kernel`` record).
Metrics (:mod:`experiments.metrics`, ``(reference, test)``): relative MSE (raw
and with the reference's noise subtracted), RMSE, mean relative error, mean
HDR-FLIP, SSIM of the tone-mapped images (scikit-image; exposure 1 / the
reference's 99th-percentile luminance, sRGB transfer, :func:`scene.colour_space.to_display`),
and the brightness ratio; the fast path's stage times and the reference's
wall time. A reference whose own noise (Σ Var / Σ r²) exceeds a tenth of the
relative MSE is flagged (``reference_noise_dominates``): stock ``volpath``
with point lights has infinite variance, and at a few dozen spp its
multiple-scattering image is mostly noise. Writes ``compare.json``, the resolved ``scene.toml``, the fast
path's EXR and PNG panels (fast, reference, log₂ ratio, FLIP map). Each mode
also measures the fast path with the octave approximation of multiple
scattering (:mod:`fastpath.beyond.multiple_scattering`, cloud and glow: beyond the
paper) as ``ms_approximation``, with its frame time over the plain frame's.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import scene
from scene.tomlio import to_dict
from scene.atomic import write_json
from scene.colour_space import to_display
from scene.exr import write_exr

from .metrics import all_metrics, flip_hdr
from .provenance import provenance



def exposure_of(reference: np.ndarray) -> float:
    """1 / the 99th percentile of the reference's mean channel: the tone mapping of every panel and of SSIM."""
    p = float(np.percentile(reference.mean(axis=-1), 99))
    return 1.0 / p if p > 0 else 1.0


def ssim_tonemapped(reference: np.ndarray, test: np.ndarray, exposure: float) -> float:
    """SSIM of the display images (sRGB in [0, 1]) at the given exposure."""
    from skimage.metrics import structural_similarity
    a, b = to_display(reference, exposure), to_display(test, exposure)
    side = min(a.shape[0], a.shape[1])
    win = min(7, side if side % 2 else side - 1)
    return float(structural_similarity(a, b, channel_axis=2, data_range=1.0, win_size=win))


def truncation_check(storm: scene.Storm, share: float = 0.99) -> dict:
    """What the scene's T keeps of the uncut single-scattered glow, with a warning on stderr when it is less
    than ``share`` (that part of the fast path's error is the paper's truncation, Eq. 5)."""
    from .truncation import glow_sum, kept_fraction, truncation_keeping
    T = storm.scene.fastpath.truncation
    uncut = glow_sum(storm)
    kept = kept_fraction(storm, T, uncut=uncut)
    out = {"T_km": T, "kept_fraction": kept.tolist(), "share": share, "T_keeping_share_km": None}
    if np.all(kept >= share):
        return out
    out["T_keeping_share_km"] = truncation_keeping(storm, share, uncut=uncut)
    print(f"warning: fastpath.truncation = {T:g} km keeps {100 * kept.min():.1f}–{100 * kept.max():.1f} % of the "
          f"single-scattered glow; {100 * share:g} % needs T ≥ {out['T_keeping_share_km']:.3g} km "
          f"(python -m experiments glow-study)", file=sys.stderr)
    return out


def run(s: scene.Scene, out: Path, width: int, height: int, scatterings: list[str], spp: dict[str, int],
        passes: int, render_reference: bool, scene_ref: str, device: str = "auto", executor=None) -> dict:
    """``executor`` (:mod:`experiments.executors`) renders missing references' passes as tasks (None: here)."""
    from fastpath.renderer import FastRenderer
    from .references import reference, settings_for

    storm = scene.build_storm(s)
    refs = {}  # first: a missing reference stops the run before anything is rendered or written
    for mode in scatterings:
        st = settings_for(mode, s.reference, spp=spp[mode], passes=passes, width=width, height=height)
        refs[mode] = reference(storm, st, scene_ref=scene_ref, allow_render=render_reference, executor=executor)
    truncation = truncation_check(storm)
    r = FastRenderer(device=device)
    r.render(storm, width, height)  # warm: precomputations and shader compilation
    frame = r.render(storm, width, height)
    fast = frame.layers["view"]
    # beyond the paper: the fast path's multiple-scattering approximation (cloud and glow)
    from scene.settings import DEFAULT_MS_MODEL
    ms = scene.multiple_scattering_model(DEFAULT_MS_MODEL)
    ms_storm = scene.with_fastpath(storm, multiple_scattering=ms)  # same physics, same reference
    ms_T = ms_storm.scene.fastpath.table_truncation
    r.render(ms_storm, width, height)  # warm: its table
    ms_frame = r.render(ms_storm, width, height)
    fast_ms = ms_frame.layers["view"]
    out.mkdir(parents=True, exist_ok=True)
    write_exr(out / "fastpath.exr", fast, metadata={"scene_hash": storm.hash, "layer": "view"})
    res = {"scene": s.name, "scene_hash": storm.hash, "resolution": [width, height], "truncation": truncation,
           "fastpath": {"times_s": frame.times, "info": frame.info}, "modes": {}}
    panels = []
    for mode in scatterings:
        ref = refs[mode]
        m, var, kernel = ref.mean.astype(np.float64), ref.variance, None
        if mode == "multiple" and "single" in refs:
            from .references import kernel_panel
            m, var, kernel = kernel_panel(refs["single"], ref, s.reference.image_kernel)
        exp = exposure_of(m)
        row = {"reference": ref.summary(), **({"kernel": kernel} if kernel else {}),
               "metrics": all_metrics(m, fast, var), "ssim_tonemapped": ssim_tonemapped(m, fast, exp),
               "exposure": exp}
        row["ms_approximation"] = {"model": DEFAULT_MS_MODEL, "settings": to_dict(ms), "truncation_km": ms_T,
                                   "metrics": all_metrics(m, fast_ms, var),
                                   "frame_s": ms_frame.times["total"],
                                   "frame_ratio_over_single": ms_frame.times["total"] / frame.times["total"]}
        row["time_ratio_reference_over_fastpath"] = (ref.sidecar.get("wall_time_s") or float("nan")) / frame.times["total"]
        noise = row["metrics"]["reference_noise_rel_mse"]
        row["reference_noise_dominates"] = bool(noise > 0.1 * row["metrics"]["rel_mse"])
        res["modes"][mode] = row
        panels.append((mode, m, exp))
        mm = row["metrics"]
        print(f"{s.name} vs {mode} ({ref.summary()['integrator']}, {ref.sidecar.get('spp')} spp): rel MSE {mm['rel_mse']:.4f} "
              f"(noise-free {mm['rel_mse_debiased']:.4f}), mean rel. error {mm['mean_rel_error']:.3f}, "
              f"FLIP {mm['flip_hdr']:.3f}, SSIM {row['ssim_tonemapped']:.3f}, brightness {np.round(mm['mean_ratio'], 3).tolist()}",
              file=sys.stderr)
        mm2 = row["ms_approximation"]["metrics"]
        print(f"  with the {DEFAULT_MS_MODEL} approximation of multiple scattering: rel MSE {mm2['rel_mse']:.4f}, mean rel. error "
              f"{mm2['mean_rel_error']:.3f}, brightness {np.round(mm2['mean_ratio'], 3).tolist()}", file=sys.stderr)
        if row["reference_noise_dominates"]:
            print(f"  warning: the reference's own noise (rel MSE {noise:.3g}) is not small against the error: "
                  f"render it with more spp before trusting these numbers", file=sys.stderr)
    res["command"] = "python -m " + " ".join(["experiments"] + sys.argv[1:])
    res["provenance"] = provenance()
    write_json(out / "compare.json", res)
    scene.save(s, out / "scene.toml")
    _plot(out / "compare.png", fast, panels)
    return res


def _plot(path: Path, fast: np.ndarray, panels: list) -> None:
    """``compare.pdf`` and a 2× ``compare.png`` (:mod:`experiments.figure_style`): per reference, the fast path
    at the reference's exposure, the reference, and two error maps with labelled colour bars."""
    from . import figure_style as fs
    with fs.style() as plt:
        fig, ax = plt.subplots(len(panels), 4, figsize=(14, 2.9 * len(panels)), squeeze=False)
        for i, (mode, m, exp) in enumerate(panels):
            fs.show(ax[i, 0], fast, exp, f"fast path (exposure of Mitsuba {mode})", fs.exposure_label(exp))
            fs.show(ax[i, 1], m, exp, f"Mitsuba {mode}", fs.exposure_label(exp))
            ratio = np.log2(np.maximum(fast.mean(-1), 1e-12) / np.maximum(m.mean(-1), 1e-12))
            im = ax[i, 2].imshow(ratio, vmin=-3, vmax=3, cmap="RdBu_r")
            ax[i, 2].set_title("fast path against the reference")
            fs.colourbar(fig, im, ax[i, 2], "log₂(fast / reference), channel mean")
            im = ax[i, 3].imshow(flip_hdr(m, fast)[1], vmin=0, vmax=1, cmap="magma")
            ax[i, 3].set_title("HDR-FLIP")
            fs.colourbar(fig, im, ax[i, 3], "HDR-FLIP error (0: none, 1: most)")
        for a in ax.ravel():
            a.set_xticks([])
            a.set_yticks([])
        fig.tight_layout()
        fs.save(fig, path.with_suffix(""))
        plt.close(fig)
