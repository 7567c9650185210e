"""The cloud's shadow on each point source's direct glow (beyond the paper).

The paper's glow of source k, Eq. (5), lets its light reach every point of
the air. With a cloud, the light that scatters once in the air at x has
crossed the cloud between x_k and x first:

    L_k = ∫ T_eye(t) σ_s p(θ_t) I_k e^{−σ_t r} e^{−τ(x_k → x_t)} / r² dt,

r = |x_t − x_k| (L_k in W km⁻² sr⁻¹ for I_k in W sr⁻¹, σ in km⁻¹). The renderer's split at the cloud's depth
(:mod:`fastpath.paper.cloud_view`) takes T_eye; this module gives the other factor,
V(x) = e^{−τ(x_k → x)}, per source as a *shadow map* over directions and its
average over the pixel's ray:

* :func:`build_shadow_maps`: for each source and each texel of an
  octahedral map (N × N directions ω, :func:`octahedral_directions`), the
  cloud's optical depth τ_∞(ω) from x_k out of the cloud's bounds and its
  *mean extinction distance* d̄(ω) = ∫ s dT / (1 − T_∞), the distance at which
  the beam's attenuation happens. V(x) = 1 for r < d̄(ω) and e^{−τ_∞(ω)}
  beyond (the same step the eye's split uses at the cloud's mean depth).
* :func:`mean_visibility` (the NumPy oracle of ``source_shadow.glsl``):
  V̄ = (1/N) Σ_j V(x(θ_j)), θ = atan(u / v), at the quantiles (j + ½)/N of
  the glow along the ray's window. The glow's distribution comes from the
  table itself (:mod:`fastpath.paper.glow_table`: J(u) is the glow from beyond u
  seen from u, so the glow beyond u seen from the window's start u_a is
  G(u) = e^{−σ_t (u − u_a)} J(u, v), green channel), at :data:`PIECES`
  breaks equal in θ and linear in θ between them. The quantiles follow the
  phase function's forward peak near the eye, where most of a hazy air's
  light comes from; V is a step along the ray, which no fixed nodes
  resolve (checked against 256 exact nodes under a slab, where they beat
  nodes equal in θ: tests/fastpath/beyond/test_source_shadow.py).

The single-scattering part of the glow is shadowed so: its light travels
on the straight line from the source. The air's higher orders
(:mod:`fastpath.beyond.glow_transport`) reach a point from directions off that
line (the photons' mean cosine, ``AirBuildup.emission_cos``): they
take the same machinery with :func:`diffuse_shadow_maps`, the straight
shadow e^{−τ_∞} spread by a Henyey–Greenstein lobe of that mean cosine,
whose mean over the sphere is the isotropic factor 1 − Ω_k / 4π of
:mod:`fastpath.beyond.cloud_diffusion` that it replaces (``DiffusionSettings.
higher_orders``). Measured with ``python -m experiments ms-summary``
(the ablation ``diffusion-isotropic-higher-orders``: results/ms-study/summary.json).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scene.atmosphere import exit_distance
from scene.optics import AirOptics

from fastpath.paper.glow_table import GlowTable

MAP_SIZE = 32
"""N: texels per side of each source's octahedral map (N² directions)."""
SEGMENTS = 24
"""Segments along each direction for the optical depth's profile (d̄)."""
NODES = 8
"""Points of the mean over the pixel's ray, at the quantiles (j + ½)/N of its glow (``NODES`` in
``source_shadow.glsl``)."""
PIECES = 16
"""Equal pieces in θ over which the glow's distribution is tabulated per ray (``PIECES``)."""


@dataclass(frozen=True)
class ShadowMaps:
    """Per source, the cloud's optical depth and mean extinction distance over octahedral directions."""

    tau: np.ndarray
    """(K, N, N) τ_∞(ω): the cloud's optical depth from the source out of the cloud's bounds (row: v, column: u
    of the texel's octahedral coordinate)."""
    depth: np.ndarray
    """(K, N, N) d̄(ω), km: the mean extinction distance from the source (the exit distance where τ_∞ = 0)."""

    @property
    def size(self) -> int:
        return int(self.tau.shape[-1])

    def texture_data(self) -> np.ndarray:
        """(K, N, N, 2) float32 (τ_∞, d̄): the layers of the shader's RG32F texture array."""
        return np.ascontiguousarray(np.stack([self.tau, self.depth], axis=-1), dtype=np.float32)


