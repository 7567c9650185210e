"""The atmospheric glow lookup table (paper §4.1, Eqs. 3–7) and its NumPy oracle.

In the local frame of point source k (u along the viewing ray, v the distance
of the ray from the source, Fig. 2), the glow reaching the eye at (u_eye, v) is

    I_l(u_eye, v, λ) = ∫_{u_eye}^{T} σ_s p(−u/√(u²+v²)) exp(−σ_t(√(u²+v²) + u − u_eye)) / (u² + v²) du   # Eq. (5)

(σ_s p = ρ_a F_λ, σ_t = ρ_a κ_a, the cosine −u/s being that of the scattering
angle, :mod:`scene.optics`), and a pixel sums I_k I_l over the sources,
Eq. (6), with the paper's Δl folded into I_k (:mod:`scene.sources`).

The integrand peaks like 1/(u² + v²): with u = v tan θ, du / (u² + v²) = dθ / v,

    v · I_l = ∫_{atan(u_eye/v)}^{atan(T/v)} σ_s p(−sin θ) exp(−σ_t v (sec θ + tan θ) + σ_t u_eye) dθ,

a smooth integrand on a finite interval (Gauss–Legendre in θ). So the table
stores J = v · I_l, which stays finite as v → 0, and the lookup divides by the
pixel's exact v (Eq. 7): the 1/v singularity is never interpolated. The v = 0
row is the limit: J(u_eye, 0) = exp(σ_t u_eye) ∫_{−π/2}^{π/2} σ_s p(−sin θ) dθ for
u_eye < 0 (the ray passes through the source after the eye), half of the
integral at u_eye = 0 (θ from 0), and 0 for u_eye > 0 (the source is behind).

Truncation (the paper's T): only ray points with |u| ≤ T contribute, and only
sources within v ≤ T of the ray (the table's domain, u_eye ∈ [−T, T],
v ∈ [0, T]). An eye farther than T before the window (u_eye < −T) sees the
window's light attenuated by the air between: I_l(u_eye) = exp(−σ_t(−T − u_eye))
I_l(−T). :func:`scene.quadrature.single_scattering_point_lights` with
``truncation=T`` is the direct quadrature of exactly this, and without it the
uncut integral the Mitsuba reference computes.

Nodes: u_i = −T + 2T i/(n_u − 1); v_j = T (j/(n_v − 1)) (``uniform``, the paper)
or T (j/(n_v − 1))² (``quadratic``, dense near v = 0 where J changes fastest);
``geometric``: u = T sinh(a x)/sinh(a), v = T sinh(a y)/sinh(a) on uniform x, y, a
step proportional to the distance from the source (an eye near a source, or a
window of many mean free paths). Lookups interpolate J e^{σ_t d} bilinearly
between nodes (:attr:`GlowTable.decay`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scene.memory import check_table
from scene.optics import AirOptics

SPACINGS = ("uniform", "quadratic", "geometric")
GEOMETRIC_A = 5.0
"""a of the 'geometric' nodes u = T sinh(a x) / sinh(a), v = T sinh(a y) / sinh(a): a step about a · 2/(n − 1)
of the distance from the source away from it, T a / sinh(a) · 2/(n − 1) at it."""
OPTICALLY_THICK = 100.0
"""σ_t T (the largest channel's) above which the spacing 'auto' is geometric: where the window spans a hundred
mean free paths, what is left of J after e^{−σ_t d} changes near the source on scales below a uniform node step."""


def resolve_spacing(spacing: str, air: AirOptics, T: float) -> str:
    """'auto' → 'uniform' (the paper's) for an optically thin window, 'geometric' for a thick one; others as given."""
    if spacing != "auto":
        return spacing
    return "geometric" if float(np.max(air.sigma_t)) * T > OPTICALLY_THICK else "uniform"


@dataclass(frozen=True)
class GlowTable:
    """J(u_eye, v, λ) = v · I_l on a node grid."""

    J: np.ndarray
    """(n_v, n_u, 3) float64: the nodes' values of J e^{κ d} (J = v·I_l in sr⁻¹ km⁻¹, I_l in sr⁻¹ km⁻²;
    κ = :attr:`decay`), what the lookup interpolates. :meth:`plain` is J itself."""
    T: float
    """Truncation distance, km."""
    spacing: str
    """The nodes' spacing: 'uniform', 'quadratic' (in v) or 'geometric' (in u and v)."""
    sigma_t: np.ndarray
    """Air extinction (3,), km⁻¹, for the attenuation in front of the window."""
    decay: np.ndarray | None = None
    """κ (3,), km⁻¹: the table holds J e^{κ d}, interpolated between nodes and multiplied by e^{−κ d} at the
    pixel, d = √(u² + v²) the eye–source distance. κ = σ_t takes out the direct path's attenuation
    e^{−σ_t d} (every scattered path is at least d long), the factor of J that varies fastest in dense air,
    over a mean free path however fine the nodes are in km; None is κ = 0, plain J (a table of higher
    orders, which decay more slowly)."""

    @property
    def n_u(self) -> int:
        return self.J.shape[1]

    @property
    def n_v(self) -> int:
        return self.J.shape[0]

    def u_nodes(self) -> np.ndarray:
        if self.spacing == "geometric":
            return self.T * np.sinh(GEOMETRIC_A * np.linspace(-1.0, 1.0, self.n_u)) / np.sinh(GEOMETRIC_A)
        return np.linspace(-self.T, self.T, self.n_u)

    def v_nodes(self) -> np.ndarray:
        x = np.linspace(0.0, 1.0, self.n_v)
        if self.spacing == "geometric":
            return self.T * np.sinh(GEOMETRIC_A * x) / np.sinh(GEOMETRIC_A)
        return self.T * (x if self.spacing == "uniform" else x * x)

    def kappa(self) -> np.ndarray:
        """κ (3,), km⁻¹ (zeros for ``decay`` None)."""
        return np.zeros(3) if self.decay is None else np.asarray(self.decay, dtype=np.float64)

    def plain(self) -> np.ndarray:
        """J = v·I_l on the nodes, (n_v, n_u, 3) (it may underflow where the table's values do not)."""
        if self.decay is None:
            return self.J
        d = np.hypot(self.u_nodes()[None, :], self.v_nodes()[:, None])
        return self.J * np.exp(-d[..., None] * self.kappa())

    def coords(self, u, v):
        """Continuous node coordinates (fu, fv) of table points (u, v)."""
        if self.spacing == "geometric":
            s_a = np.sinh(GEOMETRIC_A)
            xu = np.arcsinh(np.clip(np.asarray(u) / self.T, -1.0, 1.0) * s_a) / GEOMETRIC_A
            xv = np.arcsinh(np.clip(np.asarray(v) / self.T, 0.0, 1.0) * s_a) / GEOMETRIC_A
            return (xu + 1.0) * 0.5 * (self.n_u - 1), xv * (self.n_v - 1)
        fu = (np.asarray(u) + self.T) / (2.0 * self.T) * (self.n_u - 1)
        x = np.clip(np.asarray(v) / self.T, 0.0, 1.0)
        fv = (x if self.spacing == "uniform" else np.sqrt(x)) * (self.n_v - 1)
        return fu, fv


def build_table(air: AirOptics, T: float, n_u: int = 128, n_v: int = 128, spacing: str = "uniform",
                n_theta: int = 96) -> GlowTable:
    """Precompute J = v · I_l (Eq. 5) on the node grid by Gauss–Legendre quadrature in θ, stored as
    J e^{σ_t d} (:attr:`GlowTable.decay`; the attenuation in excess of the direct path's is integrated, so
    neither factor under- or overflows)."""
    if spacing not in SPACINGS:
        raise ValueError(f"spacing = {spacing!r}: must be one of {SPACINGS}")
    check_table(n_u, n_v)
    tmp = GlowTable(np.zeros((n_v, n_u, 3)), T, spacing, air.sigma_t)
    u = tmp.u_nodes()
    v = tmp.v_nodes()
    x, w = np.polynomial.legendre.leggauss(n_theta)
    J = np.zeros((n_v, n_u, 3))
    # v = 0: the limit (see the module docstring).
    theta = 0.5 * np.pi * x  # nodes on (−π/2, π/2)
    full = 0.5 * np.pi * np.einsum("nc,n->c", air.scattering_phase(-np.sin(theta)), w)
    theta_h = 0.25 * np.pi * (x + 1.0)  # (0, π/2)
    half = 0.25 * np.pi * np.einsum("nc,n->c", air.scattering_phase(-np.sin(theta_h)), w)
    J[0] = np.where((u < 0)[:, None], full, 0.0)  # J e^{σ_t d} with d = |u|: e^{σ_t u} full e^{σ_t |u|}
    J[0, u == 0.0] = half
    rows = max(1, ROW_BLOCK_NODES // (n_u * n_theta))  # rows per block: the peak memory stays bounded
    for r0 in range(1, n_v, rows):
        J[r0:r0 + rows] = _rows(air, T, u, v[r0:r0 + rows, None], x, w)
    sigma_t = np.asarray(air.sigma_t, dtype=np.float64)
    return GlowTable(J, T, spacing, sigma_t, decay=sigma_t)


ROW_BLOCK_NODES = 1 << 20
"""Quadrature nodes (v, u, θ) evaluated at once by :func:`build_table`."""


def _rows(air: AirOptics, T: float, u: np.ndarray, vv: np.ndarray, x: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Rows v > 0 of J (Eq. 5 with u = v tan θ): (len(vv), n_u, 3)."""
    th_a = np.arctan2(u[None, :], vv)
    th_b = np.arctan2(T, vv) * np.ones_like(th_a)
    mid = 0.5 * (th_a + th_b)
    hw = 0.5 * (th_b - th_a)
    th = mid[..., None] + hw[..., None] * x  # (rows, n_u, n_theta)
    path = vv[..., None] * (1.0 / np.cos(th) + np.tan(th)) - u[None, :, None]  # s + t along the path
    excess = path - np.hypot(u[None, :], vv)[..., None]  # ≥ 0: no scattered path is shorter than d
    att = np.exp(-excess[..., None] * air.sigma_t)  # (…, n_theta, 3)
    f = air.scattering_phase(-np.sin(th)) * att
    return np.einsum("abnc,n->abc", f, w) * hw[..., None]


def local_coords(origin: np.ndarray, dirs: np.ndarray, light: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(u_eye, v) of the eye in the frame of ``light`` for unit ``dirs`` (Eq. 7)."""
    rel = np.asarray(light, dtype=np.float64) - np.asarray(origin, dtype=np.float64)
    u_eye = -(dirs @ rel)  # −d_k (g_k · e_p)
    # v = |e × rel| rather than √(d² − u²), which cancels catastrophically in float32 when v ≪ d.
    v = np.linalg.norm(np.cross(dirs, rel), axis=-1)
    return u_eye, v


V_MIN = 1e-7
"""Smallest v used in a lookup, km (a ray exactly through a source)."""


def bilinear(table: GlowTable, u, v) -> np.ndarray:
    """J at (u, v): e^{−κ d} times the bilinear interpolation of J e^{κ d} between nodes (the lookup the
    shader performs), (..., 3)."""
    fu, fv = table.coords(u, v)
    fu = np.clip(fu, 0.0, table.n_u - 1)
    fv = np.clip(fv, 0.0, table.n_v - 1)
    iu = np.minimum(np.floor(fu).astype(int), table.n_u - 2)
    iv = np.minimum(np.floor(fv).astype(int), table.n_v - 2)
    au = (fu - iu)[..., None]
    av = (fv - iv)[..., None]
    J = table.J
    scaled = ((1 - av) * ((1 - au) * J[iv, iu] + au * J[iv, iu + 1])
              + av * ((1 - au) * J[iv + 1, iu] + au * J[iv + 1, iu + 1]))
    return scaled * np.exp(-np.hypot(u, v)[..., None] * table.kappa())


def glow_lookup(table: GlowTable, origin: np.ndarray, dirs: np.ndarray, lights: np.ndarray,
                intensity: np.ndarray) -> np.ndarray:
    """The NumPy oracle of the glow pass: Σ_k I_k I_l(u_{p,k}, v_{p,k}) (Eqs. 6–7), (..., 3) radiance."""
    d = np.asarray(dirs, dtype=np.float64)
    out = np.zeros(d.shape[:-1] + (3,))
    for xk, ik in zip(np.asarray(lights).reshape(-1, 3), np.asarray(intensity).reshape(-1, 3)):
        u_eye, v = local_coords(origin, d, xk)
        u_c = np.maximum(u_eye, -table.T)
        att = np.exp(-(u_c - u_eye)[..., None] * table.sigma_t)
        J = bilinear(table, u_c, v)
        contrib = ik * att * J / np.maximum(v, V_MIN)[..., None]
        out += np.where((v < table.T)[..., None], contrib, 0.0)
    return out


def glow_between_lookup(table: GlowTable, origin: np.ndarray, dirs: np.ndarray, light: np.ndarray,
                        intensity: np.ndarray, ta, tb) -> np.ndarray:
    """NumPy oracle of ``glow_between``: one source's glow from eye-ray distances [ta, tb] only, (..., 3).

    The table's I_l(u') integrates from u' to T seen from u', so the window's part
    between a = u_eye + ta and b = u_eye + tb (clamped to [−T, T]) seen from the
    eye is e^{−σ(a − u_eye)} I_l(a) − e^{−σ(b − u_eye)} I_l(b), with I_l(T) = 0.
    """
    d = np.asarray(dirs, dtype=np.float64)
    u_eye, v = local_coords(origin, d, np.asarray(light, dtype=np.float64))
    a = np.clip(u_eye + ta, -table.T, table.T)
    b = np.clip(u_eye + tb, -table.T, table.T)
    ja = np.exp(-(a - u_eye)[..., None] * table.sigma_t) * bilinear(table, a, v)
    jb = np.where((b < table.T)[..., None], np.exp(-(b - u_eye)[..., None] * table.sigma_t) * bilinear(table, b, v), 0.0)
    out = np.asarray(intensity) * (ja - jb) / np.maximum(v, V_MIN)[..., None]
    return np.where(((v < table.T) & (b > a))[..., None], out, 0.0)


def octave_air(air: AirOptics, i: int, octaves) -> AirOptics:
    """Octave i of the air (:mod:`fastpath.beyond.multiple_scattering`): extinction × aⁱ, scattering × bⁱ, haze
    eccentricity × cⁱ (Rayleigh is symmetric already)."""
    a, b, c = octaves.a ** i, octaves.b ** i, octaves.c ** i
    return AirOptics(sigma_s_rayleigh=air.sigma_s_rayleigh * b, sigma_s_haze=air.sigma_s_haze * b,
                     sigma_t=air.sigma_t * a, haze_g=air.haze_g * c)


def build_octave_table(air: AirOptics, T: float, octaves, n_u: int = 128, n_v: int = 128,
                       spacing: str = "uniform") -> GlowTable:
    """The glow's multiple scattering by the octave sum: J = Σ_i J(octave i of the air) (Eq. 5 per octave).

    The lookup is linear in J, so one table holds the whole sum and a frame costs what the paper's does.
    Only the attenuation in front of the window (an eye farther than T before it) keeps octave 0's σ_t:
    make T cover the scene."""
    J = sum(build_table(octave_air(air, i, octaves), T, n_u, n_v, spacing).plain() for i in range(octaves.n))
    return GlowTable(J, T, spacing, np.asarray(air.sigma_t, dtype=np.float64))
