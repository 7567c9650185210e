"""A density-independent glow table in the spirit of Sun, Ramamoorthi, Narasimhan & Nayar (SIGGRAPH 2005).

Beyond the paper. With ξ = π/4 + θ/2 in the angle form of Eq. 5
(:mod:`fastpath.glow_table`), sec θ + tan θ = tan ξ and −sin θ = cos 2ξ, so for
the whole ray (no truncation) and A = σ_t v,

    v · I_l = 2 e^{σ_t u_eye} ∫_{ξ_a}^{π/2} σ_s p(cos 2ξ) e^{−A tan ξ} dξ,    ξ_a = π/4 + atan2(u_eye, v)/2.

Sun et al. tabulate F(A, ξ) = ∫_0^ξ e^{−A tan ξ'} dξ' once for every medium and
light and take differences of F. That difference cancels catastrophically
in float32 for sources behind the eye (both terms ≈ 1/A, their difference
≈ e^{−2σ_t d}); so we tabulate the scaled tail instead,

    Ĝ_k(A, ξ) = e^{A tan ξ} ∫_ξ^{π/2} e^{−A tan ξ'} cos^k(2ξ') dξ'     (bounded, smooth),

and use e^{σ_t u_eye − A tan ξ_a} = e^{−σ_t d} (d the eye–source distance,
exactly), giving

    v · I_l = 2 e^{−σ_t d} Σ_k c_k(λ) Ĝ_k(σ_t v, ξ_a),

with σ_s p(cos θ) ≈ Σ_k c_k(λ) cos^k θ a least-squares polynomial of degree K
in the scattering cosine. Exact for isotropic (K ≥ 0) and Rayleigh (K ≥ 2)
phases; Henyey–Greenstein is approximated and its error measured by
``glow-study``. The table's axes: a = A / (1 + A) ∈ [0, 1) and ξ ∈ [0, π/2],
values stored as (1 + A) Ĝ_k (bounded by about cos²ξ at large A). No T: the
whole ray contributes, as in the Mitsuba reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scene.optics import AirOptics


@dataclass(frozen=True)
class SunTable:
    G: np.ndarray
    """(K + 1, n_xi, n_a) float64: (1 + A) Ĝ_k(A, ξ) on the nodes."""
    coeffs: np.ndarray
    """(3, K + 1) c_k(λ), km⁻¹ sr⁻¹: σ_s p(cos θ) ≈ Σ_k c_k cos^k θ."""
    sigma_t: np.ndarray
    """(3,) km⁻¹."""

    @property
    def K(self) -> int:
        return self.G.shape[0] - 1


def fit_phase(air: AirOptics, K: int) -> np.ndarray:
    """c_k(λ) of the degree-K least-squares fit of σ_s p(cos θ) over cos θ ∈ [−1, 1] (uniform in solid angle)."""
    mu = np.linspace(-1.0, 1.0, 4001)
    target = air.scattering_phase(mu)  # (n, 3)
    # Fit in the Legendre basis (well conditioned), then convert to powers of cos θ.
    out = np.zeros((3, K + 1))
    for c in range(3):
        leg = np.polynomial.legendre.legfit(mu, target[:, c], K)
        out[c] = np.polynomial.legendre.leg2poly(leg)
    return out


def build_sun_table(air: AirOptics, K: int = 12, n_a: int = 128, n_xi: int = 128, n_quad: int = 64) -> SunTable:
    """Tabulate (1 + A) Ĝ_k on a_j = j / n_a (A = a / (1 − a)), ξ ∈ [0, π/2], by Gauss–Legendre quadrature."""
    a = np.linspace(0.0, 1.0, n_a, endpoint=False)  # a = 1 (A = ∞) excluded; clamped in lookups
    A = a / (1.0 - a)
    xi = np.linspace(0.0, 0.5 * np.pi, n_xi)
    x, w = np.polynomial.legendre.leggauss(n_quad)
    lo = xi[:, None]
    hw = 0.5 * (0.5 * np.pi - lo)
    xs = lo + hw * (x[None, :] + 1.0)  # (n_xi, n_quad) nodes on [ξ, π/2]
    # exp(−A (tan ξ' − tan ξ)) ≤ 1: the scaling keeps every value bounded.
    with np.errstate(over="ignore", invalid="ignore"):
        dt = np.tan(xs) - np.tan(lo)
        e = np.exp(-A[None, None, :] * dt[..., None])  # (n_xi, n_quad, n_a)
    e = np.nan_to_num(e, nan=0.0)
    G = np.empty((K + 1, n_xi, n_a))
    c2 = np.cos(2.0 * xs)
    for k in range(K + 1):
        G[k] = np.einsum("iqn,q->in", e * (c2 ** k)[..., None], w) * hw
    G *= (1.0 + A)[None, None, :]
    return SunTable(G=G, coeffs=fit_phase(air, K), sigma_t=np.asarray(air.sigma_t, dtype=np.float64))


def _bilinear(G: np.ndarray, fxi: np.ndarray, fa: np.ndarray) -> np.ndarray:
    n_xi, n_a = G.shape[-2:]
    fxi = np.clip(fxi, 0.0, n_xi - 1)
    fa = np.clip(fa, 0.0, n_a - 1)
    i = np.minimum(np.floor(fxi).astype(int), n_xi - 2)
    j = np.minimum(np.floor(fa).astype(int), n_a - 2)
    s, t = fxi - i, fa - j
    return ((1 - s) * ((1 - t) * G[..., i, j] + t * G[..., i, j + 1])
            + s * ((1 - t) * G[..., i + 1, j] + t * G[..., i + 1, j + 1]))


def sun_lookup(table: SunTable, origin: np.ndarray, dirs: np.ndarray, lights: np.ndarray,
               intensity: np.ndarray) -> np.ndarray:
    """The NumPy oracle of the density-independent glow: Σ_k over sources of I_k I_l, (..., 3)."""
    from .glow_table import V_MIN
    d = np.asarray(dirs, dtype=np.float64)
    out = np.zeros(d.shape[:-1] + (3,))
    n_xi, n_a = table.G.shape[-2:]
    for xk, ik in zip(np.asarray(lights).reshape(-1, 3), np.asarray(intensity).reshape(-1, 3)):
        rel = xk - np.asarray(origin, dtype=np.float64)
        dist = np.linalg.norm(rel)
        u = -(d @ rel)
        v = np.maximum(np.linalg.norm(np.cross(d, rel), axis=-1), V_MIN)
        xi_a = 0.25 * np.pi + 0.5 * np.arctan2(u, v)
        fxi = xi_a / (0.5 * np.pi) * (n_xi - 1)
        for c in range(3):
            A = table.sigma_t[c] * v
            fa = A / (1.0 + A) * n_a
            g = _bilinear(table.G, fxi, fa) / (1.0 + A)  # (K + 1, ...)
            J = 2.0 * np.exp(-table.sigma_t[c] * dist) * np.tensordot(table.coeffs[c], g, axes=(0, 0))
            out[..., c] += ik[c] * J / v
    return out
