"""The glow's multiple scattering from the radiative transfer of a point source in uniform air (beyond the paper).

The paper's glow (Eqs. 1–7) integrates the *single-scattering* source along the
viewing ray. Around an isotropic point source of intensity I (W sr⁻¹) in
uniform, unbounded air the full in-scattering source J(x, ω) (W km⁻³ sr⁻¹,
radiance scattered into ω per unit length) depends only on the distance
r = |x − x_k| and on μ = ω · x̂ (x̂ the outward radial direction), and it scales
with the extinction: in optical units τ = σ_t r,

    J(r, μ) = I σ_t³ ĵ(σ_t r, μ; ω_a, p_air),                             (order ≥ 1)

with ĵ_1 = ω_a p_air(μ) e^{−τ} / τ² the single-scattering term the paper's
table already holds (Eq. 1's ρ_a F_λ e^{−σ_t r} / r²). The higher orders
ĵ_{≥2} have no closed form; :func:`source_function` estimates them once per
channel by an analog Monte Carlo in optical units (photons from the source,
free flights e^{−τ}, the channel's albedo as a weight, the mixture phase of
:mod:`scene.optics`; a collision estimator of the emission of every
collision after the first). The direction enters only through ν = ω_in · x̂,
the photon's direction at the collision against the radial one, so the tally
is a histogram in (τ, ν) and

    ĵ_{≥2}(τ, μ) = ω_a Σ_ν H(τ, ν) p̄(ν, μ) / V(τ),
    p̄(ν, μ) = (1/2π) ∫ p_air(νμ + √((1−ν²)(1−μ²)) cos φ) dφ,

V the shell's volume. :func:`build_transport_table` then integrates
J_1 + J_{≥2} along the ray in the paper's frame (Eq. 5 with the source
replaced): one table, the same lookup, so a frame costs exactly what the
paper's does (the precompute is once per air, cached by the renderer).

What it assumes, and what it cannot know: uniform air, unbounded or, in a
bounded atmosphere (fig6e/f), the slab between its bottom (or the ground) and
its top about the sources' mean height (:func:`source_slab`): a photon that
leaves the slab is lost (one slab for every source, and the box's far sides
ignored). Without the slab, fig6e's thin haze (1/σ_t = 28–76 km, the slab
13 km thick) would keep the higher orders of unbounded air, and its frame
would grow brighter with T. No cloud and no ground in
the photons' way (the renderer scales each
source's glow by the cloud's transmittance from the source to the eye, as
for the single-scattering table); and the truncation T of the table (the
scattered light beyond √2 T of the source is dropped; ``ms-study`` uses
T = 15 km). Photons are followed to ``tau_max + kill_margin`` optical depths;
light that comes back from farther is lost (a ``kill_margin`` of 12 rather
than 6 changes ĵ by under 1 %, tests/fastpath/beyond/test_glow_transport.py). The
default is 200 000 photons per channel; ``ms-study`` reports the table's
precompute time (``transport_table_precompute_s``), and
:func:`cached_transport_table` keeps it in ``cache/tables/``.

Its error on tiny's air alone at T = 15 km, against the equiangular
multiple-scattering reference and beside the best octave sum on the glow, is
measured by ``python -m experiments ms-study`` (results/ms-study/tiny-air-only/).

Checks: the tally of the *first* collisions against ĵ_1's closed form
(normalisation, shell volumes and p̄); the total emitted power of the orders
≥ 2 against 4π Σ_{n≥2} ω^n in an absorbing medium; the table's J_1 part
against :func:`fastpath.paper.glow_table.build_table`.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

import numpy as np

from scene.integrity import read_checked, write_checked
from scene.cache import cache_dir
from scene.optics import AirOptics, phase_hg, phase_rayleigh
from scene.settings import TransportSettings

from fastpath.paper.glow_table import GlowTable, build_table
from fastpath.beyond.photons import isotropic, russian_roulette, sample_phase_direction


@dataclass(frozen=True)
class SourceFunction:
    """ĵ(τ, μ) of one channel in optical units (σ_t = 1, I = 1 W sr⁻¹): sr⁻¹ per unit optical volume."""

    tau_edges: np.ndarray
    """(n_tau + 1,) shell edges in τ."""
    mu: np.ndarray
    """(n_mu,) nodes of μ in [−1, 1]."""
    j: np.ndarray
    """(n_tau, n_mu) ĵ at the shells' centres and the μ nodes."""
    stderr: np.ndarray
    """(n_tau, n_mu) its standard error (from 8 independent batches of photons)."""
    emitted: float
    """Power emitted by the tallied collisions, all directions, everywhere (τ ≤ τ_max), W per W sr⁻¹."""
    flux_ratio: np.ndarray | None = None
    """(n_tau,) per shell, the tallied light's net radial flux over the direct light's, both averaged over the
    shell: for the orders ≥ 2, B − 1 with B the point source's energy buildup factor (:class:`AirBuildup`);
    for ``first_order``, 1 up to the noise (the check)."""
    emission_cos: np.ndarray | None = None
    """(n_tau,) per shell, the tallied light's mean cosine between the direction in which it left the source
    and the shell's radial direction at the collision (1 for the first collisions): how far from the
    straight line the higher orders' light has come (:mod:`fastpath.beyond.source_shadow`)."""

    def __call__(self, tau, mu) -> np.ndarray:
        """ĵ at (τ, μ), bilinear between shell centres and μ nodes; 0 beyond τ_max (constant below the first centre)."""
        tau = np.asarray(tau, dtype=np.float64)
        mu = np.clip(np.asarray(mu, dtype=np.float64), -1.0, 1.0)
        centres = 0.5 * (self.tau_edges[1:] + self.tau_edges[:-1])
        ft = np.clip(np.interp(tau, centres, np.arange(len(centres), dtype=np.float64)), 0, len(centres) - 1)
        fm = (mu + 1.0) * 0.5 * (len(self.mu) - 1)
        it = np.minimum(np.floor(ft).astype(int), len(centres) - 2)
        im = np.minimum(np.floor(fm).astype(int), len(self.mu) - 2)
        at, am = ft - it, fm - im
        j = self.j
        val = ((1 - at) * ((1 - am) * j[it, im] + am * j[it, im + 1])
               + at * ((1 - am) * j[it + 1, im] + am * j[it + 1, im + 1]))
        return np.where(tau <= self.tau_edges[-1], val, 0.0)