def octahedral_encode(w: np.ndarray) -> np.ndarray:
    """Texture coordinates (..., 2) in [0, 1]² of unit directions (..., 3) (the octahedral map; as
    ``octa_encode`` in ``glow_splat.frag``)."""
    w = np.asarray(w, dtype=np.float64)
    p = w[..., :2] / np.maximum(np.abs(w).sum(axis=-1, keepdims=True), 1e-30)
    sgn = np.where(p >= 0.0, 1.0, -1.0)
    folded = (1.0 - np.abs(p[..., ::-1])) * sgn
    p = np.where(w[..., 2:3] < 0.0, folded, p)
    return 0.5 * p + 0.5


def octahedral_decode(uv: np.ndarray) -> np.ndarray:
    """Unit directions (..., 3) of texture coordinates (..., 2) (the inverse of :func:`octahedral_encode`)."""
    p = 2.0 * np.asarray(uv, dtype=np.float64) - 1.0
    z = 1.0 - np.abs(p).sum(axis=-1)
    sgn = np.where(p >= 0.0, 1.0, -1.0)
    p = np.where((z < 0.0)[..., None], (1.0 - np.abs(p[..., ::-1])) * sgn, p)
    w = np.concatenate([p, z[..., None]], axis=-1)
    return w / np.linalg.norm(w, axis=-1, keepdims=True)


def octahedral_directions(n: int) -> np.ndarray:
    """(n, n, 3) the directions of the texel centres ((i + ½)/n, (j + ½)/n), row j, column i."""
    c = (np.arange(n) + 0.5) / n
    u, v = np.meshgrid(c, c)
    return octahedral_decode(np.stack([u, v], axis=-1))


def texel_solid_angles(n: int) -> np.ndarray:
    """(n, n) the solid angle of each texel of the octahedral map (central differences of the decode; they sum
    to 4π within 0.02 % at n = 32)."""
    c = (np.arange(n) + 0.5) / n
    u, v = np.meshgrid(c, c)
    h = 0.25 / n
    du = octahedral_decode(np.stack([u + h, v], axis=-1)) - octahedral_decode(np.stack([u - h, v], axis=-1))
    dv = octahedral_decode(np.stack([u, v + h], axis=-1)) - octahedral_decode(np.stack([u, v - h], axis=-1))
    return np.linalg.norm(np.cross(du, dv), axis=-1) / (2 * h) ** 2 / n ** 2


def diffuse_shadow_maps(maps: ShadowMaps, g: float) -> ShadowMaps:
    """The cloud's shadow on the air's higher orders from each source, as maps of the same layout: the
    straight-line visibility e^{−τ_∞(ω')} averaged over the directions ω' in which the light left the source,
    with a Henyey–Greenstein spread of mean cosine ``g`` about ω (the higher orders' light at a point came from
    directions off the line to it: :attr:`fastpath.beyond.glow_transport.AirBuildup.emission_cos`),

        H(ω) = ∫ p_HG(ω·ω'; g) e^{−τ_∞(ω')} dω',

    returned as τ = −ln H with d̄ = 0 (the shadow holds at every distance). Its mean over the sphere is that of
    e^{−τ_∞}, 1 − Ω/4π, the isotropic factor that it replaces: the same power, put where it goes."""
    from scene.optics import phase_hg
    n = maps.size
    d = octahedral_directions(n).reshape(-1, 3)
    dw = texel_solid_angles(n).reshape(-1)
    kern = phase_hg(np.clip(d @ d.T, -1.0, 1.0), float(g)) * dw[None, :]
    kern /= kern.sum(axis=1, keepdims=True)                       # a mean of V: exact for V constant
    V = np.exp(-maps.tau.reshape(len(maps.tau), -1))
    H = V @ kern.T
    return ShadowMaps(-np.log(np.maximum(H, 1e-30)).reshape(maps.tau.shape), np.zeros_like(maps.depth))


