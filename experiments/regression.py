"""Error-regression cases: the fast path against references stored in the repository.

Each case is a scene (a preset plus overrides), a resolution and the
reference's settings; its reference (mean and variance EXR with the sidecar,
no passes) lives in ``tests/references/<key>/``, where ``<key>`` is the
reference cache key (physical scene hash, scattering, integrator, spp,
resolution, seed), so a change to the physical model makes a new key and the
test says which command stores it. ``python -m experiments store-references``
renders (or takes from the cache) and stores every case.

The metrics the tests bound (thresholds set from measurement,
``tests/experiments/test_error_regression.py``): the relative MSE with the
reference's noise subtracted, over the whole image, away from the channel's
image, and in the cloud's pixels away from the channel (see
:mod:`experiments.cloud_study`).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import scene

from .presets import load_scene



@dataclass(frozen=True)
class Case:
    """One stored comparison."""

    name: str
    """Case id (test parameter)."""
    preset: str
    """Preset scene name."""
    overrides: dict = field(default_factory=dict)
    """Dotted-path overrides of the preset (fast-path settings here do not change the reference key)."""
    width: int = 64
    """Image width; the height keeps the camera's aspect."""
    spp: int = 4096
    """Reference samples per pixel (equiangular integrator)."""
    passes: int = 16
    """Reference passes."""
    scattering: str = "single"
    """The reference's scattering: 'single' (what the paper computes) or 'multiple' (all orders)."""
    sampling: str = "product"
    """The equiangular integrator's estimator (:class:`groundtruth.reference.ReferenceSettings`)."""
    model: str | None = None
    """The fast path's multiple-scattering model (:func:`scene.multiple_scattering_model`) measured
    against the reference; None: the paper's single scattering."""
    keep_passes: bool = False
    """Store the reference's passes too, so its noise floor (split halves) can be measured from the store."""

    def scene(self) -> scene.Scene:
        s = load_scene(self.preset)
        return scene.with_overrides(s, self.overrides) if self.overrides else s

    def height(self) -> int:
        cam = self.scene().camera
        return max(1, round(self.width * cam.height / cam.width))

    def settings(self):
        from groundtruth.reference import ReferenceSettings
        return ReferenceSettings(scattering=self.scattering, spp=self.spp, passes=self.passes, width=self.width,
                                 height=self.height(), integrator="equiangular", sampling=self.sampling)

    def key(self) -> str:
        return self.settings().key(scene.build_storm(self.scene()).physical_hash)


T15 = {"fastpath.truncation": 15.0}
"""The glow table's truncation that covers the scenes (the fast path only: the reference key ignores it)."""

FIG5_STORED = {"air.haze_beta_550": 0.3, "strokes.0.start": [0.6, -0.4, 3.2]}
"""fig5 as its cases were stored: thick haze and the stroke in the tower's middle. Issue #30 cleared the
preset's haze and moved its stroke to the tower's face so the lit cloud shows; ``fig5-T15`` keeps the scene
its stored reference was rendered from."""

CASES = (
    Case("tiny", "tiny"),
    Case("tiny-T15", "tiny", {"fastpath.truncation": 15.0}),
    Case("fig5-T15", "fig5", {**FIG5_STORED, "fastpath.truncation": 15.0}, width=90, spp=1024, passes=16),
    Case("tiny-cloud-only", "tiny", {"air.density": 0.0}),
    # the references of ``ms-summary``'s three studies (experiments.ms_summary.STUDIES), multiple scattering
    # by the default estimator (vpl) with the passes kept, and the single-scattering references beside them
    Case("tiny-ms", "tiny", T15, width=32, spp=32768, passes=32, scattering="multiple", sampling="vpl",
         model="diffusion", keep_passes=True),
    Case("fig5-ms", "fig5", T15, width=45, spp=4096, passes=32, scattering="multiple", sampling="vpl",
         model="diffusion", keep_passes=True),
    Case("fig6e-ms", "fig6e", T15, width=45, spp=2048, passes=16, scattering="multiple", sampling="vpl",
         model="diffusion", keep_passes=True),
    Case("tiny-ms-single", "tiny", T15, width=32, spp=4096),
    Case("fig5-ms-single", "fig5", T15, width=45, spp=1024),
    Case("fig6e-ms-single", "fig6e", T15, width=45, spp=1024),
)
"""The stored cases: the paper's settings on tiny; the untruncated glow (T = 15 km), where the fast path
is close to the reference away from the channel and a regression shows at once; the cloud
alone (no air: no glow), where the cloud's own single scattering is the whole image; and the references
of ``ms-summary``'s studies, where the multiple-scattering cases measure the default model
(``diffusion``) against all orders, so a fresh clone regenerates those studies without their path
tracing (``ms-study`` finds them here) and a change to the model that moves it away from the
multiple-scattering reference fails the test."""


def store(case: Case, render: bool = True) -> Path:
    """Copy the case's reference (from the cache, rendered if missing and ``render``) into the stored
    references (:func:`experiments.references.stored_root`)."""
    from .references import reference, stored_root

    ref = reference(scene.build_storm(case.scene()), case.settings(), scene_ref=case.preset, allow_render=render)
    dst = stored_root() / ref.sidecar["key"]
    if ref.path.resolve() == dst.resolve():
        return dst  # already stored
    names = []
    if case.keep_passes:
        (dst / "passes").mkdir(parents=True, exist_ok=True)
        names = sorted(f"passes/{p.name}" for p in (ref.path / "passes").iterdir() if p.suffix in (".exr", ".json"))
    names += ["mean.exr", "sidecar.json"]
    dst.mkdir(parents=True, exist_ok=True)
    for name in names:  # the sidecar last: a reference is found by its mean and sidecar, so it is whole or absent
        shutil.copyfile(ref.path / name, dst / (name + ".tmp"))
        (dst / (name + ".tmp")).replace(dst / name)
    return dst


def measure(case: Case, renderer, reference) -> dict:
    """The fast path's error against the stored reference, with the masks of the cloud study; for a case with a
    ``model``, that model's frame and also its mean relative error (raw and 4×4-pooled, as ``ms-study``)."""
    from .metrics import away_from_channel, mean_rel_error, pool, region

    s = case.scene()
    storm = scene.build_storm(s)
    w, h = case.width, case.height()
    if case.model:
        storm = scene.with_fastpath(storm, multiple_scattering=scene.multiple_scattering_model(case.model))
    frame = renderer.render(storm, w, h)
    v, m, var = frame.layers["view"].astype(np.float64), reference.mean.astype(np.float64), reference.variance
    away = away_from_channel(s, storm, w, h)
    cloud = (frame.layers["transmittance"][..., 0] < 0.5) & away
    every = np.ones(v.shape[:2], dtype=bool)
    return {"rel_mse": region(m, var, v, every)["rel_mse_debiased"], "away": region(m, var, v, away)["rel_mse_debiased"],
            "cloud": region(m, var, v, cloud)["rel_mse_debiased"], "ratio": float(v.sum() / m.sum()),
            "cloud_pixels": int(cloud.sum()),
            **({"mean_rel_error": mean_rel_error(m, v), "mean_rel_error_pooled4": mean_rel_error(pool(m), pool(v))}
               if case.model else {})}
