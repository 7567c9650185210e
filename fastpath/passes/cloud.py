"""The cloud's own precomputations and its optical depth toward the eye (paper §4.2).

* the octree of parent metaballs (mean density of the eight children, twice the radius), cached per cloud
  spec: the flashes of an animation change, the cloud does not;
* the transmittance kernel of Eq. (10), τ = κ_c ∫ ρ_c dl: ``splat`` (the paper's cube of six faces) or
  ``raymarch`` (a compute shader over a GL density volume, cached per cloud and march settings);
* :func:`eye_tau`, the cloud's optical depth from the eye to points (the sources, the strokes' segments),
  which dims their glow, the strokes and the ground.
"""

from __future__ import annotations

import numpy as np

from scene import Storm

from fastpath.paper.cloud_textures import density_volume
from fastpath.paper.octree import Octree, build_octree
from fastpath.paper.transmittance import RaymarchKernel, SplatKernel
from scene.settings import TRANSMITTANCE_KERNELS as KERNELS
from .cache import PrecomputeCache


def octree(cache: PrecomputeCache, storm: Storm) -> tuple[Octree, float]:
    """The storm's octree (cached by the cloud's spec) and its build time in seconds."""
    return cache.get("octree", storm.scene.cloud, lambda: build_octree(storm.field))


def kernel(cache: PrecomputeCache, storm: Storm, name: str) -> tuple[object, float]:
    """The transmittance kernel ``name`` for this storm, and its precompute time (the density volume)."""
    if name not in KERNELS:
        raise ValueError(f"transmittance = {name!r}: must be one of {', '.join(KERNELS)}")
    c = storm.scene.fastpath.kernels
    if name == "splat":
        return SplatKernel(cache.ctx, cache.chord_texture(), c), 0.0

    def build() -> RaymarchKernel:
        rho, lo, hi = density_volume(storm.field, c.volume_oversample)
        return RaymarchKernel(cache.ctx, rho, lo, hi, float(storm.field.spacing.min()) * c.march_step)

    return cache.get("volume", (storm.scene.cloud, c.volume_oversample, c.march_step), build)


def eye_optical_depth(storm: Storm, eye: np.ndarray, points: np.ndarray, step: float) -> np.ndarray:
    """κ ∫ ρ_c dl from the eye (one point, or one per point) to each point (midpoint rule on the field,
    clipped to its bounds; ``step`` in km)."""
    if len(points) == 0 or storm.n_metaballs == 0:
        return np.zeros(len(points))
    lo, hi = storm.field.bounds()
    eye = np.broadcast_to(np.asarray(eye, dtype=np.float64), np.shape(points))
    seg = points - eye
    L = np.linalg.norm(seg, axis=1)
    d = seg / np.maximum(L, 1e-12)[:, None]
    inv = 1.0 / np.where(np.abs(d) > 1e-12, d, 1e-12)
    t0, t1 = (lo - eye) * inv, (hi - eye) * inv
    tn = np.maximum(np.minimum(t0, t1).max(axis=1), 0.0)
    tf = np.minimum(np.maximum(t0, t1).min(axis=1), L)
    out = np.zeros(len(points))
    for i in np.flatnonzero(tf > tn):
        n = max(int(np.ceil((tf[i] - tn[i]) / step)), 1)
        t = tn[i] + (np.arange(n) + 0.5) * (tf[i] - tn[i]) / n
        out[i] = storm.cloud.kappa * storm.field.density(eye[i] + t[:, None] * d[i]).sum() * (tf[i] - tn[i]) / n
    return out


def eye_tau(storm: Storm, kernel, eye: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The cloud's optical depth (Eq. 10) from the eye (or one start per point) to each point: the ray-march
    kernel when it is in use, else NumPy (:func:`eye_optical_depth`)."""
    if isinstance(kernel, RaymarchKernel):
        return kernel.optical_depth_pairs(np.ascontiguousarray(np.broadcast_to(eye, points.shape)), points,
                                          storm.cloud.kappa)
    return eye_optical_depth(storm, eye, points, storm.scene.fastpath.kernels.stroke_step)
