"""The references against an exact solution: the scattered fluence around a point source in uniform grey
air (:mod:`groundtruth.infinite_medium`, Case & Zweifel's transform solution).

A probe at distance r from a source of unit power renders its whole sphere of directions as six 90° cube
faces; the sum of each pixel's radiance times its exact solid angle is the collided fluence ∫ L dω
(W km⁻²; the point source itself is not seen by camera rays). Each pass gives one such sum, so the spread
of the passes is the estimate's error and the largest pass against the median shows how heavy its tail
is (a per-pixel variance understates the error of a heavy-tailed estimator).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

import scene

_DEFAULT = scene.ReferenceSettings()

FACES = (((1, 0, 0), (0, 0, 1)), ((-1, 0, 0), (0, 0, 1)), ((0, 1, 0), (0, 0, 1)), ((0, -1, 0), (0, 0, 1)),
         ((0, 0, 1), (0, 1, 0)), ((0, 0, -1), (0, 1, 0)))
"""(forward, up) of the six cube faces."""


@dataclass(frozen=True)
class Estimator:
    """A reference estimator as the probe runs it: ``integrator`` 'equiangular' (``sampling`` product,
    directed, vpl: its photons from ``photons_per_sample`` and ``vpl_photons``) or 'volpath'; ``rr_depth`` and ``rr_max`` (Russian roulette's start and survival cap, the
    equiangular integrators' only; :data:`groundtruth.estimators.shared.RR_MAX_SURVIVAL`) None keep the
    integrator's own; ``max_depth`` −1 is every order."""

    integrator: str = "equiangular"
    sampling: str = "product"
    rr_depth: int | None = None
    rr_max: float | None = None
    max_depth: int = -1
    photons_per_sample: float = _DEFAULT.photons_per_sample
    vpl_photons: int = _DEFAULT.vpl_photons

    def __post_init__(self):
        if self.integrator not in ("equiangular", "volpath"):
            raise ValueError(f"integrator = {self.integrator!r}: must be 'equiangular' or 'volpath'")
        if self.integrator == "volpath" and self.rr_max is not None:
            raise ValueError("rr_max: stock volpath's survival cap is Mitsuba's 0.95 and cannot be set")

    @property
    def name(self) -> str:
        base = "volpath" if self.integrator == "volpath" else f"equiangular.{self.sampling}"
        extra = [f"{k} {v}" for k, v in (("rr_depth", self.rr_depth), ("rr_max", self.rr_max)) if v is not None]
        if self.max_depth >= 0:
            extra.append(f"max_depth {self.max_depth}")
        return ", ".join([base, *extra])

    def options(self) -> dict:
        """The equiangular integrator's properties this estimator sets."""
        return {k: v for k, v in (("rr_depth", self.rr_depth), ("rr_max", self.rr_max)) if v is not None}


def grey_air(base: scene.Scene, albedo: float, sigma_t: float = 1.0) -> scene.Scene:
    """``base`` without its cloud, in unbounded grey air: σ_t = ``sigma_t`` km⁻¹ in every channel, the given
    single-scattering albedo and an isotropic phase (the haze alone, g = 0, no Ångström slope)."""
    return scene.with_overrides(base, {"cloud.generator": "none", "air.rayleigh": False, "air.density": 1.0,
                                       "air.haze_beta_550": float(sigma_t), "air.haze_angstrom": 0.0,
                                       "air.haze_albedo": float(albedo), "air.haze_g": 0.0,
                                       "atmosphere.bounded": False, "ground.enabled": False,
                                       "sun.enabled": False})


def face_solid_angles(n: int) -> np.ndarray:
    """The exact solid angle (sr) of each pixel of an n × n face of a 90° pinhole (image plane [−1, 1]² at
    focal distance 1): differences of F(x, y) = atan(x y / √(1 + x² + y²)); the six faces sum to 4π."""
    e = np.linspace(-1.0, 1.0, n + 1)
    x, y = np.meshgrid(e, e)
    f = np.arctan2(x * y, np.sqrt(1.0 + x * x + y * y))
    return f[1:, 1:] - f[:-1, 1:] - f[1:, :-1] + f[:-1, :-1]


def _face_scenes(storm, eye, est: Estimator, face: int, spp: int):
    """(Mitsuba scene, what must outlive it, camera) of the six faces seen from ``eye``."""
    from groundtruth.mitsuba_scene import Lights, scene_dict
    import mitsuba as mi

    pos = np.zeros((1, 3))
    intensity = np.full((1, 3), 1.0 / (4.0 * math.pi))  # a source of unit power
    out = []
    for fwd, up in FACES:
        cam = scene.CameraSpec(position=tuple(map(float, eye)), look_at=tuple(map(float, eye + np.array(fwd))),
                               up=up, fov_deg=90.0, width=face, height=face)
        if est.integrator == "volpath":
            d = scene_dict(cam, storm.air, Lights(pos, intensity), scattering="multiple", width=face, height=face,
                           spp=spp, max_depth=est.max_depth)
            if est.rr_depth is not None:
                d["integrator"]["nested"]["rr_depth"] = int(est.rr_depth)
            out.append((mi.load_dict(d), None, cam))
        else:
            from groundtruth.equiangular import equiangular_scene, scene_options
            opts = {**scene_options(storm, None, est.sampling, eye=cam.position, lights_pos=pos), **est.options()}
            out.append((*equiangular_scene(storm, None, scattering="multiple", width=face, height=face, spp=spp,
                                           lights_pos=pos, lights_power=intensity, camera=cam,
                                           sampling=est.sampling, options=opts, max_depth=est.max_depth),
                        cam))
    return out


def probe_passes(storm, distance: float, est: Estimator, *, face: int, spp: int, passes: int, seed: int = 0,
                 progress=None) -> tuple[np.ndarray, float]:
    """(the per-pass collided fluence ∫ L dω at ``distance`` km from a unit-power source at the origin,
    W km⁻², channel mean; seconds rendering). Each pass renders the six faces at ``spp``."""
    from groundtruth.mitsuba_scene import render_moments
    omega = face_solid_angles(face)
    faces = _face_scenes(storm, np.array([0.0, -float(distance), 0.0]), est, face, spp)
    sums = np.zeros(passes)
    t0 = time.perf_counter()
    for p in range(passes):
        for k, (s, keep, cam) in enumerate(faces):
            face_seed = seed * 1_000_003 + 16 * p + k
            m1, m2 = render_moments(s, spp, face_seed)
            if keep is not None:  # the photons' part of the estimators that trace them (vpl)
                m1, _ = keep[0].add_photons(cam, face, face, spp, face_seed, m1, m2,
                                            photons_per_sample=est.photons_per_sample, vpl_photons=est.vpl_photons)
            sums[p] += float((m1.mean(axis=-1) * omega).sum())
        if progress:
            progress(p + 1, passes)
    return sums, time.perf_counter() - t0


def summarise(sums: np.ndarray, exact: float) -> dict:
    """The passes against the exact value: mean / exact, its standard error, z, the median pass and the
    largest pass against the median (the tail)."""
    n = len(sums)
    mean = float(sums.mean())
    se = float(sums.std(ddof=1) / math.sqrt(n)) if n > 1 else float("nan")
    med = float(np.median(sums))
    return {"passes": n, "ratio": mean / exact, "ratio_se": se / exact, "z": (mean - exact) / se if se > 0 else None,
            "median_ratio": med / exact, "max_over_median": float(sums.max() / med) if med > 0 else None}


def measure(base: scene.Scene, albedo: float, distance: float, est: Estimator, *, face: int, spp: int, passes: int,
            seed: int = 0, progress=None) -> dict:
    """One row: the estimator's collided fluence at ``distance`` mean free paths in grey air of ``albedo``
    against :func:`groundtruth.infinite_medium.collided_fluence`."""
    from groundtruth.infinite_medium import collided_fluence
    storm = scene.build_storm(grey_air(base, albedo))
    sums, seconds = probe_passes(storm, distance, est, face=face, spp=spp, passes=passes, seed=seed,
                                 progress=progress)
    exact = collided_fluence(distance, albedo)
    return {"albedo": albedo, "distance_mfp": distance, "estimator": asdict(est), "name": est.name,
            "face": face, "spp_per_pass": spp, "seconds": seconds, "exact": exact, **summarise(sums, exact),
            "pass_sums": sums.tolist()}