@dataclass(frozen=True)
class AirBuildup:
    """The energy buildup factor of a point source in the air, per channel (beyond the paper; the buildup
    factor of radiation shielding: the flux of every order over the uncollided flux).

    Eq. (9) lights a metaball with the source's direct light I e^{−σ_t r} / r². The light the air scatters on
    the way goes on mostly forward (the haze's g ≈ 0.7), and through a sphere of radius r about the source
    the net outward flux of all orders is B(σ_t r) times the direct flux: B = 1 + the orders ≥ 2's
    :attr:`SourceFunction.flux_ratio`, from the same photons as the transport table (in unbounded air and
    little absorption the net flux is the power not yet absorbed, so B grows as e^{σ_t r}). The cloud then
    takes I e^{−σ_t r} B / r², as if the scattered light arrived along the direct line (where the cloud
    stands in the way of the air's light, the light that does not reach the cloud is the glow's higher
    orders', :mod:`fastpath.beyond.cloud_diffusion`)."""

    sigma_t: np.ndarray
    """(3,) the air's extinction, km⁻¹."""
    tau: np.ndarray
    """(3, n) optical distances of the nodes, the first 0 (B = 1 there)."""
    factor: np.ndarray
    """(3, n) B at the nodes; beyond the last node B keeps its last value."""
    emission_cos: np.ndarray
    """(3,) the orders ≥ 2's mean cosine between the direction in which their light left the source and the
    line from the source to where it is (:attr:`SourceFunction.emission_cos`, weighted by the light within the
    table's reach). It falls with the distance: the light farther out has wandered more."""

    def __call__(self, r) -> np.ndarray:
        """B at distances ``r`` (..., km) from the source, (..., 3)."""
        r = np.asarray(r, dtype=np.float64)
        return np.stack([np.interp(self.sigma_t[c] * r, self.tau[c], self.factor[c]) for c in range(3)], axis=-1)


def air_buildup(air: AirOptics, functions: list["SourceFunction | None"]) -> AirBuildup:
    """:class:`AirBuildup` from the orders ≥ 2 of :func:`air_source_functions` (a channel without air: B = 1)."""
    n = max((len(f.flux_ratio) for f in functions if f is not None), default=1)
    tau = np.zeros((3, n + 1))
    fac = np.ones((3, n + 1))
    cos = np.ones(3)
    for c, f in enumerate(functions):
        if f is None:
            tau[c] = np.arange(n + 1, dtype=np.float64)
            continue
        tau[c, 1:] = 0.5 * (f.tau_edges[1:] + f.tau_edges[:-1])
        fac[c, 1:] = 1.0 + f.flux_ratio
        # the shells' light: ĵ integrated over directions and the shell's volume
        e = f.tau_edges
        power = np.trapezoid(f.j, f.mu, axis=1) * (e[1:] ** 3 - e[:-1] ** 3)
        cos[c] = float(np.sum(power * f.emission_cos) / max(np.sum(power), 1e-300))
    return AirBuildup(np.asarray(air.sigma_t, dtype=np.float64), tau, fac, cos)