def build_shadow_maps(positions: np.ndarray, bounds: tuple[np.ndarray, np.ndarray], optical_depth_pairs,
                      kappa: float, size: int = MAP_SIZE, segments: int = SEGMENTS) -> ShadowMaps:
    """:class:`ShadowMaps` of point sources (K, 3) km, with the transmittance kernel's
    ``optical_depth_pairs(a, b, κ)`` over ``segments`` pieces of each direction's ray to the cloud's
    ``bounds`` (τ_∞ is their sum; d̄ from their cumulative transmittance, at the pieces' midpoints)."""
    if not isinstance(size, int) or not 2 <= size <= 256:
        raise ValueError(f"shadow map size = {size!r}: must be an integer in [2, 256]")
    if not isinstance(segments, int) or not 1 <= segments <= 256:
        raise ValueError(f"shadow map segments = {segments!r}: must be an integer in [1, 256]")
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    K = len(positions)
    if K == 0:
        return ShadowMaps(np.zeros((0, size, size)), np.zeros((0, size, size)))
    lo, hi = (np.asarray(b, dtype=np.float64) for b in bounds)
    w = octahedral_directions(size).reshape(-1, 3)
    a = np.repeat(positions, len(w), axis=0)
    ww = np.tile(w, (K, 1))
    # exit_distance is the far plane's distance; a ray that misses the box runs outside it (τ = 0)
    t_exit = exit_distance(lo, hi, a, ww)
    f = np.arange(segments + 1) / segments
    s = t_exit[:, None] * f[None, :]                                             # (R, S + 1)
    p0 = (a[:, None, :] + s[:, :-1, None] * ww[:, None, :]).reshape(-1, 3)
    p1 = (a[:, None, :] + s[:, 1:, None] * ww[:, None, :]).reshape(-1, 3)
    dtau = optical_depth_pairs(p0, p1, kappa).reshape(len(a), segments)
    cum = np.concatenate([np.zeros((len(a), 1)), np.cumsum(dtau, axis=1)], axis=1)
    T = np.exp(-cum)
    lost = T[:, :-1] - T[:, 1:]
    mid = 0.5 * (s[:, :-1] + s[:, 1:])
    total = 1.0 - T[:, -1]
    depth = np.where(total > 1e-9, (mid * lost).sum(axis=1) / np.maximum(total, 1e-30), t_exit)
    return ShadowMaps(tau=cum[:, -1].reshape(K, size, size), depth=depth.reshape(K, size, size))


