"""The cloud's multiple scattering by diffusion on a grid, and the light it sends into the air (beyond the paper).

Stam, "Multiple scattering as a diffusion process", Eurographics Rendering
Workshop 1995, for clouds; the P1 / diffusion equations of Ishimaru, *Wave
Propagation and Scattering in Random Media* (1978), ch. 9. The light that has
scattered at least once has the fluence φ_d(x) (W km⁻²), the solution of

    −∇·(D ∇φ_d) + σ_a φ_d = Q₀ − ∇·(3 D Q₁),     D = 1 / (3 σ_tr),  σ_tr = σ_a + σ_s (1 − g),

with the sources of the reduced (never scattered) light of the point
sources, the sun and the sky, whose fluence is φ_ri and whose flux is F_ri:

    Q₀ = σ_s φ_ri,    Q₁ = g σ_s F_ri                       (W km⁻³; Q₁ a vector),

and at the cloud's surface the Marshak condition φ_d = 0 at the extrapolated
distance 2D outside it (index-matched: no Fresnel). Two uses:

* **The cloud's look** (``eye_emission``): every leaf metaball j adds the
  radiance that this light scatters toward the eye,

      S_j^ms(λ) = ω_c(λ) φ_d(x_j, λ) / (4π)                  W km⁻² sr⁻¹,

  to the paper's single-scattering S_j (Eq. 9): orders ≥ 2, isotropic, x_j a
  mean free path below the metaball's surface toward the eye
  (:func:`emission_points`; the Eddington–Barbier depth; ``look = "surface"``).
  The default ``look = "exitant"`` takes instead the diffusion's own radiance
  leaving the cloud, L(μ) = j (1 + 3μ/2) / 2π from the outgoing flux j of the
  leaf's open faces (:func:`exitant_look`), so the look shows the power the
  solve lets out: right in total, not in where it leaves (against the hybrid
  reference, :mod:`groundtruth.estimators.light_tracing`, on tiny without air:
  ``results/ms-study/tiny-cloud-only-hybrid``). The billboards
  composite it as they do S_j (:mod:`fastpath.paper.cloud_view`).
* **The air lit by the cloud** (``air_sources``): the power leaving through
  the cloud's boundary faces (:func:`escaping_faces`) becomes a few virtual
  point sources in the air (:func:`virtual_sources`: a median cut on the
  faces' power, so they sit where the light leaves, half a cell outside),
  drawn by the glow's one table like the channel's, each with its faces'
  exitant profile (``air_profile``; the diffusion's radiance into the
  half-space outside, :func:`fastpath.paper.glow.exitant_profile_factor`) and no
  visibility of its own to the eye (it is outside the cloud: the split at
  the cloud's depth takes the cloud in front of its air). Each channel
  source's glow then keeps the light that the cloud does not capture
  (:func:`captured_solid_angle`): its single scattering through the cloud's
  shadow from the source (:mod:`fastpath.beyond.source_shadow`), its higher orders
  through that shadow spread over the directions their light came from
  (``higher_orders``, :func:`fastpath.beyond.source_shadow.diffuse_shadow_maps`;
  its mean over directions is the share 1 − Ω_k/4π that the isotropic
  variant applies everywhere). The paper's glow lets every source light
  the air as if there were no cloud. Only the channel's light goes this way:
  the sunlight's higher orders in the air are the sky pass's
  (:mod:`fastpath.beyond.sky_transport`), which knows no cloud either, so under a sun
  the sun and the sky feed the cloud's look alone (a second solve; with the
  sunlight's higher orders, the sunlit air's light of :mod:`fastpath.beyond.air_light`
  in place of the sky's).

It reuses the paper's machinery: φ_ri at each leaf is Eq. (9)'s I_k e^{−τ_kj −
σ r} / r² with the cut's optical depths τ_kj (Eqs. 10, 12); what is new is a
sparse linear solve (SciPy's conjugate gradients, its matrix built once per
cloud), once per lighting: a later frame under the same lightning only looks
φ_d up. Three facts of the discretisation:

* **The deposit.** A metaball a few mean free paths thick takes most of a
  beam's power in its first mean free path, so σ_s φ_ri at its centre (the
  paper's sample point) is far below the power it scatters. Each leaf takes
  the mean of φ_ri over a chord h (the lattice step) along the beam centred on
  c_j, the exact mean for a locally uniform medium (:func:`mean_chord_factor`),
  with the chord's front reaching back through the metaball's fringe where
  the leaf has an empty face toward the source (:func:`leaf_reach`); a source
  inside a leaf's voxel gives it Ω ≤ 4π. Even so the lattice misses part of
  the fringe, so each source's deposits are scaled to
  the power the cloud takes from it, I_k Ω_k, Ω_k = ∫ (1 − e^{−τ_∞}) dω on 1024
  directions of the transmittance kernel.
* **The grid.** Cells are ``coarsen``³ lattice voxels over the lattice grown
  by the metaballs' reach; a cell's σ_t is κ times the mean of ρ_c at its
  lattice points (``density = "sampled"``); a cell whose optical size σ_t h is
  below ``min_optical_size`` is outside the cloud (the light streams there).
* **Checks** (tests/fastpath/beyond/test_cloud_diffusion.py): the closed form of a
  point source in an unbounded homogeneous medium, φ = P e^{−r/L} / (4π D r),
  L = √(D/σ_a) (the error falls with the distance from the source's cell); the
  solve against SciPy's sparse LU (:func:`solve_oracle`); absorbed plus
  escaping power equal to the sources' (1e-8); the deposits' telescoping sum
  along a beam; Ω of a ball in closed form; the deposits equal to I_k Ω_k.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.ndimage import map_coordinates

from scene.atmosphere import exit_distance
from scene.field import WYVILL_VOLUME_FACTOR, LatticeField
from scene.settings import DiffusionSettings

INV_4PI = 1.0 / (4.0 * math.pi)


@dataclass(frozen=True)
class DiffusionGrid:
    """The cell-centred grid of the diffusion equation over a cloud, and its matrices.

    Cell (i, j, k) has its centre at ``origin + (i + ½, j + ½, k + ½) h``;
    index 0 and the last index along each axis are a ring of outside cells
    (the Marshak condition's neighbours).
    """

    sigma_t: np.ndarray
    """(nx, ny, nz) cell-mean extinction σ_t, km⁻¹ (channel-independent: κ ρ̄)."""
    inside: np.ndarray
    """(nx, ny, nz) bool: the cells that are unknowns of the solve."""
    origin: np.ndarray
    """Lower corner of cell (0, 0, 0), km."""
    h: np.ndarray
    """(3,) cell edges, km."""
    albedo: np.ndarray
    """(3,) ω_c per channel."""
    g: float
    """HG asymmetry of the cloud."""
    coarsen: int
    """Lattice cells per grid cell and axis."""
    offset: int = 1
    """Grid cells before lattice voxel 0 along each axis (the outside ring and the fringe)."""

    @cached_property
    def unknowns(self) -> np.ndarray:
        """(nx, ny, nz) int: the unknown's number of each inside cell, −1 outside."""
        idx = np.full(self.inside.shape, -1, dtype=np.int64)
        idx[self.inside] = np.arange(int(self.inside.sum()))
        return idx

    def coefficients(self, channel: int) -> tuple[np.ndarray, np.ndarray]:
        """(σ_a, D) per cell for one channel, km⁻¹ and km (D = 0 outside)."""
        w = float(self.albedo[channel])
        sa = (1.0 - w) * self.sigma_t
        tr = sa + w * (1.0 - self.g) * self.sigma_t
        D = np.where(self.inside, 1.0 / (3.0 * np.maximum(tr, 1e-30)), 0.0)
        return sa, D

    def matrix(self, channel: int) -> sp.csr_matrix:
        """The SPD matrix A of A φ = b over the inside cells (km⁻¹): σ_a + Σ_faces G_f / h."""
        return self._matrices[self._channel_key(channel)]

    def _channel_key(self, channel: int) -> float:
        return float(self.albedo[channel])

    @cached_property
    def _matrices(self) -> dict:
        return {self._channel_key(c): self._assemble(c) for c in range(3)}

    def face_conductances(self, D: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For the faces between cells n and n+1 along ``axis``: G/h (km⁻¹) and the two sides' inside masks.

        Inside–inside: the harmonic mean of D over h, divided by h; inside–outside:
        D / (h/2 + 2D) / h, the flux to φ = 0 at the extrapolated distance 2D beyond the face.
        """
        h = float(self.h[axis])
        n = D.shape[axis]
        a = np.take(D, range(0, n - 1), axis=axis)
        b = np.take(D, range(1, n), axis=axis)
        ia = np.take(self.inside, range(0, n - 1), axis=axis)
        ib = np.take(self.inside, range(1, n), axis=axis)
        both = ia & ib
        G = np.zeros_like(a)
        G[both] = 2.0 * a[both] * b[both] / (a[both] + b[both]) / h
        oa = ia & ~ib
        G[oa] = a[oa] / (0.5 * h + 2.0 * a[oa])
        ob = ib & ~ia
        G[ob] = b[ob] / (0.5 * h + 2.0 * b[ob])
        return G / h, ia, ib

    def _assemble(self, channel: int) -> sp.csr_matrix:
        sa, D = self.coefficients(channel)
        num = self.unknowns
        N = int(self.inside.sum())
        diag = sa[self.inside].astype(np.float64).copy()
        rows, cols, vals = [], [], []
        for axis in range(3):
            G, ia, ib = self.face_conductances(D, axis)
            n = D.shape[axis]
            na = np.take(num, range(0, n - 1), axis=axis)
            nb = np.take(num, range(1, n), axis=axis)
            face = G > 0
            np.add.at(diag, na[face & ia], G[face & ia])
            np.add.at(diag, nb[face & ib], G[face & ib])
            both = face & ia & ib
            rows += [na[both], nb[both]]
            cols += [nb[both], na[both]]
            vals += [-G[both], -G[both]]
        rows = np.concatenate(rows + [np.arange(N)])
        cols = np.concatenate(cols + [np.arange(N)])
        vals = np.concatenate(vals + [diag])
        return sp.csr_matrix((vals, (rows, cols)), shape=(N, N))

    def cell_of_lattice(self, lattice_index: np.ndarray) -> np.ndarray:
        """(M, 3) grid cell of (M, 3) lattice voxel coordinates."""
        return np.asarray(lattice_index) // self.coarsen + self.offset

    def right_hand_side(self, channel: int, q0: np.ndarray, q1: np.ndarray | None) -> np.ndarray:
        """b over the inside cells: Q₀ − ∇·(3 D Q₁) (W km⁻³), Q₀ (nx, ny, nz), Q₁ (3, nx, ny, nz) or None.

        The divergence is the net outflow of 3 D Q₁ through each cell's faces
        (each face takes the mean of its inside sides; a boundary face its inside
        side's: forward-scattered light carried out of the cloud).
        """
        b = q0.astype(np.float64).copy()
        if q1 is not None:
            _, D = self.coefficients(channel)
            for axis in range(3):
                J = 3.0 * D * q1[axis]                     # W km⁻², along +axis
                n = J.shape[axis]
                ja, jb = np.take(J, range(0, n - 1), axis=axis), np.take(J, range(1, n), axis=axis)
                ia = np.take(self.inside, range(0, n - 1), axis=axis)
                ib = np.take(self.inside, range(1, n), axis=axis)
                w = ia.astype(np.float64) + ib
                Jf = np.divide(ja * ia + jb * ib, w, out=np.zeros_like(ja), where=w > 0)
                div = np.zeros_like(J)
                sl_lo = [slice(None)] * 3
                sl_hi = [slice(None)] * 3
                sl_lo[axis] = slice(0, n - 1)
                sl_hi[axis] = slice(1, n)
                div[tuple(sl_lo)] += Jf
                div[tuple(sl_hi)] -= Jf
                b -= div / float(self.h[axis])
        return b[self.inside]


def build_grid(field: LatticeField, kappa: float, albedo, g: float, settings: DiffusionSettings) -> DiffusionGrid:
    """The diffusion grid of a metaball field: cells of ``coarsen``³ lattice voxels over the lattice grown by
    the metaballs' reach (their fringe holds density but no centre), and a ring of outside cells.

    A cell's σ_t is κ times the mean of ρ_c at the lattice points it holds (``settings.density ==
    "sampled"``), or the mass Σ q W R³ of the metaballs centred in it over its volume (``"lumped"``: the
    cloud's mass exactly, but none of it in the fringe).
    """
    c = settings.coarsen
    h = np.asarray(field.spacing, dtype=np.float64) * c
    pad = int(np.ceil(float(np.max(field.reach)) / c))          # cells of fringe beyond the lattice
    shape = np.array(field.q.shape)
    n = -(-shape // c) + 2 * pad
    origin = np.asarray(field.origin, dtype=np.float64) - pad * h
    if settings.density == "lumped":
        qpad = np.zeros((n - 2 * pad) * c, dtype=np.float64)
        qpad[:shape[0], :shape[1], :shape[2]] = field.q
        m = qpad.reshape(n[0] - 2 * pad, c, n[1] - 2 * pad, c, n[2] - 2 * pad, c).sum(axis=(1, 3, 5))
        rho = np.pad(m * WYVILL_VOLUME_FACTOR * field.radius ** 3 / float(np.prod(h)), pad)
    else:
        lat = n * c
        axes = [origin[a] + (np.arange(lat[a]) + 0.5) * field.spacing[a] for a in range(3)]
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
        rho = field.density(pts).reshape(n[0], c, n[1], c, n[2], c).mean(axis=(1, 3, 5))
    sigma_t = np.pad(kappa * rho, 1)
    inside = sigma_t * float(np.min(h)) >= max(settings.min_optical_size, 1e-12)
    inside[[0, -1], :, :] = inside[:, [0, -1], :] = inside[:, :, [0, -1]] = False
    return DiffusionGrid(sigma_t=sigma_t, inside=inside, origin=origin - h, h=h,
                         albedo=np.asarray(albedo, dtype=np.float64), g=float(g), coarsen=c, offset=pad + 1)


def mean_chord_factor(tau: np.ndarray, x: np.ndarray, reach: np.ndarray | None = None) -> np.ndarray:
    """⟨e^{−τ'}⟩ / e^{−τ} over a chord of optical length x centred where the optical depth is τ,
    (e^{min(r, τ)} − e^{−x/2}) / x (→ 1 as x → 0): the chord's front reaches back an optical depth r
    (``reach``; x/2 when None), and no further than the source (τ)."""
    tau = np.asarray(tau, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    half = 0.5 * x
    front = np.minimum(half if reach is None else np.maximum(np.asarray(reach, dtype=np.float64), half), tau)
    small = x < 1e-6
    return np.where(small, 1.0, (np.exp(front) - np.exp(-half)) / np.where(small, 1.0, x))


@dataclass
class DiffusionSolution:
    """φ_d on the grid and how the solve went."""

    phi: np.ndarray
    """(3, nx, ny, nz) fluence of scattered light, W km⁻² (0 outside)."""
    iterations: list[int]
    """Conjugate-gradient iterations per channel."""
    residual: list[float]
    """Relative residual ‖b − Aφ‖ / ‖b‖ per channel."""
    q1: np.ndarray | None = None
    """(3, 3, nx, ny, nz) the first-moment source Q₁ [channel, axis], W km⁻³ (None without it)."""
    virtual: tuple | None = None
    """(positions, intensities, outward normals) of :func:`virtual_sources`, once made."""
    captured: np.ndarray | None = None
    """(K,) :func:`captured_solid_angle` of each point source (sr), once measured."""
    shadow_maps: object | None = None
    """The point sources' :class:`fastpath.beyond.source_shadow.ShadowMaps`, once made (``direct_shadow``)."""
    diffuse_maps: object | None = None
    """Their :func:`fastpath.beyond.source_shadow.diffuse_shadow_maps`, once made (``higher_orders``)."""
    ghosted: np.ndarray | None = None
    """``phi`` with :func:`with_ghosts`' surface cells, made by the first :func:`sample` (a frame's lookup)."""
    faces: list | None = None
    """:func:`face_fluxes`, made by the first :func:`exitant_look` (they do not depend on the eye)."""


def splat_sources(grid: DiffusionGrid, cells: np.ndarray, q0: np.ndarray, q1: np.ndarray | None,
                  cell_volume_fraction: float) -> tuple[np.ndarray, np.ndarray | None]:
    """Sum per-leaf sources into grid cells: (M, 3) Q₀ → (3, nx, ny, nz); (M, 3, 3) Q₁ [leaf, channel, axis] →
    (3, 3, nx, ny, nz) [channel, axis]; each leaf weighs its voxel's share of the cell's volume."""
    shape = grid.sigma_t.shape
    flat = np.ravel_multi_index(tuple(np.asarray(cells).T), shape)
    size = int(np.prod(shape))
    Q0 = np.stack([np.bincount(flat, weights=q0[:, ch], minlength=size).reshape(shape)
                   for ch in range(3)]) * cell_volume_fraction
    Q1 = None
    if q1 is not None:
        Q1 = np.stack([np.stack([np.bincount(flat, weights=q1[:, ch, ax], minlength=size).reshape(shape)
                                 for ax in range(3)]) for ch in range(3)]) * cell_volume_fraction
    return Q0, Q1


def solve(grid: DiffusionGrid, Q0: np.ndarray, Q1: np.ndarray | None, rtol: float = 1e-6) -> DiffusionSolution:
    """φ_d per channel by Jacobi-preconditioned conjugate gradients (A is SPD)."""
    phi = np.zeros_like(Q0, dtype=np.float64)
    its, res = [], []
    for ch in range(3):
        A = grid.matrix(ch)
        b = grid.right_hand_side(ch, Q0[ch], None if Q1 is None else Q1[ch])
        if A.shape[0] == 0 or not np.any(b):
            its.append(0)
            res.append(0.0)
            continue
        M = sp.diags(1.0 / A.diagonal())
        count = [0]

        def cb(_):
            count[0] += 1
        x, info = spla.cg(A, b, rtol=rtol, atol=0.0, M=M, maxiter=20000, callback=cb)
        if info != 0:
            raise RuntimeError(f"diffusion solve: conjugate gradients did not reach rtol {rtol} in {count[0]} "
                               "iterations")
        phi[ch][grid.inside] = x
        its.append(count[0])
        res.append(float(np.linalg.norm(b - A @ x) / np.linalg.norm(b)))
    return DiffusionSolution(phi=phi, iterations=its, residual=res)


def with_ghosts(grid: DiffusionGrid, phi: np.ndarray) -> np.ndarray:
    """φ_d with every outside cell next to the cloud set to the linear extrapolation toward 0 at 2D past the
    face, φ_in (2D − h/2) / (2D + h/2) ≥ 0, averaged over its inside neighbours (for trilinear lookups
    near the surface)."""
    out = phi.copy()
    for ch in range(3):
        _, D = grid.coefficients(ch)
        acc = np.zeros(grid.inside.shape)
        cnt = np.zeros(grid.inside.shape)
        for axis in range(3):
            hh = 0.5 * float(grid.h[axis])
            ext = np.where(grid.inside, phi[ch] * np.maximum(2 * D - hh, 0.0) / (2 * D + hh + 1e-30), 0.0)
            for shift in (1, -1):
                acc += np.roll(ext, shift, axis=axis)
                cnt += np.roll(grid.inside, shift, axis=axis)
        ghost = ~grid.inside & (cnt > 0)
        out[ch][ghost] = acc[ghost] / cnt[ghost]
    return out


def sample(grid: DiffusionGrid, phi: np.ndarray, points: np.ndarray, ghosted: np.ndarray | None = None
           ) -> np.ndarray:
    """(M, 3) φ_d at (M, 3) points in km by trilinear interpolation (ghost cells at the surface; ``ghosted``:
    :func:`with_ghosts` of ``phi``, made here when None)."""
    ph = with_ghosts(grid, phi) if ghosted is None else ghosted
    coord = ((np.asarray(points, dtype=np.float64) - grid.origin) / grid.h - 0.5).T
    return np.stack([map_coordinates(ph[ch], coord, order=1, mode="constant", cval=0.0) for ch in range(3)], axis=1)


def leaf_reach(field: LatticeField, kappa: float, centres: np.ndarray, lattice_index: np.ndarray,
               samples: int = 8) -> np.ndarray:
    """(M, 6) per leaf and face (+x, −x, +y, −y, +z, −z): the optical depth from its centre out through that
    face to R + h/2 where the face's lattice neighbour is empty, else 0. That is the metaball's fringe
    beyond the last centres, which takes a beam's power first and holds no leaf of its own
    (:func:`beam_reach`). Midpoint rule on ρ_c."""
    h = float(np.min(field.spacing))
    reach = np.zeros((len(centres), 6))
    occ = np.pad(field.q > 0, 1)
    idx = np.asarray(lattice_index) + 1
    L = field.radius + 0.5 * h
    t = (np.arange(samples) + 0.5) / samples * L
    for axis in range(3):
        for k, sign in enumerate((1, -1)):
            nb = idx.copy()
            nb[:, axis] += sign
            open_ = ~occ[nb[:, 0], nb[:, 1], nb[:, 2]]
            if not np.any(open_):
                continue
            e = np.zeros(3)
            e[axis] = sign
            pts = centres[open_][:, None, :] + t[None, :, None] * e[None, None, :]
            reach[open_, 2 * axis + k] = kappa * field.density(pts).sum(axis=1) * L / samples
    return reach


def _face_depths(face_reach: np.ndarray, u: np.ndarray, min_cos: float) -> np.ndarray:
    """(3, M) per axis: the reach of the face a beam of direction u enters through, over |u_a| (≥ ``min_cos``)."""
    u = np.asarray(u, dtype=np.float64)
    face = 2 * np.arange(3)[:, None] + (u.T >= 0)               # u_a < 0: the beam comes in through the + face
    r = np.take_along_axis(face_reach, face.T.astype(np.int64), axis=1).T
    return r / np.maximum(np.abs(u.T), min_cos)


def beam_reach(face_reach: np.ndarray, u: np.ndarray, min_cos: float = 0.2) -> np.ndarray:
    """The optical depth a beam of direction u (source → leaf) crosses in a leaf's fringe before its centre:
    over the faces on the source's side, the face's reach over |u · n| (|u · n| ≥ ``min_cos``), the
    largest; 0 for a leaf with no open face toward the source."""
    return np.max(_face_depths(face_reach, u, min_cos), axis=0)


def node_means(tree, leaf_values: np.ndarray) -> list[np.ndarray]:
    """The mean over its leaves of a per-leaf value, per node of every level."""
    v = np.asarray(leaf_values, dtype=np.float64)
    den = lambda lv: lv.count.reshape((-1,) + (1,) * (v.ndim - 1))  # noqa: E731
    return [np.add.reduceat(v, lv.start, axis=0) / den(lv) if len(lv) else np.zeros((0,) + v.shape[1:])
            for lv in tree.levels]


def fibonacci_directions(n: int) -> np.ndarray:
    """(n, 3) unit vectors spread evenly over the sphere (the Fibonacci lattice), each standing for 4π/n sr."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = math.pi * (1.0 + math.sqrt(5.0)) * i
    s = np.sqrt(1.0 - z * z)
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def captured_solid_angle(positions: np.ndarray, bounds: tuple[np.ndarray, np.ndarray], optical_depth_pairs,
                         kappa: float, n_directions: int = 1024) -> np.ndarray:
    """(K,) ∫ (1 − e^{−τ_∞(ω)}) dω per source (sr): the share of an isotropic source's beam that the cloud
    takes (τ_∞ the cloud's optical depth from the source to infinity along ω), on ``n_directions``
    Fibonacci directions with the transmittance kernel's ``optical_depth_pairs(a, b, κ)``."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    if len(positions) == 0:
        return np.zeros(0)
    lo, hi = (np.asarray(b, dtype=np.float64) for b in bounds)
    w = fibonacci_directions(n_directions)
    a = np.repeat(positions, n_directions, axis=0)
    ww = np.tile(w, (len(positions), 1))
    # exit_distance is the far plane's distance; a ray that misses the box then runs outside it (τ = 0)
    t = exit_distance(lo, hi, a, ww)
    tau = optical_depth_pairs(a, a + t[:, None] * ww, kappa).reshape(len(positions), n_directions)
    return 4 * math.pi * np.mean(1.0 - np.exp(-tau), axis=1)


def reduced_light(tree, inc, chords: list[np.ndarray], face_reaches: list[np.ndarray],
                  sigma_sums: list[np.ndarray] | None = None, captured: np.ndarray | None = None,
                  sources=None, sigma_air: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per leaf, the chord-mean fluence ⟨φ_ri⟩ (M, 3), W km⁻², and flux ⟨F_ri⟩ (M, 3 channels, 3 axes) of the
    point sources' reduced light, from the cut's :class:`fastpath.paper.cloud_light.IncidentLight` (Eq. 9 without
    the phase; children take their node's values, as in the gather). ``chords``: x of
    :func:`mean_chord_factor` per node, ``face_reaches`` (N, 6) per node (:func:`node_means` of the leaves'
    σ_t h and of :func:`leaf_reach`), for :func:`beam_reach`.

    With ``captured`` (K,) (:func:`captured_solid_angle`) and ``sources`` (positions, intensities), each
    source's deposits are scaled so that the power they take from its beam, Σ_pairs ⟨φ_ri⟩ V Σ_node σ_t
    (``sigma_sums``: per node, the sum over its leaves of σ_t; V the voxel's volume), equals
    I_k ∫ (1 − e^{−τ_∞}) dω (the air's extinction and buildup divided out of both, in the green channel): the
    lattice samples miss part of the metaballs' fringe beyond their outermost centres, where a beam deposits
    first.
    """
    M = len(tree.leaves)
    xs = np.empty(len(inc.level))
    fr = np.empty((len(inc.level), 6))
    for l in range(len(tree.levels)):
        sel = inc.level == l
        xs[sel] = chords[l][inc.node[sel]]
        fr[sel] = face_reaches[l][inc.node[sel]]
    rs = beam_reach(fr, inc.direction)
    f = np.exp(-inc.tau.astype(np.float64)) * mean_chord_factor(inc.tau, xs, rs)
    # A source inside a node: the node takes the beam's power over all 4π, not the solid angle that the
    # gather's floor r² ≥ R²/3 leaves it. Ω = h²/r² (h the lattice step) is capped at 4π instead:
    # E' = I / max(r², h²/4π) = E r_f² / max(r², h²/4π), r_f² = R²/3 where the floor acted.
    rf2 = np.array([lv.radius ** 2 / 3.0 for lv in tree.levels])[inc.level]
    r2 = inc.floored.astype(np.float64) * rf2
    floor = float(np.min(tree.spacing)) ** 2 / (4 * math.pi)
    f = f * np.where(inc.floored < 1.0, rf2 / np.maximum(r2, floor), 1.0)
    if captured is not None:
        # the gather's E = I e^{−σ_air r_f} / r_f², r_f² = max(r², R²/3): the air divided out (green)
        d = inc.centres.astype(np.float64) - np.asarray(sources.position, dtype=np.float64)[inc.source]
        rf = np.where(inc.floored < 1.0, np.sqrt(rf2), np.sqrt(np.einsum("ij,ij->i", d, d)))
        # (and the air's buildup, which adds to the power the cloud takes what the air scatters on the way)
        e0 = inc.irradiance[:, 1].astype(np.float64) * np.exp(float(sigma_air[1]) * rf) / inc.buildup[:, 1]
        ss = np.empty(len(inc.level))
        for l in range(len(tree.levels)):
            sel = inc.level == l
            ss[sel] = sigma_sums[l][inc.node[sel]]
        took = np.bincount(inc.source, weights=e0 * f * ss * float(np.prod(tree.spacing)),
                           minlength=len(captured))
        want = captured * np.asarray(sources.intensity, dtype=np.float64)[:, 1]
        f = f * np.divide(want, took, out=np.ones_like(want), where=took > 0)[inc.source]
    val = inc.irradiance.astype(np.float64) * f[:, None]                      # (N, 3)
    phi = np.zeros((M, 3))
    flux = np.zeros((M, 3, 3))
    bounds = np.searchsorted(inc.level, np.arange(len(tree.levels) + 1))
    u = inc.direction.astype(np.float64)
    for l in range(len(tree.levels)):
        a, b = bounds[l], bounds[l + 1]
        if a == b:
            continue
        lv = tree.levels[l]
        n_l = len(lv)
        node = inc.node[a:b]
        acc = np.stack([np.bincount(node, weights=val[a:b, c], minlength=n_l) for c in range(3)], axis=1)
        accf = np.stack([np.stack([np.bincount(node, weights=val[a:b, c] * u[a:b, k], minlength=n_l)
                                   for k in range(3)], axis=1) for c in range(3)], axis=1)
        phi += acc if l == 0 else np.repeat(acc, lv.count, axis=0)
        flux += accf if l == 0 else np.repeat(accf, lv.count, axis=0)
    return phi, flux


def leaf_sources(storm, sigma_leaf: np.ndarray, phi_ri: np.ndarray, flux_ri: np.ndarray,
                 first_moment: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """Per leaf Q₀ = ω σ_t ⟨φ_ri⟩ (M, 3) and Q₁ = g ω σ_t ⟨F_ri⟩ (M, 3, 3) (None without ``first_moment``),
    W km⁻³."""
    w = np.asarray(storm.cloud.albedo, dtype=np.float64)
    s = np.asarray(sigma_leaf, dtype=np.float64)
    q0 = w[None, :] * s[:, None] * phi_ri
    q1 = float(storm.cloud.g) * w[None, :, None] * s[:, None, None] * flux_ri if first_moment else None
    return q0, q1


def emission_points(centres: np.ndarray, eye: np.ndarray, face_reach: np.ndarray, radius: float, h: float,
                    depth: float = 1.0, min_cos: float = 0.2) -> np.ndarray:
    """Where each leaf's S_j^ms is taken: the point toward the eye at optical depth ``depth`` below the
    metaball's surface (its fringe on an open face toward the eye), the centre for a leaf with none.

    A source function J linear in optical depth leaves a surface as the radiance J(τ = μ) (the
    Eddington–Barbier relation); the leaf's centre lies a whole fringe (several mean free paths) deeper,
    where the diffusion's φ_d is higher than what the surface shows."""
    c = np.asarray(centres, dtype=np.float64)
    e = np.asarray(eye, dtype=np.float64)[None, :] - c
    e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-12)
    fringe = radius + 0.5 * h
    # the light leaves toward the eye: the fringe a beam of direction −e would enter through
    depth_e = _face_depths(face_reach, -e, min_cos)
    k = np.argmax(depth_e, axis=0)[None, :]
    tau_e = np.take_along_axis(depth_e, k, axis=0)[0]
    shift = np.clip((tau_e - depth) / np.maximum(tau_e, 1e-12), 0.0, 1.0) * fringe  # at most the fringe
    return c + shift[:, None] * e


def solve_cloud(grid: DiffusionGrid, tree, storm, settings: DiffusionSettings, sigma_leaf: np.ndarray,
                phi_ri: np.ndarray, flux_ri: np.ndarray) -> DiffusionSolution:
    """φ_d from the leaves' reduced light (:func:`leaf_sources`, summed into the grid's cells)."""
    q0, q1 = leaf_sources(storm, sigma_leaf, phi_ri, flux_ri, settings.first_moment)
    cells = grid.cell_of_lattice(tree.leaves.index)
    Q0, Q1 = splat_sources(grid, cells, q0, q1, 1.0 / grid.coarsen ** 3)
    sol = solve(grid, Q0, Q1, settings.rtol)
    sol.q1 = Q1
    return sol


def emission(grid: DiffusionGrid, solution: DiffusionSolution, albedo, points: np.ndarray) -> np.ndarray:
    """S_j^ms = ω_c φ_d / 4π (M, 3), W km⁻² sr⁻¹, with φ_d taken at ``points`` (:func:`emission_points`, or the
    leaves' centres)."""
    if solution.ghosted is None:  # once per solve, not per frame
        solution.ghosted = with_ghosts(grid, solution.phi)
    return np.asarray(albedo, dtype=np.float64)[None, :] * sample(grid, solution.phi, points, solution.ghosted) * INV_4PI


def face_fluxes(grid: DiffusionGrid, solution: DiffusionSolution):
    """Per face orientation (0…5: +x, −x, +y, −y, +z, −z): the (nx, ny, nz) mask of the inside cells whose
    neighbour that way is outside, and (3, nx, ny, nz) the flux leaving through that face, W km⁻²: the
    Marshak flux D φ / (h/2 + 2D) plus the first moment's 3 D Q₁ · n (0 off the mask)."""
    out = []
    for axis in range(3):
        hh = 0.5 * float(grid.h[axis])
        for sign in (1, -1):
            mask = ~np.roll(grid.inside, -sign, axis=axis) & grid.inside
            j = np.zeros((3,) + grid.inside.shape)
            for ch in range(3):
                _, D = grid.coefficients(ch)
                jc = D * solution.phi[ch] / (hh + 2.0 * D)
                if solution.q1 is not None:
                    jc = jc + sign * 3.0 * D * solution.q1[ch, axis]
                j[ch] = np.where(mask, jc, 0.0)
            out.append((mask, j))
    return out


def escaping_faces(grid: DiffusionGrid, solution: DiffusionSolution
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The light leaving the cloud through each boundary face: (F, 3) face centres (km), (F,) the face's
    orientation (0…5: +x, −x, +y, −y, +z, −z) and (F, 3) power per channel (W), :func:`face_fluxes` times
    the face's area. Their sum is the power the discretised cloud does not absorb (tested)."""
    pos, power, side = [], [], []
    for f, (mask, j) in enumerate(face_fluxes(grid, solution)):
        axis, sign = f // 2, (1 if f % 2 == 0 else -1)
        idx = np.argwhere(mask)
        if len(idx) == 0:
            continue
        area = float(np.prod(np.delete(grid.h, axis)))
        c = grid.origin + (idx + 0.5) * grid.h
        c[:, axis] += sign * 0.5 * float(grid.h[axis])
        pos.append(c)
        power.append(j[:, idx[:, 0], idx[:, 1], idx[:, 2]].T * area)
        side.append(np.full(len(idx), f))
    if not pos:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64), np.zeros((0, 3))
    return np.concatenate(pos), np.concatenate(side), np.concatenate(power)


def exitant_radiance(j: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """The diffusion's radiance leaving a surface whose outgoing flux is j (W km⁻²) at cos θ = μ ≥ 0 to its
    normal: L = φ_s/4π + (3/4π) μ E_n with, by the Marshak condition (no light coming in), E_n = j and
    φ_s = 2j, so L = j (1 + 3μ/2) / 2π (W km⁻² sr⁻¹; its projected integral over the hemisphere is j)."""
    return np.asarray(j) * (1.0 + 1.5 * np.asarray(mu)) / (2.0 * np.pi)


def exitant_look(grid: DiffusionGrid, solution: DiffusionSolution, cells: np.ndarray, to_eye: np.ndarray,
                 fallback: np.ndarray) -> np.ndarray:
    """S_j^ms (M, 3), W km⁻² sr⁻¹, for leaves in grid ``cells`` (M, 3) seen along unit ``to_eye`` e (M, 3):
    the intensity the open faces of the leaf's cell send toward the eye, Σ_f A L_f(μ_f) μ_f over the faces
    with μ_f = n_f · e > 0 (:func:`exitant_radiance`), over the cell's projected area A Σ_i |e_i|: the
    radiance of its surface as the leaf's billboard shows it, the power of :func:`escaping_faces` with
    nothing added or lost. ``fallback`` (M, 3) where no open face looks at the eye (a leaf inside the
    cloud, or on its far side)."""
    acc = np.zeros((len(cells), 3))
    lit = np.zeros(len(cells), dtype=bool)
    ci = tuple(np.asarray(cells, dtype=np.int64).T)
    footprint = np.abs(to_eye).sum(axis=1)
    if solution.faces is None:  # once per solve, not per frame
        solution.faces = face_fluxes(grid, solution)
    for f, (mask, j) in enumerate(solution.faces):
        mu = to_eye @ FACE_NORMALS[f]
        take = mask[ci] & (mu > 0.0)
        if take.any():
            # a face where the first moment's flux points inward (light coming in) sends nothing out
            jf = np.maximum(j[(slice(None),) + ci][:, take].T, 0.0)
            acc[take] += exitant_radiance(jf, mu[take][:, None]) * (mu[take] / footprint[take])[:, None]
            lit |= take
    out = np.array(fallback, dtype=np.float64, copy=True)
    out[lit] = acc[lit]
    return out


FACE_NORMALS = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64)
"""Outward normals of the face orientations 0…5 of :func:`escaping_faces`."""


def virtual_sources(positions: np.ndarray, side: np.ndarray, power: np.ndarray, max_sources: int, cell: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """At most ``max_sources`` point sources (or one per face orientation present, if more) for the light
    leaving the cloud through the faces at ``positions`` (F, 3), of orientation ``side`` (F,) (0…5, outward
    :data:`FACE_NORMALS`) and power ``power`` (F, 3), W.

    Each orientation gets a share of the sources in proportion to its power (green; at least one), and its
    faces are split by a median cut on their power: the cluster with the most power is cut at its power's
    median along its longest extent, until the share is reached or no cluster is wider than ``cell``. Each
    cluster's source sits at its faces' power-weighted centre, moved out along their normal by half a
    ``cell`` (into the air), with intensity Σ P / 4π (W sr⁻¹, per channel; the mean over directions) and the
    cluster's outward normal: the air receives the power that leaves the cloud where it leaves, into the
    half-space outside with the faces' exitant profile (:func:`fastpath.paper.glow.exitant_profile_factor`) or
    isotropically (``DiffusionSettings.air_profile``). (A grid of bins would spend its sources on the faces
    that let out almost nothing, and could put a bright region's light in one source far from where it
    leaves: docs/method.md.)"""
    keep = power[:, 1] > 0
    positions, side, power = positions[keep], side[keep], np.maximum(power[keep], 0.0)
    if len(positions) == 0 or max_sources <= 0:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3))
    sides = np.unique(side)
    p_side = np.array([power[side == s, 1].sum() for s in sides])
    # the shares: at least one each, the rest by largest remainder of the power's proportion
    share = np.ones(len(sides), dtype=np.int64)
    spare = max(int(max_sources) - len(sides), 0)
    if spare:
        want = spare * p_side / p_side.sum()
        share += np.floor(want).astype(np.int64)
        rest = spare - int(np.floor(want).sum())
        share[np.argsort(-(want - np.floor(want)), kind="stable")[:rest]] += 1
    centres, intensity, normals = [], [], []
    for s, n_s in zip(sides, share):
        idx = np.flatnonzero(side == s)
        clusters = [idx]
        while len(clusters) < n_s:
            ext = [float(np.max(np.ptp(positions[c], axis=0))) if len(c) > 1 else 0.0 for c in clusters]
            order = np.argsort([-power[c, 1].sum() for c in clusters], kind="stable")
            pick = next((int(k) for k in order if ext[k] > cell), None)
            if pick is None:
                break
            c = clusters.pop(pick)
            axis = int(np.argmax(np.ptp(positions[c], axis=0)))
            c = c[np.argsort(positions[c, axis], kind="stable")]
            cum = np.cumsum(power[c, 1])
            m = int(np.clip(np.searchsorted(cum, 0.5 * cum[-1]), 0, len(c) - 2)) + 1  # both halves non-empty
            clusters += [c[:m], c[m:]]
        for c in clusters:
            wsum = power[c, 1].sum()
            centres.append((power[c, 1, None] * positions[c]).sum(axis=0) / max(wsum, 1e-300)
                           + 0.5 * cell * FACE_NORMALS[s])
            intensity.append(power[c].sum(axis=0) / (4.0 * math.pi))
            normals.append(FACE_NORMALS[s])
    return np.array(centres), np.array(intensity), np.array(normals, dtype=np.float64)