def _mixture_phase(cos, rayleigh_fraction: float, g: float) -> np.ndarray:
    return rayleigh_fraction * phase_rayleigh(cos) + (1.0 - rayleigh_fraction) * phase_hg(cos, g)


def azimuthal_phase(nu: np.ndarray, mu: np.ndarray, rayleigh_fraction: float, g: float, n_phi: int = 256) -> np.ndarray:
    """p̄(ν, μ): the mixture phase averaged over the azimuth between ω_in and ω about x̂, (len(ν), len(μ)), sr⁻¹."""
    phi = (np.arange(n_phi) + 0.5) * np.pi / n_phi                    # midpoints on (0, π): p̄ is even in φ
    nu, mu = np.asarray(nu, dtype=np.float64), np.asarray(mu, dtype=np.float64)
    sn = np.sqrt(np.maximum(1.0 - nu * nu, 0.0))
    sm = np.sqrt(np.maximum(1.0 - mu * mu, 0.0))
    cos = nu[:, None, None] * mu[None, :, None] + (sn[:, None] * sm[None, :])[..., None] * np.cos(phi)
    return _mixture_phase(np.clip(cos, -1.0, 1.0), rayleigh_fraction, g).mean(axis=-1)


def source_function(albedo: float, rayleigh_fraction: float, g: float, tau_max: float,
                    settings: TransportSettings = TransportSettings(), first_order: bool = False,
                    slab: tuple[float, float] | None = None) -> SourceFunction:
    """ĵ_{≥2}(τ, μ) of one channel by the photon Monte Carlo of the module docstring (``first_order``: ĵ_1
    instead, the collisions of the photons straight from the source: the check against the closed form).
    ``slab`` = (below, above), optical depths: the air is the slab −below ≤ z ≤ above about the source, and a
    photon that leaves it is lost (a bounded atmosphere's bottom and top; None: unbounded air)."""
    if not 0.0 <= albedo <= 1.0:
        raise ValueError(f"albedo = {albedo!r}: must be in [0, 1]")
    if not tau_max > 0.0:
        raise ValueError(f"tau_max = {tau_max!r}: must be > 0")
    if slab is not None and not (slab[0] >= 0.0 and slab[1] >= 0.0):
        raise ValueError(f"slab = {slab!r}: optical depths below and above the source must be >= 0")
    st = settings
    rng = np.random.default_rng(st.seed)
    edges = np.linspace(0.0, tau_max, st.n_tau + 1)
    kill = tau_max + st.kill_margin
    batches = 8
    per = max(1, st.photons // batches)
    H = np.zeros((batches, st.n_tau, st.n_nu))                         # Σ w per (τ, ν) bin
    Hn = np.zeros((batches, st.n_tau, st.n_nu))                        # Σ w ν: the bin's mean ν
    Hc = np.zeros(st.n_tau)                                            # Σ w (ω_0 · x̂): from where it left
    for b in range(batches):
        x = np.zeros((per, 3))
        d = isotropic(rng, per)
        d0 = d.copy()
        w = np.ones(per)
        order = 0
        while len(w):
            x = x + (-np.log1p(-rng.random(len(w))))[:, None] * d      # free flight e^{−τ}
            r = np.linalg.norm(x, axis=1)
            alive = r < kill
            if slab is not None:  # out of the air: lost
                alive &= (x[:, 2] >= -slab[0]) & (x[:, 2] <= slab[1])
            x, d, w, r, d0 = x[alive], d[alive], w[alive], r[alive], d0[alive]
            order += 1
            if order >= 2 or first_order:
                nu = np.einsum("ij,ij->i", d, x) / np.maximum(r, 1e-300)
                inside = r < tau_max
                it = np.minimum((r[inside] / tau_max * st.n_tau).astype(int), st.n_tau - 1)
                inu = np.minimum(((nu[inside] + 1.0) * 0.5 * st.n_nu).astype(int), st.n_nu - 1)
                flat = it * st.n_nu + inu
                H[b] += np.bincount(flat, weights=w[inside], minlength=st.n_tau * st.n_nu).reshape(st.n_tau, st.n_nu)
                Hn[b] += np.bincount(flat, weights=w[inside] * nu[inside],
                                     minlength=st.n_tau * st.n_nu).reshape(st.n_tau, st.n_nu)
                c0 = np.einsum("ij,ij->i", d0[inside], x[inside]) / np.maximum(r[inside], 1e-300)
                Hc += np.bincount(it, weights=w[inside] * c0, minlength=st.n_tau)
            if first_order:
                break
            w = w * albedo                                             # the scattered power
            d = sample_phase_direction(rng, d, rayleigh_fraction, g)
            w, (x, d, d0) = russian_roulette(rng, w, x, d, d0)
    mu = np.linspace(-1.0, 1.0, st.n_mu)
    Htot, Hntot = H.sum(axis=0), Hn.sum(axis=0)
    nu_mean = np.where(Htot > 0, Hntot / np.maximum(Htot, 1e-300),
                       (np.arange(st.n_nu) + 0.5) / st.n_nu * 2.0 - 1.0)
    # p̄ at each bin's weighted mean ν, by interpolation on a fine ν grid (exact for ν = ±1)
    fine = np.linspace(-1.0, 1.0, 1025)
    pf = azimuthal_phase(fine, mu, rayleigh_fraction, g)
    idx = np.clip((nu_mean + 1.0) * 512.0, 0.0, 1024.0)
    i0 = np.minimum(np.floor(idx).astype(int), 1023)
    f = (idx - i0)[..., None]
    pbar = (1 - f) * pf[i0] + f * pf[i0 + 1]                            # (n_tau, n_nu, n_mu)
    vol = 4.0 * np.pi / 3.0 * (edges[1:] ** 3 - edges[:-1] ** 3)
    scale = albedo * 4.0 * np.pi / (per * batches) / vol               # each photon carries 4π / N W per W sr⁻¹
    jb = np.einsum("btn,tnm->btm", H, pbar) * scale[None, :, None] * batches
    j = jb.mean(axis=0)
    stderr = jb.std(axis=0, ddof=1) / np.sqrt(batches)
    emitted = float(albedo * 4.0 * np.pi * Htot.sum() / (per * batches))
    # a collision estimator of the net radial flux: Σ w ν over a shell's collisions estimates σ_t ∫ F·x̂ dV, and
    # the direct light's own collisions there would number N (e^{−a} − e^{−b}) with ν = 1
    direct = per * batches * (np.exp(-edges[:-1]) - np.exp(-edges[1:]))
    flux_ratio = Hntot.sum(axis=1) / np.maximum(direct, 1e-300)
    emission_cos = Hc / np.maximum(Htot.sum(axis=1), 1e-300)
    return SourceFunction(edges, mu, j, stderr, emitted, flux_ratio, emission_cos)


def air_source_functions(air: AirOptics, T: float, settings: TransportSettings = TransportSettings(),
                         slab: tuple[float, float] | None = None) -> list[SourceFunction]:
    """ĵ_{≥2} of each of the three channels of the air, out to τ_max = σ_t √2 T (the table's farthest point);
    ``slab`` = (below, above), km: the air's extent under and over the source (:func:`source_slab`)."""
    out = []
    for c in range(3):
        st, ss = float(air.sigma_t[c]), float(air.sigma_s[c])
        if st <= 0.0:
            out.append(None)
            continue
        out.append(source_function(ss / st, float(air.rayleigh_fraction[c]), float(air.haze_g),
                                   st * np.sqrt(2.0) * T * 1.001, settings,
                                   slab=None if slab is None else (st * slab[0], st * slab[1])))
    return out


def source_slab(storm) -> tuple[float, float] | None:
    """(below, above), km: a bounded atmosphere's extent under and over the sources' mean height (weighted by
    their intensity), for the transport table's photons; None for unbounded air. One slab for every source:
    the table is shared (a channel's sources span a few km of the air's height)."""
    sc = storm.scene
    if not sc.atmosphere.bounded or len(storm.sources) == 0:
        return None
    w = storm.sources.intensity.sum(axis=1)
    z = float(np.average(storm.sources.position[:, 2], weights=w)) if w.sum() > 0 else float(
        storm.sources.position[:, 2].mean())
    bottom, top = float(sc.atmosphere.bottom), float(sc.atmosphere.top)
    if sc.ground.enabled:  # the air ends at the ground (its light is the ground pass's; here it is lost)
        bottom = max(bottom, float(sc.ground.height))
    z = min(max(z, bottom), top)
    return (z - bottom, top - z)


def build_transport_table(air: AirOptics, T: float, n_u: int = 128, n_v: int = 128, spacing: str = "uniform",
                          settings: TransportSettings = TransportSettings(), n_theta: int = 96,
                          functions: list[SourceFunction] | None = None,
                          slab: tuple[float, float] | None = None) -> GlowTable:
    """The glow table of every order: the paper's J = v·I_l (Eq. 5, single scattering) plus

        v ∫_{u_eye}^{T} I σ_t³ ĵ_{≥2}(σ_t s, −u/s) e^{−σ_t (u − u_eye)} du,   s = √(u² + v²),

    by the same Gauss–Legendre rule in θ (u = v tan θ). The multiple-scattering part vanishes at v = 0
    (its integrand is finite), so the lookup's division by v stays exact there. ``slab``: see
    :func:`air_source_functions`."""
    base = build_table(air, T, n_u, n_v, spacing, n_theta)
    fns = functions if functions is not None else air_source_functions(air, T, settings, slab)
    u = base.u_nodes()
    v = base.v_nodes()[1:, None]
    x, w = np.polynomial.legendre.leggauss(n_theta)
    th_a = np.arctan2(u[None, :], v)
    th_b = np.arctan2(T, v) * np.ones_like(th_a)
    mid, hw = 0.5 * (th_a + th_b), 0.5 * (th_b - th_a)
    th = mid[..., None] + hw[..., None] * x                            # (n_v − 1, n_u, n_theta)
    sec = 1.0 / np.cos(th)
    s = v[..., None] * sec
    mu = -np.sin(th)
    J = base.plain().copy()
    for c, fn in enumerate(fns):
        if fn is None:
            continue
        sig = float(air.sigma_t[c])
        f = (v[..., None] * sec) ** 2 * sig ** 3 * fn(sig * s, mu) * np.exp(-sig * (v[..., None] * np.tan(th) - u[None, :, None]))
        J[1:, :, c] += np.einsum("abn,n->ab", f, w) * hw
    return GlowTable(J, T, spacing, base.sigma_t)


CACHE_VERSION = 4
"""Part of the table cache's key: raise it when the Monte Carlo or the quadrature changes (3: the file holds
the :class:`AirBuildup` of the same photons)."""


def cached_transport_table(air: AirOptics, T: float, n_u: int = 128, n_v: int = 128, spacing: str = "uniform",
                           settings: TransportSettings = TransportSettings(),
                           slab: tuple[float, float] | None = None) -> tuple[GlowTable, bool]:
    """:func:`build_transport_table`, kept in ``cache/tables/`` (``$TESTBED_CACHE``) under a hash of the air's
    optics, the table's shape, the settings and the slab (the table is deterministic for them): (table, from
    the cache)."""
    tab, _, hit = cached_transport(air, T, n_u, n_v, spacing, settings, slab)
    return tab, hit


def cached_transport(air: AirOptics, T: float, n_u: int = 128, n_v: int = 128, spacing: str = "uniform",
                     settings: TransportSettings = TransportSettings(),
                     slab: tuple[float, float] | None = None) -> tuple[GlowTable, AirBuildup, bool]:
    """:func:`cached_transport_table` and the :class:`AirBuildup` of the same photons: (table, buildup, from
    the cache)."""
    spec = {"v": CACHE_VERSION, "sigma_t": list(map(float, air.sigma_t)),
            "sigma_s_rayleigh": list(map(float, air.sigma_s_rayleigh)), "sigma_s_haze": list(map(float, air.sigma_s_haze)),
            "haze_g": float(air.haze_g), "T": float(T), "n_u": n_u, "n_v": n_v, "spacing": spacing,
            "settings": list(settings.key()), "slab": None if slab is None else [float(x) for x in slab]}
    key = hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:20]
    path = cache_dir("tables") / f"glow-transport-{key}.npz"
    cached = read_checked(path, _read_transport, {"key": key})
    if cached is not None:
        return (*cached, True)
    fns = air_source_functions(air, T, settings, slab)
    tab = build_transport_table(air, T, n_u, n_v, spacing, settings, functions=fns)
    bup = air_buildup(air, fns)

    def write(p):
        with open(p, "wb") as fh:
            np.savez(fh, J=tab.J, T=tab.T, spacing=tab.spacing, sigma_t=tab.sigma_t, buildup_sigma_t=bup.sigma_t,
                     buildup_tau=bup.tau, buildup_factor=bup.factor, emission_cos=bup.emission_cos)
    write_checked(path, write, {"key": key})
    return tab, bup, False


def _read_transport(path) -> tuple[GlowTable, AirBuildup]:
    with np.load(path) as f:
        return (GlowTable(f["J"], float(f["T"]), str(f["spacing"]), f["sigma_t"]),
                AirBuildup(f["buildup_sigma_t"], f["buildup_tau"], f["buildup_factor"], f["emission_cos"]))
