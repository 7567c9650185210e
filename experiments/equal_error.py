"""``bench --equal-error``: how long Mitsuba takes to reach the fast path's error, and 1 % relative RMSE.

For an unbiased Monte Carlo image of n samples per pixel, the relative MSE
against the truth is, in expectation, its variance term

    rel MSE(n) = Σ_pixels Var[L̂_n] / Σ r² = c / n,   c = n Σ Var[L̂_n] / Σ r²,

r the reference. Each integrator is probed with ``probe_spp`` samples per
pixel (``passes`` independent passes, so the variance of the mean is
estimated from the passes' moments): that gives c and the time per sample
per pixel, hence

* n_fast = c / e_fast and its time, e_fast the fast path's relative MSE
  against the single-scattering reference with that reference's own noise
  subtracted (``rel_mse_debiased``): the Mitsuba time to be as close to the
  truth as the fast path (equal-error time);
* n_1% = c / 0.01² and its time: the time to 1 % relative RMSE (issue #4's
  efficiency figure), and the relative RMSE reached in the fast path's time;
* the ratio of the two integrators' times, from one run.

Caveat, recorded in the JSON: with point lights inside a medium, stock
``volpath``'s estimator has infinite variance (1/r² near the lights); its
sample variance then underestimates c at any finite n, so its extrapolated
times are optimistic (lower bounds in practice). The probe's measured rel MSE
against the reference is reported beside the model's c / n as a check.
Multiple scattering has no converged reference here: c is normalised by the
probe's own mean, and a probe whose c approaches n (one sample dominating
each pixel's estimate) is flagged ``firefly_dominated``: its extrapolation is
not meaningful.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import scene
from scene.atomic import write_json

from .metrics import rel_mse_debiased
from .provenance import provenance

INTEGRATORS = {"equiangular": ("equiangular", "product"), "equiangular-kulla": ("equiangular", "kulla"),
               "volpath": ("volpath", "product")}
"""Probe label → (integrator, the equiangular estimator): the product sampler, the first estimator, stock volpath."""


def variance_constant(variance_of_mean: np.ndarray, n: int, norm: np.ndarray) -> float:
    """c = n Σ Var[L̂_n] / Σ r² (the per-sample relative variance of the whole image)."""
    return float(n * np.sum(variance_of_mean) / max(np.sum(np.asarray(norm, dtype=np.float64) ** 2), 1e-300))


def run(s: scene.Scene, out: Path, width: int, height: int, ref_spp: int, probe_spp: dict, passes: int,
        scatterings: list[str], render_reference: bool, scene_ref: str, device: str = "auto") -> dict:
    from fastpath.renderer import FastRenderer
    from .references import ReferenceSettings, reference

    storm = scene.build_storm(s)
    r = FastRenderer(device=device)
    r.render(storm, width, height)  # warm
    frame = r.render(storm, width, height)
    fast, t_fast = frame.layers["view"].astype(np.float64), frame.times["total"]
    ref = reference(storm, ReferenceSettings(scattering="single", spp=ref_spp, passes=min(16, ref_spp), width=width,
                                             height=height, integrator="equiangular"),
                    scene_ref=scene_ref, allow_render=render_reference)
    m = ref.mean.astype(np.float64)
    e_fast = rel_mse_debiased(m, ref.variance, fast)
    res = {"scene": s.name, "scene_hash": storm.hash, "resolution": [width, height],
           "fastpath": {"frame_s": t_fast, "rel_mse_vs_single": e_fast},
           "reference": ref.summary(),
           "model": "rel MSE(n) = c / n from each probe's own variance (see experiments/equal_error.py)",
           "caveat": ("volpath with point lights has infinite variance: its c, and so its times, are underestimated; "
                      "a firefly-dominated probe (c near its spp) gives only a lower bound on c"),
           "modes": {}}
    for mode in scatterings:
        rows = {}
        for integ, (integrator, sampling) in INTEGRATORS.items():
            n = probe_spp[integrator][mode]
            probe = reference(storm, ReferenceSettings(scattering=mode, spp=n, passes=passes, seed=7, width=width,
                                                       height=height, integrator=integrator, sampling=sampling),
                              scene_ref=scene_ref, allow_render=render_reference)
            wall = float(probe.sidecar.get("wall_time_s") or float("nan"))
            norm = m if mode == "single" else probe.mean
            c = variance_constant(probe.variance, n, norm)
            per_spp = wall / n
            row = {"probe_spp": n, "probe_wall_s": wall, "c": c, "s_per_spp": per_spp,
                   "rel_rmse_at_probe_model": float(np.sqrt(c / n)),
                   "time_to_1pct_rmse_s": c / 1e-4 * per_spp,
                   "rel_rmse_in_fastpath_time": float(np.sqrt(c / max(t_fast / per_spp, 1e-300))),
                   # c cannot exceed n when one sample per pixel dominates (Σ Var / Σ mean² → 1): then the
                   # probe saw fireflies, not the variance, and its extrapolation means nothing
                   "firefly_dominated": bool(c > 0.5 * n)}
            if mode == "single":
                row["rel_mse_at_probe_measured"] = rel_mse_debiased(m, ref.variance, probe.mean.astype(np.float64))
                row["rel_mse_at_probe_model"] = c / n
                row["time_to_fastpath_error_s"] = c / max(e_fast, 1e-300) * per_spp
                row["time_to_fastpath_error_over_fastpath"] = row["time_to_fastpath_error_s"] / t_fast
            row["reference"] = probe.summary()
            rows[integ] = row
            print(f"{s.name} {mode} {integ}: c = {c:.3g}, {per_spp * 1e3:.1f} ms/spp, 1 % RMSE in "
                  f"{row['time_to_1pct_rmse_s']:.3g} s" + (f", the fast path's error in {row['time_to_fastpath_error_s']:.3g} s"
                                                            if mode == "single" else ""), file=sys.stderr)
        rows["volpath_over_equiangular_time"] = rows["volpath"]["time_to_1pct_rmse_s"] / rows["equiangular"]["time_to_1pct_rmse_s"]
        rows["kulla_over_product_time"] = (rows["equiangular-kulla"]["time_to_1pct_rmse_s"]
                                           / rows["equiangular"]["time_to_1pct_rmse_s"])
        res["modes"][mode] = rows
    res["command"] = "python -m " + " ".join(["experiments"] + sys.argv[1:])
    res["provenance"] = provenance()
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "equal-error.json", res)
    return res
