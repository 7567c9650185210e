"""How fast each multiple-scattering estimator converges on one scene: equal passes, measured in one run.

Each estimator renders ``passes`` passes of ``spp`` samples per pixel (new seeds), after one uncounted pass
that compiles its kernels. From the passes alone
(their spread, not a per-pixel variance estimate that a heavy tail makes optimistic) it reports:

* the per-pixel relative standard error of the mean of all passes (median and 95th percentile over the lit
  pixels, channel sum), and the time to 3 % median and 10 % 95th percentile projected by the 1/√t law;
* the image sum of every pass, and the largest pass against the median: how heavy the tail is;
* with ``group_passes`` (:func:`held_out`), how honest a short run's error is: the error that groups of
  that many passes report from their own spread, against the spread of the groups' means;
* per part of the estimator (the path tracer, and what :meth:`~groundtruth.estimators.path.PathTracer.photon_parts`
  traces from the lights: the light tracer, the virtual lights' gather), its seconds and its share of
  the per-pixel error (:func:`summarise_parts`): where the error comes from.

A ``kernel`` row is the image-space kernel estimate (:mod:`groundtruth.kernel_estimate`) made from its
estimator's passes and a single-scattering render: its error is its noise and its estimated bias, under
the same keys, and its calibration against held-out passes is recorded (:func:`calibration`).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from groundtruth.reference import lit_pixels

from scene.settings import ImageKernelSettings, ReferenceSettings

_DEFAULT = ReferenceSettings()
TARGET_MEDIAN = 0.03
TARGET_P95 = 0.10
LADDER = (0.3, 0.2, 0.1, 0.05, 0.03, 0.02, 0.01)
"""Median per-pixel errors each row projects its time to (``seconds_to_median``): what a user with another
error in mind, such as the fast path's, reads off."""


@dataclass(frozen=True)
class Estimator:
    """An equiangular estimator of all orders: ``sampling`` (product, directed, hybrid, vpl), ``rr_max`` (the
    roulette's survival cap; None: :data:`groundtruth.estimators.shared.RR_MAX_SURVIVAL`), ``tr_roulette``,
    ``eye_lobe``, ``track_samples``, the photons ``photons_per_sample`` and ``vpl_photons`` and the light
    tracer's ``weight_windows`` (:class:`scene.ReferenceSettings`), and ``kernel``: the
    image-space kernel estimate (:mod:`groundtruth.kernel_estimate`) from it and a single-scattering render
    of equal spp."""

    sampling: str = "hybrid"
    rr_max: float | None = None
    photons_per_sample: float = _DEFAULT.photons_per_sample
    vpl_photons: int = _DEFAULT.vpl_photons
    weight_windows: bool = False
    tr_roulette: float | None = None
    """The ratio tracker's roulette threshold (None: :data:`groundtruth.estimators.shared.TR_ROULETTE`)."""
    eye_lobe: bool = False
    """Whether the light tracer connects through a lobe vertex (:func:`groundtruth.estimators.light_tracing.
    _connect_via_lobe`) instead of at the photon's own vertex."""
    track_samples: int | None = None
    """The light tracer's track-length connections per photon flight (None: :data:`groundtruth.estimators.
    light_tracing.TRACK_SAMPLES`; 0: at its collisions alone)."""
    kernel: bool = False

    @property
    def name(self) -> str:
        return (self.sampling + ("" if self.rr_max is None else f"-rr{self.rr_max:g}")
                + ("" if self.photons_per_sample == _DEFAULT.photons_per_sample
                   else f"-lt{self.photons_per_sample:g}")
                + ("" if self.sampling != "vpl" or self.vpl_photons == _DEFAULT.vpl_photons
                   else f"-vpl{self.vpl_photons}") + ("-ww" if self.weight_windows else "")
                + ("" if self.tr_roulette is None else f"-tr{self.tr_roulette:g}")
                + ("-lobe" if self.eye_lobe else "")
                + ("" if self.track_samples is None else f"-tl{self.track_samples}")
                + ("-kernel" if self.kernel else ""))


