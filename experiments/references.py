"""The verbs' references: the stored-reference root, and the command that makes a missing reference.

Stored references (those of the error-regression tests, kept in the repository) live in
``$TESTBED_REFERENCES`` if set, else ``tests/references`` in the current working directory (the CLI's
``--references`` sets it).
"""

from __future__ import annotations

import os
import shlex
from dataclasses import fields
from pathlib import Path

import numpy as np

from groundtruth.reference import MissingReference, Reference, ReferenceSettings  # noqa: F401 (for the verbs)
from groundtruth.reference import reference as _reference
from scene import Storm
from scene.settings import ImageKernelSettings


def stored_root() -> Path:
    """The folder of stored references: ``$TESTBED_REFERENCES``, else ``tests/references`` here."""
    return Path(os.environ.get("TESTBED_REFERENCES") or Path.cwd() / "tests" / "references")


def merged_root() -> Path:
    """The folder of merged references refined across runs (``refine-reference``): ``references/`` under the
    results root."""
    from .verbs.common import results_root
    return results_root() / "references"


def settings_for(mode: str, base: ReferenceSettings, **kw) -> ReferenceSettings:
    """The reference settings of a comparison's ``mode`` ('single': the equiangular product estimator;
    'multiple': ``base.ms_estimator``), the rest of ``base`` kept; ``kw``: spp, passes, size."""
    integrator, _, sampling = ("equiangular.product" if mode == "single" else base.ms_estimator).partition(".")
    kept = {f.name: getattr(base, f.name) for f in fields(base)}
    return ReferenceSettings(**{**kept, "scattering": mode, "integrator": integrator,
                                "sampling": sampling or "product", **kw})


MIN_SPREAD_PASSES = 8
"""The fewest passes whose spread gives the kernel estimate's variance (P − 1 = 7 degrees of freedom per
pixel, a chi-square's relative spread √(2/7) ≈ 0.53; the medians a caption quotes are far steadier); with
fewer, the per-pixel variances."""


def kernel_panel(single: Reference, multiple: Reference, settings: ImageKernelSettings):
    """The multiple-scattering image a comparison shows: the image-space kernel estimate from the two
    references (:mod:`groundtruth.kernel_estimate`), or the unfiltered reference where ``settings`` is not
    enabled. Returns (image, its variance per pixel, a record with its per-pixel error, noise and estimated
    bias). The variance is what a metric may subtract as the reference's noise; the bias is not noise and
    stays in the record. Where the all-orders reference keeps its passes, the variance is their spread
    (:func:`groundtruth.kernel_estimate.spread_variance`): a light tracer's splats correlate neighbouring
    pixels, and the filter pools exactly those."""
    from dataclasses import replace

    from groundtruth.kernel_estimate import estimate, spread_variance
    from groundtruth.reference import pass_means
    if not settings.enabled:
        return multiple.mean.astype(np.float64), multiple.variance, None
    est = estimate(single.mean, single.variance, multiple.mean, multiple.variance, settings)
    passes = pass_means(multiple) if getattr(multiple, "path", None) is not None else None
    if passes is not None and len(passes[0]) >= MIN_SPREAD_PASSES:
        est = replace(est, variance=spread_variance(single.variance, passes[1], passes[0], est.radius))
        how = f"the spread of its {len(passes[0])} passes"
    else:
        how = "the per-pixel variances (pixels taken as independent)"
    return est.mean, est.variance, {"method": "groundtruth.kernel_estimate", "settings": vars(settings).copy(),
                                    "variance_from": how, **est.rel_error()}


def make_command(scene_ref: str, s: ReferenceSettings) -> str:
    """The CLI command that renders this reference into the cache."""
    return shlex.join(["python", "-m", "experiments", "render", scene_ref, "--renderer", "groundtruth",
                       "--integrator", s.integrator,
                       *(["--sampling", s.sampling] if s.integrator == "equiangular" and s.sampling != "product" else []),
                       "--scattering", s.scattering, "--spp", str(s.spp), "--passes", str(s.passes),
                       "--seed", str(s.seed), "--width", str(s.width), "--height", str(s.height)])


def reference(storm: Storm, settings: ReferenceSettings, *, scene_ref: str | None = None,
              allow_render: bool = True, progress: bool = True, executor=None) -> Reference:
    """:func:`groundtruth.reference.reference` with the stored references and, for a missing one, the command
    that makes it (``scene_ref``: the verb's SCENE argument). A merged reference of the same scene, settings
    and size (:func:`merged_root`) with at least ``settings.spp`` samples is taken first."""
    from groundtruth.refinement import RefinementError, merged_reference
    try:
        merged = merged_reference(storm, settings, merged_root())
    except RefinementError as e:  # damaged: not served; the keyed reference is looked up instead
        from scene.integrity import log
        log.warning("%s; not used", e)
        merged = None
    if merged is not None and merged.sidecar.get("spp", 0) >= settings.spp:
        return merged
    try:
        return _reference(storm, settings, stored=stored_root(), allow_render=allow_render, progress=progress,
                          executor=executor)
    except MissingReference as e:
        raise MissingReference(e.key, make_command(scene_ref or f"<{storm.scene.name}.toml>", settings)) from None
