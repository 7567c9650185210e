"""The sky's single scattering in the bounded air: a table of its in-scattering (beyond the paper; Fig. 6e,f).

Beyond the air box the sky has the uniform radiance L_sky (W km⁻² sr⁻¹,
``atmosphere.sky_radiance``). Air at x scatters it toward the eye, along
−e (e the pixel's ray direction), with

    L_sky K(x, e),    K(x, e) = ∫_{4π} σ_s p_air(ω · e) e^{−σ_t ℓ(x, ω)} dω     (km⁻¹)

(ℓ(x, ω) the air's length from x along ω to the box, 0 toward a ground:
its light is not modelled). The box's sides lie hundreds of km out, so K
depends on the altitude z and on μ = e_z alone: :func:`sky_table` tabulates
it once per storm at the box's horizontal centre on ``n_z`` × ``n_mu`` nodes
by a product rule over ω (Gauss–Legendre in ω_z on each hemisphere, the
midpoint rule in azimuth), and the sky pass reads it bilinearly
(:meth:`SkyTable.lookup`; the GL pass samples the same nodes as a texture).

Its mean over e is σ_s/(4π) ∫ e^{−σ_t ℓ} dω, for a slab ½ σ_s [E₂(σ_t(top − z)) + E₂(σ_t(z − bottom))]
(E₂ the exponential integral): the tests' closed form.

It replaced an average over the six axis directions, as if the phase were
isotropic and the sky's light arrived along the axes only, which was too dark
against the single-scattering reference on fig6e's air alone
(``tests/experiments/test_sky_vs_reference.py``; docs/method.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scene import Storm
from scene.atmosphere import air_box, exit_distance, ground_distance


@dataclass(frozen=True)
class SkyTable:
    """K(z, μ) on a regular grid (the module docstring)."""

    z: np.ndarray
    """(n_z,) node altitudes, km: the air box's bottom (or the ground) to its top."""
    mu: np.ndarray
    """(n_mu,) node values of μ = e_z, −1 to 1."""
    K: np.ndarray
    """(n_z, n_mu, 3) K(z, μ), km⁻¹ (multiply by L_sky for W km⁻³ sr⁻¹)."""

    def lookup(self, z: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """K at altitudes z and cosines μ (..., each), bilinear between nodes, clamped at the ends: (..., 3)."""
        fz = np.clip((np.asarray(z, dtype=np.float64) - self.z[0]) / (self.z[-1] - self.z[0]), 0.0, 1.0) * (len(self.z) - 1)
        fm = np.clip((np.asarray(mu, dtype=np.float64) + 1.0) / 2.0, 0.0, 1.0) * (len(self.mu) - 1)
        iz = np.minimum(fz.astype(np.int64), len(self.z) - 2)
        im = np.minimum(fm.astype(np.int64), len(self.mu) - 2)
        az, am = (fz - iz)[..., None], (fm - im)[..., None]
        K = self.K
        return ((1 - az) * ((1 - am) * K[iz, im] + am * K[iz, im + 1])
                + az * ((1 - am) * K[iz + 1, im] + am * K[iz + 1, im + 1]))


def _directions(n_polar: int, n_azimuth: int) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) unit directions and (n,) solid-angle weights (sum 4π): Gauss–Legendre in ω_z per hemisphere."""
    x, w = np.polynomial.legendre.leggauss(n_polar)
    cz = np.concatenate([-(x + 1) / 2, (x + 1) / 2])     # (−1, 0) and (0, 1)
    wz = np.concatenate([w / 2, w / 2])
    phi = (np.arange(n_azimuth) + 0.5) * 2 * np.pi / n_azimuth
    cz_, phi_ = np.meshgrid(cz, phi, indexing="ij")
    s = np.sqrt(np.maximum(1 - cz_ ** 2, 0.0))
    d = np.stack([s * np.cos(phi_), s * np.sin(phi_), cz_], axis=-1).reshape(-1, 3)
    wt = (wz[:, None] * np.full(n_azimuth, 2 * np.pi / n_azimuth)[None, :]).reshape(-1)
    return d, wt


def sky_table(storm: Storm, n_z: int = 64, n_mu: int = 65, n_polar: int = 32, n_azimuth: int = 96) -> SkyTable:
    """The storm's :class:`SkyTable` (a bounded atmosphere needed; ValueError otherwise or for n_z, n_mu < 2)."""
    sc = storm.scene
    if not sc.atmosphere.bounded:
        raise ValueError("sky_table needs atmosphere.bounded = true")
    if n_z < 2 or n_mu < 2:
        raise ValueError(f"n_z = {n_z!r}, n_mu = {n_mu!r}: each must be >= 2")
    air = storm.air
    lo, hi = air_box(sc)
    bottom = max(float(lo[2]), float(sc.ground.height)) if sc.ground.enabled else float(lo[2])
    z = np.linspace(bottom, float(hi[2]), n_z)
    # the nodes at the ends sit a hair inside the box, where exit_distance is defined
    zq = np.clip(z, bottom + 1e-6, float(hi[2]) - 1e-6)
    mu = np.linspace(-1.0, 1.0, n_mu)
    om, wt = _directions(n_polar, n_azimuth)
    centre = 0.5 * (lo + hi)
    s_mu = np.sqrt(np.maximum(1 - mu ** 2, 0.0))
    e = np.stack([s_mu, np.zeros_like(mu), mu], axis=1)   # azimuth 0: K does not depend on it
    c = om @ e.T                                              # (n_dir, n_mu) scattering cosines
    sp = air.scattering_phase(c.reshape(-1)).reshape(c.shape + (3,))   # σ_s p(c), km⁻¹ sr⁻¹
    K = np.zeros((n_z, n_mu, 3))
    for i, zi in enumerate(zq):
        x = np.broadcast_to(np.array([centre[0], centre[1], zi]), om.shape)
        ell = exit_distance(lo, hi, x, om)
        T = np.exp(-air.sigma_t[None, :] * ell[:, None])                 # (n_dir, 3)
        if sc.ground.enabled:
            T[ground_distance(sc.ground, x, om) < ell] = 0.0
        K[i] = np.einsum("d,dmc,dc->mc", wt, sp, T)
    return SkyTable(z=z, mu=mu, K=K)