@dataclass(frozen=True)
class Passes:
    """Equal passes of ``spp`` samples per pixel: their mean images and second moments (passes, H, W, 3),
    W km⁻² sr⁻¹ and its square, and each pass's seconds."""

    images: np.ndarray
    moments: np.ndarray
    spp: int
    seconds: list[float]
    parts: dict = field(default_factory=dict)
    """Part name → its images per pass, channel sums (passes, H, W); the parts add up to ``images``."""
    part_seconds: dict = field(default_factory=dict)
    """Part name → its seconds per pass."""
    setup_seconds: float = 0.0
    """What the estimator learned before its first pass took (its pilot), s: paid once, whatever the passes."""


def _scene(storm, vol, est: Estimator, width: int, height: int, spp: int, scattering: str = "multiple"):
    from groundtruth.equiangular import equiangular_scene, scene_options
    opts = {} if est.rr_max is None else {"rr_max": float(est.rr_max)}
    if est.tr_roulette is not None:
        opts["tr_roulette"] = float(est.tr_roulette)
    if est.eye_lobe:
        opts["eye_lobe"] = True
    if est.track_samples is not None:
        opts["track_samples"] = int(est.track_samples)
    sampling = est.sampling if scattering == "multiple" else "product"
    opts.update(scene_options(storm, vol, sampling))
    if est.weight_windows and scattering == "multiple":
        opts["weight_windows"] = True
    return equiangular_scene(storm, vol, scattering=scattering, width=width, height=height, spp=spp,
                             sampling=sampling, options=opts)


def render_passes(storm, est: Estimator, *, width: int, height: int, spp: int, passes: int, seed: int = 0,
                  scattering: str = "multiple", stream: int = 0, progress=None) -> Passes:
    """``passes`` passes of ``spp`` samples per pixel of ``est`` (``scattering`` "single": equiangular
    single scattering), after one uncounted pass that compiles the kernels. Pass p's seed is
    seed · 1000003 + ``stream`` · 500001 + p + 1: streams apart never share a seed (passes ≤ 1000)."""
    from groundtruth.mitsuba_scene import render_moments
    from groundtruth.volume import converged_cloud
    vol = converged_cloud(storm)[0] if storm.n_metaballs else None
    mscene, keep = _scene(storm, vol, est, width, height, spp, scattering)
    imgs, moments, secs, parts, part_secs = [], [], [], {}, {}
    for p in range(-1, passes):
        t0 = time.perf_counter()
        pass_seed = seed * 1_000_003 + stream * 500_001 + p + 1
        m1, m2 = render_moments(mscene, spp, pass_seed)
        mine = {"path tracer": (m1, time.perf_counter() - t0)}
        m1, m2 = keep[0].add_photons(storm.scene.camera, width, height, spp, pass_seed, m1, m2,
                                     photons_per_sample=est.photons_per_sample, vpl_photons=est.vpl_photons,
                                     parts=mine)
        if p < 0:
            continue
        imgs.append(np.asarray(m1, dtype=np.float64))
        moments.append(np.asarray(m2, dtype=np.float64))
        secs.append(time.perf_counter() - t0)
        for name, (img, s) in mine.items():
            parts.setdefault(name, []).append(img.sum(-1).astype(np.float32))
            part_secs.setdefault(name, []).append(s)
        if progress:
            progress(p + 1, passes)
    return Passes(np.stack(imgs), np.stack(moments), int(spp), secs,
                  {k: np.stack(v) for k, v in parts.items()}, part_secs, keep[0].pilot_seconds)