def sample_maps(maps: ShadowMaps, k: np.ndarray, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(τ_∞, d̄) of source(s) ``k`` at texture coordinates ``uv`` (..., 2), bilinear between texel centres with
    the edges clamped: what GL_LINEAR with CLAMP_TO_EDGE gives the shader."""
    n = maps.size
    x = np.clip(uv[..., 0] * n - 0.5, 0.0, n - 1.0)
    y = np.clip(uv[..., 1] * n - 0.5, 0.0, n - 1.0)
    i0 = np.minimum(np.floor(x).astype(int), n - 2) if n > 1 else np.zeros_like(x, int)
    j0 = np.minimum(np.floor(y).astype(int), n - 2) if n > 1 else np.zeros_like(y, int)
    ax, ay = x - i0, y - j0
    k = np.broadcast_to(k, x.shape)
    out = []
    for a in (maps.tau, maps.depth):
        v00, v10 = a[k, j0, i0], a[k, j0, i0 + 1]
        v01, v11 = a[k, j0 + 1, i0], a[k, j0 + 1, i0 + 1]
        out.append((1 - ay) * ((1 - ax) * v00 + ax * v10) + ay * ((1 - ax) * v01 + ax * v11))
    return out[0], out[1]


def _window(xk: np.ndarray, eye: np.ndarray, d: np.ndarray, T: float):
    """A source's frame of the pixel rays (Eq. 7) and the table's window in θ = atan(u / v): (rel, t0, v, u_a,
    θ_a, θ_b), u_a = max(u_eye, −T) the window's start."""
    rel = xk - eye
    t0 = d @ rel
    v = np.maximum(np.linalg.norm(np.cross(d, rel), axis=-1), 1e-7)
    ua = np.maximum(-t0, -T)
    return rel, t0, v, ua, np.arctan2(ua, v), np.arctan2(T, v)


def mean_visibility(maps: ShadowMaps, table: GlowTable, positions: np.ndarray, eye: np.ndarray, dirs: np.ndarray,
                    nodes: int = NODES, pieces: int = PIECES) -> np.ndarray:
    """(K, ...) V̄ of every source along every pixel ray ``dirs`` (..., 3) from ``eye`` over ``table``'s window
    |u| ≤ T, at the quantiles of its single-scattering glow (the formula in the module docstring); 1 where the
    window is empty or the ray passes beyond T."""
    from fastpath.paper.glow_table import bilinear
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    eye = np.asarray(eye, dtype=np.float64)
    d = np.asarray(dirs, dtype=np.float64)
    T = table.T
    sig = float(table.sigma_t[1])
    f = np.arange(pieces + 1) / pieces
    q = (np.arange(nodes) + 0.5) / nodes
    out = np.ones((len(positions),) + d.shape[:-1])
    for k, xk in enumerate(positions):
        rel, t0, v, ua, ta, tb = _window(xk, eye, d, T)
        th = ta[..., None] + (tb - ta)[..., None] * f                                   # (..., M + 1) breaks
        u = np.where(f == 1.0, T, v[..., None] * np.tan(th))
        G = np.exp(-sig * (u - ua[..., None])) * bilinear(table, u, v[..., None])[..., 1]
        G[..., -1] = 0.0
        G = np.minimum.accumulate(G, axis=-1)                                          # monotone, as the shader's
        g0 = G[..., :1]
        C = 1.0 - G / np.where(g0 > 0, g0, 1.0)                                        # the glow's CDF, 0 → 1
        # the piece i of each quantile: C_i ≤ q < C_{i+1}, then linear in θ within it
        i = np.clip((C[..., None, :] <= q[:, None]).sum(axis=-1) - 1, 0, pieces - 1)   # (..., N)
        c0 = np.take_along_axis(C, i, axis=-1)
        c1 = np.take_along_axis(C, i + 1, axis=-1)
        a = np.where(c1 > c0, (q - c0) / np.where(c1 > c0, c1 - c0, 1.0), 0.5)
        ths = np.take_along_axis(th, i, axis=-1) + a * (tb - ta)[..., None] / pieces
        x = (t0[..., None] + v[..., None] * np.tan(ths))[..., None] * d[..., None, :] - rel   # from the source
        r = np.linalg.norm(x, axis=-1)
        tau, dbar = sample_maps(maps, np.int64(k), octahedral_encode(x / np.maximum(r, 1e-30)[..., None]))
        vis = np.where(r < dbar, 1.0, np.exp(-tau)).mean(axis=-1)
        out[k] = np.where((g0[..., 0] > 0) & (tb > ta) & (v < T), vis, 1.0)
    return out


def _integrand(air: AirOptics, theta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The table's integrand at θ in the green channel: σ_s p(−sin θ) e^{−σ_t v (sec θ + tan θ)} (as in
    :func:`fastpath.paper.glow_table.build_table`)."""
    sp = air.scattering_phase(-np.sin(theta))[..., 1]
    return sp * np.exp(-float(air.sigma_t[1]) * v * (1.0 / np.cos(theta) + np.tan(theta)))


def exact_mean_visibility(positions: np.ndarray, eye: np.ndarray, dirs: np.ndarray, T: float, air: AirOptics,
                          optical_depth_pairs, kappa: float, nodes: int = 256) -> np.ndarray:
    """(K, ...) the same mean with the exact transmittance e^{−τ(x_k → x)} at ``nodes`` Gauss–Legendre nodes (no
    map, no step): what the maps and the midpoints approximate, for tests and studies."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    eye = np.asarray(eye, dtype=np.float64)
    d = np.asarray(dirs, dtype=np.float64)
    xg, wg = np.polynomial.legendre.leggauss(nodes)
    out = np.ones((len(positions),) + d.shape[:-1])
    for k, xk in enumerate(positions):
        rel, t0, v, _, ta, tb = _window(xk, eye, d, T)
        th = 0.5 * (ta + tb)[..., None] + 0.5 * (tb - ta)[..., None] * xg
        x = eye + (t0[..., None] + v[..., None] * np.tan(th))[..., None] * d[..., None, :]
        a = np.broadcast_to(xk, x.shape).reshape(-1, 3)
        tau = optical_depth_pairs(np.ascontiguousarray(a), np.ascontiguousarray(x.reshape(-1, 3)), kappa)
        w = wg * (tb - ta)[..., None] * _integrand(air, th, v[..., None])
        vis = np.exp(-tau.reshape(x.shape[:-1]))
        sw = w.sum(axis=-1)
        out[k] = np.where((sw > 0) & (tb > ta) & (v < T), (w * vis).sum(axis=-1) / np.maximum(sw, 1e-300), 1.0)
    return out


def solid_angle_shadowed(maps: ShadowMaps) -> np.ndarray:
    """(K,) ∫ (1 − e^{−τ_∞(ω)}) dω over each map (sr), with the octahedral texels' solid angles: the map's own
    Ω_k (for checks against :func:`fastpath.beyond.cloud_diffusion.captured_solid_angle`)."""
    n = maps.size
    # each texel's solid angle: the area of its image on the sphere, from 4 × 4 sub-texels
    m = 4 * n
    c = (np.arange(m) + 0.5) / m
    u, v = np.meshgrid(c, c)
    h = 0.5 / m
    wx = octahedral_decode(np.stack([u + h, v], axis=-1)) - octahedral_decode(np.stack([u - h, v], axis=-1))
    wy = octahedral_decode(np.stack([u, v + h], axis=-1)) - octahedral_decode(np.stack([u, v - h], axis=-1))
    dA = np.linalg.norm(np.cross(wx, wy), axis=-1)
    om = (dA * (4 * math.pi / dA.sum())).reshape(n, 4, n, 4).sum(axis=(1, 3))
    return ((1.0 - np.exp(-maps.tau)) * om[None]).sum(axis=(1, 2))
