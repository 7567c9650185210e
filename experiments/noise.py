"""How noisy is the reference? Relative RMSE and time of reference renders against spp.

For each spp in the list a reference is rendered (or taken from the cache) and
compared with an independent reference of ``ref_spp`` samples (another seed).
Two estimates of the relative RMSE are reported, over all pixels and channels:

* measured: sqrt(max(mean((X − R)²) − mean(Var R), 0)) / mean(R), i.e. the
  mean squared difference to the high-spp render with the reference's own
  variance removed (unbiased for the MSE of X);
* estimated: sqrt(mean(Var X)) / mean(X), from X's own per-pixel variance
  (unreliable where the estimator has infinite variance, as stock volpath's
  1/r² next-event estimate near point lights does).

Both are also reported over the pixels farther than 2 px from every point
source's projection (``*_away``): a pixel whose footprint contains a source
sees radiance ∝ 1/h (h the ray's distance to the source), whose variance over
the footprint diverges logarithmically for any estimator, so those few pixels
dominate the whole-image figure.

Also the per-channel ratio of multiple to single scattering of the two
highest-spp renders. Results: ``results/groundtruth-noise/<scene>/noise.json``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

import scene
from scene.atomic import write_json

from .provenance import provenance


def rel_rmse(ref_mean: np.ndarray, ref_var: np.ndarray, x: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Relative RMSE of image x against a noisy reference, its own variance removed (see module doc)."""
    if mask is not None:
        ref_mean, ref_var, x = ref_mean[mask], ref_var[mask], x[mask]
    mse = float(np.mean((x - ref_mean) ** 2) - np.mean(ref_var))
    return float(np.sqrt(max(mse, 0.0)) / np.mean(ref_mean))


def rel_rmse_estimated(mean: np.ndarray, var: np.ndarray, mask: np.ndarray | None = None) -> float:
    if mask is not None:
        mean, var = mean[mask], var[mask]
    return float(np.sqrt(np.mean(var)) / max(np.mean(mean), 1e-30))


def run(s: scene.Scene, spps: list[int], ref_spp: int | dict, width: int, height: int, modes: list[str], out: Path,
        passes: int = 1, integrator: str = "volpath", ref_integrator: str | None = None) -> dict:
    from .references import ReferenceSettings, reference

    from scene.camera import far_from_points
    storm = scene.build_storm(s)
    cam = scene.CameraSpec(**{**s.camera.__dict__, "width": width, "height": height})
    away = far_from_points(cam, storm.sources.position, 2.0)
    rows = []
    best = {}
    for mode in modes:
        mode_spp = ref_spp[mode] if isinstance(ref_spp, dict) else ref_spp
        ref_set = ReferenceSettings(scattering=mode, spp=mode_spp, passes=max(1, min(passes, mode_spp)),
                                    seed=1, width=width, height=height, integrator=ref_integrator or integrator)
        ref = reference(storm, ref_set)
        best[mode] = ref.mean
        for spp in spps:
            t0 = time.perf_counter()
            r = reference(storm, ReferenceSettings(scattering=mode, spp=spp, passes=1, seed=0, width=width,
                                                   height=height, integrator=integrator))
            rows.append({
                "scattering": mode, "integrator": integrator, "spp": spp, "render_s": r.sidecar["wall_time_s"],
                "rel_rmse_measured": rel_rmse(ref.mean, ref.variance, r.mean),
                "rel_rmse_estimated": rel_rmse_estimated(r.mean, r.variance),
                "rel_rmse_measured_away": rel_rmse(ref.mean, ref.variance, r.mean, away),
                "rel_rmse_estimated_away": rel_rmse_estimated(r.mean, r.variance, away),
                "wall_s_this_run": time.perf_counter() - t0,
            })
            print(f"{s.name} {mode:8s} {integrator:11s} {spp:6d} spp  {r.sidecar['wall_time_s']:8.1f} s  "
                  f"rel. RMSE {rows[-1]['rel_rmse_measured']:.3f} (estimated {rows[-1]['rel_rmse_estimated']:.3f}); "
                  f"> 2 px from sources {rows[-1]['rel_rmse_measured_away']:.3f} "
                  f"(estimated {rows[-1]['rel_rmse_estimated_away']:.3f})")
        rows.append({"scattering": mode, "spp": mode_spp, "render_s": ref.sidecar["wall_time_s"], "role": "reference",
                     "integrator": ref_set.integrator,
                     "rel_rmse_estimated": rel_rmse_estimated(ref.mean, ref.variance),
                     "rel_rmse_estimated_away": rel_rmse_estimated(ref.mean, ref.variance, away)})
    result = {"scene": s.name, "scene_hash": storm.hash, "resolution": [width, height], "rows": rows,
              "reference_integrator": ref_integrator or integrator,
              "provenance": provenance()}
    if "single" in best and "multiple" in best:
        result["multiple_over_single"] = (best["multiple"].mean(axis=(0, 1)) / best["single"].mean(axis=(0, 1))).tolist()
        print(f"multiple / single per channel (R, G, B): {np.round(result['multiple_over_single'], 3).tolist()}")
    write_json(out / "noise.json", result)
    scene.save(s, out / "scene.toml")
    return result