def summarise(images: np.ndarray, seconds: list[float], setup: float = 0.0) -> dict:
    """The passes' convergence: per-pixel relative standard error of their mean (median, p95), the projected
    seconds to :data:`TARGET_MEDIAN` and :data:`TARGET_P95` (the passes' time by the 1/√t law, plus the
    ``setup`` seconds paid once), and the tail of the passes' image sums."""
    n = images.shape[0]
    c = images.sum(axis=-1)  # (passes, H, W)
    mean = c.mean(axis=0)
    se = c.std(axis=0, ddof=1) / math.sqrt(n)
    lit = lit_pixels(mean)
    rel = se[lit] / mean[lit]
    med, p95 = float(np.median(rel)), float(np.percentile(rel, 95))
    total = float(sum(seconds))
    sums = c.sum(axis=(1, 2))
    return {"passes": n, "seconds": total + setup, "setup_seconds": setup,
            "seconds_per_pass_median": float(np.median(seconds)),
            "rel_std_error_median": med, "rel_std_error_p95": p95,
            "seconds_to_median_target": setup + total * (med / TARGET_MEDIAN) ** 2,
            "seconds_to_p95_target": setup + total * (p95 / TARGET_P95) ** 2,
            "seconds_to_median": {str(e): setup + total * (med / e) ** 2 for e in LADDER},
            "image_sum_rel_std_error": float(sums.std(ddof=1) / math.sqrt(n) / sums.mean()),
            "largest_pass_over_median": float(sums.max() / np.median(sums)),
            "pass_sums": sums.tolist(), "lit_pixels": int(lit.sum())}


def held_out(images: np.ndarray, group: int) -> dict:
    """How far a run of ``group`` passes understates its error: the passes (passes, H, W, 3) split into
    G = passes // group groups. Per lit pixel (channel sums, relative to the mean of all groups):

    * ``reported``: the median and p95 over the pixels of the standard error a group reports from its
      own passes' spread, the median over the groups: what a run of ``group`` passes says;
    * ``rms_reported``: the root mean square over the groups of that error, per pixel (median over the
      pixels). A sample variance is unbiased, so this matches ``actual`` even where the tail is heavy: a
      heavy tail shows as ``reported`` below both (the typical run sees none of its rare events);
    * ``actual``: the standard deviation of the G group means, that run's actual error (median and p95);
    * ``understatement``: actual / reported medians; a projection from a short run's spread is that
      factor squared too optimistic. The median sample standard deviation of g Gaussian values is
      √(median χ²_{g−1} / (g − 1)) of σ, so light tails give 1.05 at g = 8;
    * z of each group's mean against the mean of the others, by both errors; Gaussian errors give median
      |z| 0.67 and 95 % within 2.

    A tail rarer than one event in ``passes`` passes is unseen by both, so ``actual`` is itself a lower
    bound."""
    c = images.sum(axis=-1).astype(np.float64)
    g = int(group)
    n_groups = c.shape[0] // g
    if g < 2 or n_groups < 4:
        raise ValueError(f"held-out check: {c.shape[0]} passes make {n_groups} groups of {g}; it needs at "
                         "least 4 groups of at least 2 passes")
    c = c[:n_groups * g].reshape((n_groups, g) + c.shape[1:])
    means = c.mean(axis=1)
    mean = means.mean(axis=0)
    lit = lit_pixels(mean)
    own = c.std(axis=1, ddof=1)[:, lit] / math.sqrt(g)
    rms_own = np.sqrt(np.mean(own ** 2, axis=0))  # an unbiased variance, as the spread of the means is
    actual = means.std(axis=0, ddof=1)[lit]
    others = (means.sum(axis=0) - means) / (n_groups - 1)
    var_others = actual ** 2 / (n_groups - 1)
    dev = (means - others)[:, lit]
    z_own = dev / np.sqrt(own ** 2 + var_others)
    rel_own = own / mean[lit]
    reported = float(np.median(np.median(rel_own, axis=1)))
    med = float(np.median(actual / mean[lit]))
    return {"group_passes": g, "groups": n_groups, "reported_rel_std_error_median": reported,
            "reported_rel_std_error_p95": float(np.median(np.percentile(rel_own, 95, axis=1))),
            "rms_reported_rel_std_error_median": float(np.median(rms_own / mean[lit])),
            "actual_rel_std_error_median": med,
            "actual_rel_std_error_p95": float(np.percentile(actual / mean[lit], 95)),
            "understatement": med / reported,
            "z_by_reported": _z_stats(z_own.ravel()),
            "z_by_actual": _z_stats((dev / np.sqrt(actual ** 2 * n_groups / (n_groups - 1))).ravel())}


