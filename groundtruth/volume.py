"""The scene's continuous cloud field sampled onto the grids Mitsuba's heterogeneous medium needs.

Mitsuba reads a ``gridvolume`` with trilinear interpolation between values at
cell centres over its unit cube. We sample the exact metaball field
ρ_c(x) (:mod:`scene.field`) at the cell centres of a grid covering the field's
support (the voxel box grown by R), ``factor`` times finer than the voxel grid
along each axis. The interpolated field is the one deviation of the
reference from the scene model; :func:`transmittance_error` measures it along
random rays (the convergence check that picks the default ``factor``).

Inside the box the medium holds cloud and air together:
σ_t = σ_t,air + κ_c ρ_c, σ_s = σ_s,air + ω_c κ_c ρ_c, albedo = σ_s / σ_t, and
the cloud's share of scattering w_c = ω_c κ_c ρ_c / σ_s feeds
:class:`groundtruth.phase.MixturePhase`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from scene import Storm

GRID_TOLERANCE = 0.01
"""Default bound on the mean relative transmittance error of the grid (see :func:`converged_cloud`)."""
MAX_CELLS = 64_000_000
"""Largest grid :func:`converged_cloud` builds (about 2.3 GB of float32 medium data)."""


@dataclass(frozen=True)
class CloudVolume:
    """ρ_c sampled at cell centres; grids are (nx, ny, nz) (x fastest is Mitsuba's (z, y, x) after transpose)."""

    rho: np.ndarray
    """(nx, ny, nz) float32 density at the cell centres."""
    lo: np.ndarray
    """Lower corner of the grid's box, km."""
    hi: np.ndarray
    """Upper corner, km."""

    @property
    def cell(self) -> np.ndarray:
        return (self.hi - self.lo) / np.array(self.rho.shape)

    def interpolate(self, points: np.ndarray) -> np.ndarray:
        """The trilinear interpolation Mitsuba performs (clamped at the border), at (..., 3) points."""
        g = (np.asarray(points) - self.lo) / self.cell - 0.5
        flat = g.reshape(-1, 3).T
        out = ndimage.map_coordinates(self.rho, flat, order=1, mode="nearest")
        inside = np.all((np.asarray(points).reshape(-1, 3) >= self.lo) & (np.asarray(points).reshape(-1, 3) <= self.hi),
                        axis=1)
        return np.where(inside, out, 0.0).reshape(np.shape(points)[:-1])


def sample_cloud(storm: Storm, factor: int) -> CloudVolume:
    """Sample the storm's metaball field on a grid ``factor`` times finer than its voxels."""
    lo, hi = storm.field.bounds()
    res = np.maximum(np.ceil((hi - lo) / (storm.field.spacing / factor)).astype(int), 2)
    cell = (hi - lo) / res
    axes = [lo[a] + (np.arange(res[a]) + 0.5) * cell[a] for a in range(3)]
    rho = np.empty(tuple(res), dtype=np.float32)
    yz = np.stack(np.meshgrid(axes[1], axes[2], indexing="ij"), axis=-1)  # (ny, nz, 2)
    for i, x in enumerate(axes[0]):  # slab by slab keeps memory flat
        pts = np.concatenate([np.full(yz.shape[:2] + (1,), x), yz], axis=-1)
        rho[i] = storm.field.density(pts)
    return CloudVolume(rho=rho, lo=lo, hi=hi)


def medium_grids(storm: Storm, vol: CloudVolume) -> dict[str, np.ndarray]:
    """σ_t (km⁻¹), albedo and w_c as (nz, ny, nx, 3) float32 arrays, the layout of ``mi.VolumeGrid``."""
    rho = vol.rho.astype(np.float64)[..., None]
    air = storm.air
    sig_t_c = storm.cloud.kappa * rho * np.ones(3)
    sig_s_c = storm.cloud.albedo * storm.cloud.kappa * rho
    sig_t = air.sigma_t + sig_t_c
    sig_s = air.sigma_s + sig_s_c
    albedo = np.divide(sig_s, sig_t, out=np.zeros_like(sig_t), where=sig_t > 0)
    w_c = np.divide(sig_s_c, sig_s, out=np.zeros_like(sig_s), where=sig_s > 0)

    def mi_layout(a):
        return np.ascontiguousarray(np.transpose(a, (2, 1, 0, 3)), dtype=np.float32)

    return {"sigma_t": mi_layout(sig_t), "albedo": mi_layout(albedo), "cloud_weight": mi_layout(w_c)}


def transmittance_error(storm: Storm, vol: CloudVolume, n_rays: int = 400, n_steps: int = 512,
                        seed: int = 0) -> dict[str, float]:
    """Optical depth along random chords of the cloud box: exact field vs the interpolated grid.

    Returns the mean and 95th percentile of |T_grid − T_exact| / max(T_exact, 1e-3) over rays
    whose exact optical depth exceeds 0.05 and the mean relative optical-depth error.
    """
    rng = np.random.default_rng(seed)
    lo, hi = vol.lo, vol.hi
    a = rng.uniform(lo, hi, size=(n_rays, 3))
    b = rng.uniform(lo, hi, size=(n_rays, 3))
    u = (np.arange(n_steps) + 0.5) / n_steps
    pts = a[:, None, :] + u[None, :, None] * (b - a)[:, None, :]
    length = np.linalg.norm(b - a, axis=1)
    kappa = storm.cloud.kappa
    tau_exact = kappa * storm.field.density(pts).mean(axis=1) * length
    tau_grid = kappa * vol.interpolate(pts).mean(axis=1) * length
    keep = tau_exact > 0.05
    t_e, t_g = np.exp(-tau_exact[keep]), np.exp(-tau_grid[keep])
    rel_t = np.abs(t_g - t_e) / np.maximum(t_e, 1e-3)
    return {"rays": int(keep.sum()), "mean_rel_T_error": float(rel_t.mean()),
            "p95_rel_T_error": float(np.percentile(rel_t, 95)),
            "mean_rel_tau_error": float(np.mean(np.abs(tau_grid[keep] - tau_exact[keep]) / tau_exact[keep]))}


def converged_cloud(storm: Storm, tolerance: float = GRID_TOLERANCE, max_factor: int = 8,
                    seed: int = 0) -> tuple[CloudVolume, int, dict[str, float]]:
    """The coarsest grid whose mean relative transmittance error is ≤ ``tolerance`` (the convergence check).

    Refines ``factor`` = 1, 2, … until :func:`transmittance_error` meets the
    tolerance, ``max_factor`` is reached or the grid would exceed
    :data:`MAX_CELLS`; returns (volume, factor, its measured error). The
    interpolation error is O(cell²); the factor each reference took is in its sidecar.
    """
    lo, hi = storm.field.bounds()
    best = None
    for factor in range(1, max_factor + 1):
        cells = np.prod(np.ceil((hi - lo) / (storm.field.spacing / factor)))
        if cells > MAX_CELLS and best is not None:
            break
        vol = sample_cloud(storm, factor)
        err = transmittance_error(storm, vol, seed=seed)
        best = (vol, factor, err)
        if err["rays"] == 0 or err["mean_rel_T_error"] <= tolerance:
            break
    return best
