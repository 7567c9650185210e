"""The cloud's shadow on the sunlit air: a deep shadow map along the sun (beyond the paper; Fig. 6e,f's sunset).

The sky pass (:mod:`fastpath.beyond.sky`) lights the air at x with the sun's
irradiance E_s(x) = E_s,0 e^{−σ_t,air ℓ(x, ω_s)} (W km⁻²). The cloud stands in
that light: the air behind it, seen from the sun, gets

    E_s(x) e^{−τ_c(x)},     τ_c(x) = ∫₀^∞ σ_t,c(x + s ω_s) ds                  # Eq. (10), parallel light

(σ_t,c = κ_c ρ_c, km⁻¹). The reference has this shadow.
τ_c(x) is tabulated once per storm in the sun's frame, a deep shadow map
(Lokovic & Veach, "Deep Shadow Maps", SIGGRAPH 2000, storing optical depth
rather than their transmittance functions): a regular grid of
``h``-spaced nodes (u, v) across the light and depth nodes s along its travel
direction −ω_s, covering the cloud's bounds (:meth:`scene.field.LatticeField.bounds`),
holding the optical depth from the sun's side of the bounds to each node by
the midpoint rule on the metaball field:

    τ[k, j, i] = Σ_{m<k} κ_c ρ_c(o + u_i u + v_j v + (m + ½) h w) h,     w = −ω_s.

Between nodes τ_c is trilinear (the GL pass samples it as a 3D texture with
linear filtering; :meth:`SunShadowMap.lookup` is the same in NumPy, its
oracle); outside the map across the light it is 0, beyond its far end the
last node's. The grid is built from the field's density, so its error is
the midpoint rule's and the interpolation's, measured against the closed-form
line integrals of :func:`scene.field.line_integral` in the tests.

Not shadowed: the sunlight's higher orders in the air (:mod:`fastpath.beyond.sky_transport`)
and the sky's light (the cloud hides part of the sky from the air under it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scene import Storm

MAX_NODES = 1 << 23
"""The most nodes a map may hold (32 MiB of float32)."""


@dataclass(frozen=True)
class SunShadowMap:
    """τ_c on a grid in the sun's frame (the module docstring)."""

    origin: np.ndarray
    """(3,) km: the node (0, 0, 0), on the sun's side of the cloud's bounds."""
    axes: np.ndarray
    """(3, 3): rows u, v, w; w = −ω_s, the sunlight's direction of travel; orthonormal."""
    h: float
    """Node spacing along every axis, km."""
    tau: np.ndarray
    """(n_w, n_v, n_u) float32: τ_c from the sun's side of the bounds to each node (dimensionless)."""

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.tau.shape

    def coordinates(self, x: np.ndarray) -> np.ndarray:
        """(..., 3) continuous node coordinates (i, j, k) of points x (..., 3) km (node n at n)."""
        return (np.asarray(x, dtype=np.float64) - self.origin) @ self.axes.T / self.h

    def lookup(self, x: np.ndarray) -> np.ndarray:
        """τ_c at points x (..., 3) km, trilinear between nodes as the GL pass samples it (0 outside the map across
        the light, the clamped depth node along it), float64 (...)."""
        g = self.coordinates(x)
        n_w, n_v, n_u = self.shape
        inside = (g[..., 0] >= -0.5) & (g[..., 0] <= n_u - 0.5) & (g[..., 1] >= -0.5) & (g[..., 1] <= n_v - 0.5)
        lim = np.array([n_u - 1, n_v - 1, n_w - 1], dtype=np.float64)
        g = np.clip(g, 0.0, lim)
        b = np.minimum(np.floor(g).astype(np.int64), np.maximum(lim.astype(np.int64) - 1, 0))
        f = g - b
        out = np.zeros(g.shape[:-1])
        for di in (0, 1):
            for dj in (0, 1):
                for dk in (0, 1):
                    wgt = ((f[..., 0] if di else 1 - f[..., 0]) * (f[..., 1] if dj else 1 - f[..., 1])
                           * (f[..., 2] if dk else 1 - f[..., 2]))
                    i = np.minimum(b[..., 0] + di, n_u - 1)
                    j = np.minimum(b[..., 1] + dj, n_v - 1)
                    k = np.minimum(b[..., 2] + dk, n_w - 1)
                    out = out + wgt * self.tau[k, j, i]
        return np.where(inside, out, 0.0)

    def transmittance(self, x: np.ndarray) -> np.ndarray:
        """e^{−τ_c(x)} at points x (..., 3) km."""
        return np.exp(-self.lookup(x))


def sun_frame(sun_dir: np.ndarray) -> np.ndarray:
    """(3, 3) rows u, v, w with w = −ω_s (``sun_dir`` ω_s, unit, toward the sun)."""
    w = -np.asarray(sun_dir, dtype=np.float64)
    w = w / np.linalg.norm(w)
    ref = np.array([0.0, 0.0, 1.0]) if abs(w[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(ref, w)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(w, u), w])


def sun_shadow_map(storm: Storm, h: float | None = None) -> SunShadowMap:
    """The storm's :class:`SunShadowMap` (``h`` km; default: the metaball lattice's finest spacing or half a
    metaball's radius, whichever is smaller: fig6e 0.075 km).

    Raises ValueError without a sun, for h ≤ 0, or when the map would exceed :data:`MAX_NODES`."""
    sc = storm.scene
    if not sc.sun.enabled:
        raise ValueError("sun_shadow_map needs sun.enabled = true")
    field = storm.field
    if h is None:
        h = min(float(np.min(field.spacing)), 0.5 * float(field.radius))
    if not h > 0.0:
        raise ValueError(f"h = {h!r}: must be > 0 km")
    axes = sun_frame(np.asarray(sc.sun.direction()))
    lo, hi = field.bounds()
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    proj = corners @ axes.T
    pmin, pmax = proj.min(axis=0), proj.max(axis=0)
    n = np.ceil((pmax - pmin) / h).astype(int) + 1      # nodes per axis (u, v, w), covering the bounds
    if int(np.prod(n)) > MAX_NODES:
        raise ValueError(f"h = {h!r} km: the sun's shadow map would hold {int(np.prod(n))} nodes, more than "
                         f"{MAX_NODES}; use a larger h")
    origin = pmin @ axes                                   # the node (0, 0, 0) in world space
    iu, iv = np.meshgrid(np.arange(n[0]), np.arange(n[1]), indexing="xy")   # (n_v, n_u)
    across = origin + (iu[..., None] * axes[0] + iv[..., None] * axes[1]) * h
    tau = np.zeros((n[2], n[1], n[0]), dtype=np.float64)
    kappa = storm.cloud.kappa
    for m in range(n[2] - 1):                              # the midpoint of each depth step, one slab at a time
        rho = field.density(across + (m + 0.5) * h * axes[2])
        tau[m + 1] = tau[m] + kappa * rho * h
    return SunShadowMap(origin=origin, axes=axes, h=float(h), tau=tau.astype(np.float32))