def agreement(a: Passes, b: Passes) -> dict:
    """Whether two estimators' means agree: per lit pixel (channel sums) z = (Ā − B̄) / √(se_A² + se_B²),
    each standard error from its passes' spread, and the same for the image sums. Equal seeds make the
    two correlated only through their shared parts, which a positive correlation would make conservative."""
    def stats(p):
        c = p.images.sum(-1).astype(np.float64)
        return c.mean(0), c.var(0, ddof=1) / c.shape[0], c.sum((1, 2))
    (ma, va, sa), (mb, vb, sb) = stats(a), stats(b)
    lit = lit_pixels(ma) & lit_pixels(mb)
    z = (ma - mb)[lit] / np.sqrt(va[lit] + vb[lit])
    z_sum = (sa.mean() - sb.mean()) / math.sqrt(sa.var(ddof=1) / sa.size + sb.var(ddof=1) / sb.size)
    return {**_z_stats(z), "image_sum_ratio": float(sa.mean() / sb.mean()), "image_sum_z": float(z_sum)}


def summarise_parts(passes: Passes) -> dict:
    """Per part (:attr:`Passes.parts`): its median seconds per pass, its share of the image, the median and
    95th percentile over the lit pixels of its standard error (from its passes' spread) relative to the
    whole estimate's mean, and the fraction of lit pixels where its standard error is the largest of the
    parts'. The parts draw random numbers of their own, so their variances add up to the whole's."""
    total = passes.images.sum(-1)
    mean = total.mean(0)
    lit = lit_pixels(mean)
    n = total.shape[0]
    se = {k: v.astype(np.float64).std(0, ddof=1)[lit] / math.sqrt(n) for k, v in passes.parts.items()}
    largest = np.argmax(np.stack(list(se.values())), axis=0)
    out = {}
    for i, (k, v) in enumerate(passes.parts.items()):
        rel = se[k] / mean[lit]
        out[k] = {"seconds_per_pass_median": float(np.median(passes.part_seconds[k])),
                  "share_of_image": float(v.astype(np.float64).mean(0)[lit].sum() / mean[lit].sum()),
                  "rel_std_error_median": float(np.median(rel)), "rel_std_error_p95": float(np.percentile(rel, 95)),
                  "largest_error_in": float(np.mean(largest == i))}
    return out


def _finite(x: float) -> float | None:
    """A JSON-safe time: None where the estimated bias keeps the target out of reach."""
    return x if math.isfinite(x) else None


