"""A density-independent glow table in the spirit of Sun, Ramamoorthi, Narasimhan & Nayar (SIGGRAPH 2005).

Beyond the paper. With ξ = π/4 + θ/2 in the angle form of Eq. 5
(:mod:`fastpath.paper.glow_table`), sec θ + tan θ = tan ξ and −sin θ = cos 2ξ, so for
the whole ray (no truncation) and A = σ_t v,

    v · I_l = 2 e^{σ_t u_eye} ∫_{ξ_a}^{π/2} σ_s p(cos 2ξ) e^{−A tan ξ} dξ,    ξ_a = π/4 + atan2(u_eye, v)/2.

Sun et al. tabulate F(A, ξ) = ∫_0^ξ e^{−A tan ξ'} dξ' once for every medium and
light and take differences of F. That difference cancels catastrophically
in float32 for sources behind the eye (both terms ≈ 1/A, their difference
≈ e^{−2σ_t d}); so we tabulate the scaled tail instead,

    Ĝ_k(A, ξ) = e^{A tan ξ} ∫_ξ^{π/2} e^{−A tan ξ'} f_k(cos 2ξ') dξ'     (bounded, smooth),

and use e^{σ_t u_eye − A tan ξ_a} = e^{−σ_t d} (d the eye–source distance,
exactly), giving

    v · I_l = 2 e^{−σ_t d} Σ_k c_k(λ) Ĝ_k(σ_t v, ξ_a),

with σ_s p(cos θ) = Σ_k c_k(λ) f_k(cos θ) over the layers f_k = cos^k θ (k ≤ K; the
Rayleigh part σ_s,R p_R, a quadratic, exact for K ≥ 2) and f_{K+1} = p_HG(cos θ; g),
the haze's Henyey–Greenstein lobe itself with c_{K+1} = σ_s,haze(λ). A
polynomial cannot follow a sharp lobe; as its own layer the phase is exact for every g, and only the
table's resolution in ξ (half the scattering angle) must follow the lobe's
width (1 − |g|)/2: :func:`xi_nodes`, up to :data:`MAX_XI_NODES`, which sets the
supported range |g| ≤ :data:`G_MAX`. The table's axes: a = A / (1 + A) ∈ [0, 1) and ξ ∈ [0, π/2],
values stored as (1 + A) Ĝ_k (bounded by about cos²ξ at large A). No T: the
whole ray contributes, as in the Mitsuba reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scene.errors import SceneError
from scene.optics import AirOptics, phase_hg, phase_rayleigh


@dataclass(frozen=True)
class SunTable:
    G: np.ndarray
    """(K + 2, n_xi, n_a) float64: (1 + A) Ĝ_k(A, ξ) on the nodes, one layer per phase term f_k."""
    coeffs: np.ndarray
    """(3, K + 2) c_k(λ), km⁻¹ sr⁻¹: σ_s p(cos θ) = Σ_k c_k f_k(cos θ)."""
    sigma_t: np.ndarray
    """(3,) km⁻¹."""

    @property
    def K(self) -> int:
        """The index of the last layer (the GL pass's ``K_MAX``)."""
        return self.G.shape[0] - 1


def fit_phase(air: AirOptics, K: int, rayleigh_only: bool = False) -> np.ndarray:
    """c_k(λ) of the degree-K least-squares fit of σ_s p(cos θ) over cos θ ∈ [−1, 1] (uniform in solid angle);
    ``rayleigh_only``: of its Rayleigh part σ_s,R p_R alone (a quadratic: exact for K ≥ 2)."""
    mu = np.linspace(-1.0, 1.0, 4001)
    if rayleigh_only:
        target = air.sigma_s_rayleigh * phase_rayleigh(mu)[:, None]
    else:
        target = air.scattering_phase(mu)  # (n, 3)
    # Fit in the Legendre basis (well conditioned), then convert to powers of cos θ.
    out = np.zeros((3, K + 1))
    for c in range(3):
        leg = np.polynomial.legendre.legfit(mu, target[:, c], K)
        out[c, :] = np.polynomial.legendre.leg2poly(leg)
    return out


XI_NODES_PER_LOBE = 8
"""Table nodes in ξ across the Henyey–Greenstein lobe's width (1 − |g|)/2 (ξ is half the scattering angle)."""
MAX_XI_NODES = 4096
"""The most ξ nodes (the GL texture stacks the layers' ξ rows: (K + 2) · n_xi ≤ 16384)."""
G_MAX = 1.0 - XI_NODES_PER_LOBE * np.pi / (MAX_XI_NODES - 1)
"""The largest |g| whose lobe :data:`MAX_XI_NODES` still resolve: the range the whole-ray glow supports."""


def check_haze_g(g: float) -> None:
    """Refuse a haze lobe sharper than the table resolves (|g| > :data:`G_MAX`), naming the field."""
    if abs(g) > G_MAX:
        raise SceneError("air.haze_g", g, f"the whole-ray glow (fastpath.glow = sun2005) supports |g| ≤ {G_MAX:.4f}: "
                                          f"its table cannot resolve a sharper lobe (the default glow can)")


def xi_nodes(g: float) -> int:
    """ξ nodes that resolve a Henyey–Greenstein lobe of asymmetry g (at least 128)."""
    need = XI_NODES_PER_LOBE * np.pi / max(1.0 - abs(g), 1e-12) + 1
    return int(min(max(128, np.ceil(need)), MAX_XI_NODES))


def _tail(A: np.ndarray, xi: np.ndarray, f, n_quad: int, ends: bool) -> np.ndarray:
    """Ĝ(A, ξ) = e^{A tan ξ} ∫_ξ^{π/2} e^{−A tan ξ'} f(ξ') dξ', (n_xi, n_a), by Gauss–Legendre in blocks of ξ;
    ``ends`` maps the nodes by a smoothstep that crowds them at both ends (a peaked f)."""
    x, w = np.polynomial.legendre.leggauss(n_quad)
    t = 0.5 * (x + 1.0)
    if ends:
        m, dm = t * t * (3.0 - 2.0 * t), 6.0 * t * (1.0 - t)
    else:
        m, dm = t, np.ones_like(t)
    out = np.empty((len(xi), len(A)))
    for i0 in range(0, len(xi), 64):
        lo = xi[i0:i0 + 64, None]
        span = 0.5 * np.pi - lo
        xs = lo + span * m[None, :]  # (b, n_quad)
        with np.errstate(over="ignore", invalid="ignore"):
            dt = np.tan(xs) - np.tan(lo)
            e = np.exp(-A[None, None, :] * dt[..., None])  # (b, n_quad, n_a)
        e = np.nan_to_num(e, nan=0.0)
        wq = 0.5 * w * dm  # dξ' = span dm dt, dt = dx / 2
        out[i0:i0 + 64] = np.einsum("iqn,iq,q->in", e, f(xs), wq) * span
    return out


def build_sun_table(air: AirOptics, K: int = 2, n_a: int = 128, n_xi: int | None = None,
                    n_quad: int = 64) -> SunTable:
    """Tabulate (1 + A) Ĝ on a_j = j / n_a (A = a / (1 − a)), ξ ∈ [0, π/2]: layers k ≤ K of cos^k(2ξ) carry
    the Rayleigh part of σ_s p by its least-squares polynomial (exact for K ≥ 2), and one last layer the
    haze's Henyey–Greenstein lobe itself (weight σ_s,haze(λ)), so the phase is exact for every g.
    ``n_xi`` (default :func:`xi_nodes`) resolves the lobe; |g| > :data:`G_MAX` is refused."""
    g = float(air.haze_g)
    if np.any(air.sigma_s_haze > 0):
        check_haze_g(g)
    n_xi = xi_nodes(g) if n_xi is None else n_xi
    a = np.linspace(0.0, 1.0, n_a, endpoint=False)  # a = 1 (A = ∞) excluded; clamped in lookups
    A = a / (1.0 - a)
    xi = np.linspace(0.0, 0.5 * np.pi, n_xi)
    G = np.empty((K + 2, n_xi, n_a))
    for k in range(K + 1):
        G[k] = _tail(A, xi, lambda xs, k=k: np.cos(2.0 * xs) ** k, n_quad, ends=False)
    G[K + 1] = _tail(A, xi, lambda xs: phase_hg(np.cos(2.0 * xs), g), 4 * n_quad, ends=True)
    G *= (1.0 + A)[None, None, :]
    coeffs = np.concatenate([fit_phase(air, K, rayleigh_only=True), air.sigma_s_haze[:, None]], axis=1)
    return SunTable(G=G, coeffs=coeffs, sigma_t=np.asarray(air.sigma_t, dtype=np.float64))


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
    from fastpath.paper.glow_table import V_MIN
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
