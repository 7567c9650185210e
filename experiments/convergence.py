"""How fast each multiple-scattering estimator converges on one scene: equal passes, measured in one run.

Each estimator renders ``passes`` passes of ``spp`` samples per pixel (new seeds), after one uncounted pass
that compiles its kernels. From the passes alone
(their spread, not a per-pixel variance estimate that a heavy tail makes optimistic) it reports:

* the per-pixel relative standard error of the mean of all passes (median and 95th percentile over the lit
  pixels, channel sum), and the time to 3 % median and 10 % 95th percentile projected by the 1/√t law;
* the image sum of every pass, and the largest pass against the median: how heavy the tail is.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from scene.settings import ReferenceSettings

_DEFAULT = ReferenceSettings()
TARGET_MEDIAN = 0.03
TARGET_P95 = 0.10


@dataclass(frozen=True)
class Estimator:
    """An equiangular estimator of all orders: ``sampling`` (product, directed, hybrid), ``rr_max`` (the
    roulette's survival cap; None: :data:`groundtruth.estimators.shared.RR_MAX_SURVIVAL`) and the hybrid's
    ``photons_per_sample`` (:class:`scene.ReferenceSettings`)."""

    sampling: str = "hybrid"
    rr_max: float | None = None
    photons_per_sample: float = _DEFAULT.photons_per_sample

    @property
    def name(self) -> str:
        return (self.sampling + ("" if self.rr_max is None else f"-rr{self.rr_max:g}")
                + ("" if self.photons_per_sample == _DEFAULT.photons_per_sample
                   else f"-lt{self.photons_per_sample:g}"))


def _scene(storm, vol, est: Estimator, width: int, height: int, spp: int):
    from groundtruth.equiangular import equiangular_scene
    from groundtruth.estimators.light_tracing import near_distance
    opts = {} if est.rr_max is None else {"rr_max": float(est.rr_max)}
    if est.sampling == "hybrid":
        opts["near"] = near_distance(storm.scene.camera.position, vol.lo, vol.hi) if vol is not None else 0.0
    return equiangular_scene(storm, vol, scattering="multiple", width=width, height=height, spp=spp,
                             sampling=est.sampling, options=opts)


def render_passes(storm, est: Estimator, *, width: int, height: int, spp: int, passes: int, seed: int = 0,
                  progress=None) -> tuple[np.ndarray, list[float]]:
    """(the passes' mean images (passes, H, W, 3), W km⁻² sr⁻¹; each pass's seconds)."""
    from groundtruth.estimators.light_tracing import add_light_traced
    from groundtruth.mitsuba_scene import render_moments
    from groundtruth.volume import converged_cloud
    vol = converged_cloud(storm)[0] if storm.n_metaballs else None
    mscene, keep = _scene(storm, vol, est, width, height, spp)
    imgs, secs = [], []
    for p in range(-1, passes):  # pass −1 compiles the kernels and is not counted
        t0 = time.perf_counter()
        m1, m2 = render_moments(mscene, spp, seed * 1_000_003 + p + 1)
        if est.sampling == "hybrid":
            m1, m2 = add_light_traced(keep[0], storm, width, height, spp, seed * 1_000_003 + p + 1, m1, m2,
                                      photons_per_sample=est.photons_per_sample)
        if p < 0:
            continue
        imgs.append(np.asarray(m1, dtype=np.float64))
        secs.append(time.perf_counter() - t0)
        if progress:
            progress(p + 1, passes)
    return np.stack(imgs), secs


def summarise(images: np.ndarray, seconds: list[float]) -> dict:
    """The passes' convergence: per-pixel relative standard error of their mean (median, p95), the projected
    seconds to :data:`TARGET_MEDIAN` and :data:`TARGET_P95`, and the tail of the passes' image sums."""
    n = images.shape[0]
    c = images.sum(axis=-1)  # (passes, H, W)
    mean = c.mean(axis=0)
    se = c.std(axis=0, ddof=1) / math.sqrt(n)
    lit = mean > 1e-6 * max(float(mean.max()), 1e-300)
    rel = se[lit] / mean[lit]
    med, p95 = float(np.median(rel)), float(np.percentile(rel, 95))
    total = float(sum(seconds))
    sums = c.sum(axis=(1, 2))
    return {"passes": n, "seconds": total, "seconds_per_pass_median": float(np.median(seconds)),
            "rel_std_error_median": med, "rel_std_error_p95": p95,
            "seconds_to_median_target": total * (med / TARGET_MEDIAN) ** 2,
            "seconds_to_p95_target": total * (p95 / TARGET_P95) ** 2,
            "image_sum_rel_std_error": float(sums.std(ddof=1) / math.sqrt(n) / sums.mean()),
            "largest_pass_over_median": float(sums.max() / np.median(sums)),
            "pass_sums": sums.tolist(), "lit_pixels": int(lit.sum())}


def measure(storm, estimators: list[Estimator], *, width: int, height: int, spp: int, passes: int, seed: int = 0,
            progress=None) -> list[dict]:
    """One row per estimator, all rendered in this run (their times compare)."""
    rows = []
    for est in estimators:
        imgs, secs = render_passes(storm, est, width=width, height=height, spp=spp, passes=passes, seed=seed,
                                   progress=(lambda p, n, e=est: progress(e.name, p, n)) if progress else None)
        rows.append({"estimator": asdict(est), "name": est.name, "width": width, "height": height,
                     "spp_per_pass": spp, **summarise(imgs, secs)})
    return rows