def _radius_stats(full: Passes, single: Passes, radii) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per radius (R, H, W), channel sums: the mean of F_r over the passes, its standard error from their
    spread, and the squared bias bound (|b̂_r| + se(b̂_r))², one standard error of b̂ above its estimate, so
    that a bias too small to see at this noise is not taken for none."""
    from groundtruth.kernel_estimate import Blur
    n = full.images.shape[0]
    shape = tuple(full.images.shape[1:3])
    s = single.images.sum(-1)
    higher = (full.images.sum(-1) - s)[..., None]  # M per pass, channel sums (the filter is linear)
    means, ses, bias2 = [], [], []
    for r in radii:
        g, g2 = Blur(float(r), shape), Blur(math.sqrt(2.0) * float(r), shape)
        gm = np.stack([g.apply(higher[p])[..., 0] for p in range(n)])
        f = s + gm
        b = np.stack([g2.apply(higher[p])[..., 0] for p in range(n)]) - gm
        means.append(f.mean(0))
        ses.append(f.std(0, ddof=1) / math.sqrt(n))
        bias2.append((np.abs(b.mean(0)) + b.std(0, ddof=1) / math.sqrt(n)) ** 2)
    return np.stack(means), np.stack(ses), np.stack(bias2)


def _kernel_error(means, ses, bias2, lit, limit, k: float) -> np.ndarray:
    """With k times the passes and each pixel's radius kept at the one chosen now (``limit``, the estimator's
    own choice): per lit pixel, the relative error √(se² / k + b²) / F. An estimator run that long would
    choose again, smaller radii where the bias then dominates, so this time is an upper bound."""
    at = limit[None]
    pick = (lambda a: np.take_along_axis(a, at, axis=0)[0])
    return (np.sqrt(pick(ses) ** 2 / k + pick(bias2)) / np.maximum(pick(means), 1e-300))[lit]


def _time_factor(means, ses, bias2, lit, limit, stat, target: float) -> float:
    """The smallest factor k (of this run's time) at which ``stat`` of the per-pixel error reaches ``target``
    (inf when the estimated biases keep it above)."""
    for k in np.geomspace(1e-6, 1e7, 800):
        if stat(_kernel_error(means, ses, bias2, lit, limit, float(k))) <= target:
            return float(k)
    return math.inf


def _blocks(img: np.ndarray, b: int) -> np.ndarray:
    """Means over b × b blocks of the last two axes (the image cropped to whole blocks)."""
    h, w = img.shape[-2] // b * b, img.shape[-1] // b * b
    x = img[..., :h, :w]
    return x.reshape(x.shape[:-2] + (h // b, b, w // b, b)).mean(axis=(-3, -1))


def _z_stats(z: np.ndarray) -> dict:
    return {"median_abs_z": float(np.median(np.abs(z))), "within_2": float(np.mean(np.abs(z) <= 2.0)),
            "mean_z": float(np.mean(z))}


def calibration(full: Passes, single: Passes, settings: ImageKernelSettings = ImageKernelSettings(),
                first: int | None = None, block: int = 3) -> dict:
    """How honest the kernel estimate's own error is: the estimate from the ``first`` passes (None: a quarter)
    (:func:`groundtruth.kernel_estimate.estimate`, with the per-pixel variances a reference of their spp
    holds) against the unbiased mean of the rest, z = (F − Ā) / √(err² + Var Ā) per lit pixel (channel
    sums); Gaussian errors give median |z| 0.67 and 95 % within 2. An unbiased mean of few samples from a
    heavy-tailed estimator reads low in most pixels; ``blocks`` repeats the test on block × block means,
    where the tail is lighter, with the mean of the pixels' errors as the block's (an upper bound)."""
    from groundtruth.kernel_estimate import estimate
    from groundtruth.reference import merge_passes
    h = max(1, full.images.shape[0] // 4) if first is None else int(first)
    if not 1 <= h < full.images.shape[0] - 1:
        raise ValueError(f"calibration from {h} passes: must leave at least 2 of {full.images.shape[0]} for the truth")

    def merged(p: Passes):  # as a reference of these passes holds them: pooled mean, variance of the mean
        return merge_passes([p.spp] * h, list(p.images[:h]), list(p.moments[:h]))
    est = estimate(*merged(single), *merged(full), settings)
    rest = full.images[h:].sum(-1)
    truth = rest.mean(0)
    var_t = rest.var(0, ddof=1) / rest.shape[0]
    lit = lit_pixels(truth)
    err = est.sum_error()
    f = est.mean.sum(-1)
    z = (f - truth)[lit] / np.sqrt(err[lit] ** 2 + var_t[lit])
    rb = _blocks(rest, block)
    lit_b = lit_pixels(rb.mean(0))
    zb = ((_blocks(f, block) - rb.mean(0)) / np.sqrt(_blocks(err, block) ** 2 + rb.var(0, ddof=1) / rb.shape[0]))[lit_b]
    return {**_z_stats(z), "passes": h, "blocks": {"size": block, **_z_stats(zb.ravel())},
            **{f"estimate_{k}": v for k, v in est.rel_error().items()}}


def summarise_kernel(full: Passes, single: Passes, settings: ImageKernelSettings = ImageKernelSettings(),
                     radii=None, calibrate_with: int | None = None) -> dict:
    """The kernel estimate's convergence (:mod:`groundtruth.kernel_estimate`): its per-pixel relative error at
    the radii it chooses (its noise from the passes' spread, and its bias bound) and the projected time to
    the targets at those radii, the noise falling as 1/√t and the bias fixed (:func:`_kernel_error`)."""
    from groundtruth.kernel_estimate import ici_limit, ladder, pooled_variance
    k = settings
    radii = ladder(full.images.shape[1:3], k.size_fraction) if radii is None else radii
    means, ses, bias2 = _radius_stats(full, single, radii)
    # the standard errors pooled as estimate() pools its variances (there before filtering, here after)
    ses = np.stack([np.sqrt(pooled_variance(se[..., None] ** 2, k.variance_pool)[..., 0]) for se in ses])
    lit = lit_pixels(full.images.sum(-1).mean(0))
    limit = ici_limit(list(means), list(ses), k.gamma, k.limit_window)
    err = _kernel_error(means, ses, bias2, lit, limit, 1.0)
    total = float(sum(full.seconds) + sum(single.seconds))
    k_med = _time_factor(means, ses, bias2, lit, limit, np.median, TARGET_MEDIAN)
    k_p95 = _time_factor(means, ses, bias2, lit, limit, lambda e: np.percentile(e, 95), TARGET_P95)
    sums = full.images.sum(axis=(1, 2, 3))
    return {"passes": full.images.shape[0], "seconds": total,
            "seconds_single": float(sum(single.seconds)),
            "rel_std_error_median": float(np.median(err)), "rel_std_error_p95": float(np.percentile(err, 95)),
            "seconds_to_median_target": _finite(total * k_med), "seconds_to_p95_target": _finite(total * k_p95),
            "seconds_to_median": {str(e): _finite(total * _time_factor(means, ses, bias2, lit, limit, np.median, e))
                                  for e in LADDER},
            "radius_px_median": float(np.median(np.asarray(radii)[limit[lit]])),
            "largest_pass_over_median": float(sums.max() / np.median(sums)),
            "calibration": calibration(full, single, settings, calibrate_with), "lit_pixels": int(lit.sum())}


def measure(storm, estimators: list[Estimator], *, width: int, height: int, spp: int, passes: int, seed: int = 0,
            progress=None, calibrate_with: int | None = None, group_passes: int | None = None) -> list[dict]:
    """One row per estimator, all rendered in this run (their times compare). A kernel row reuses the
    passes of its unfiltered estimator when that is in the list (the same seeds render the same images).
    With ``group_passes`` every unfiltered row has its :func:`held_out` check, and its ``agreement`` with
    each unfiltered row before it."""
    from dataclasses import replace
    done: dict = {}
    rows = []

    def passes_of(est, scattering="multiple"):
        base = replace(est, kernel=False) if scattering == "multiple" else Estimator("product", est.rr_max)
        key = (base, scattering)  # single scattering is the product sampler's whatever the estimator
        if key not in done:
            name = est.name + ("" if scattering == "multiple" else " (single)")
            # single scattering has a seed stream of its own: the kernel's variance assumes S and A independent
            done[key] = render_passes(storm, key[0], width=width, height=height, spp=spp, passes=passes,
                                      seed=seed, stream=int(scattering != "multiple"), scattering=scattering,
                                      progress=(lambda p, n, e=name: progress(e, p, n)) if progress else None)
        return done[key]
    for est in estimators:
        full = passes_of(est)
        summary = (summarise_kernel(full, passes_of(est, "single"), storm.scene.reference.image_kernel,
                                    calibrate_with=calibrate_with) if est.kernel
                   else {**summarise(full.images, full.seconds, full.setup_seconds), "parts": summarise_parts(full)})
        if group_passes and not est.kernel:
            summary["held_out"] = held_out(full.images, group_passes)
            summary["agreement"] = {r["name"]: agreement(full, passes_of(Estimator(**r["estimator"])))
                                    for r in rows if not r["estimator"]["kernel"]}
        rows.append({"estimator": asdict(est), "name": est.name, "width": width, "height": height,
                     "spp_per_pass": spp, **summary})
    return rows
