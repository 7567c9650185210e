"""The metaball density field ρ_c(x): one continuous cloud for both renderers.

A metaball with centre c, centre density q and effective radius R contributes
q f(|x − c| / R), with Wyvill's soft-object field function (the paper's [17];
Wyvill, McPheeters & Wyvill, "Data structure for soft objects", 1986):

    f(a) = 1 − (4/9) a⁶ + (17/9) a⁴ − (22/9) a²   for a < 1,   0 otherwise,

which has f(0) = 1, f(1) = 0 and f'(1) = 0 (a smooth fall-off to zero at R).
The cloud density is the sum over all metaballs (paper §4.2).

Metaballs of a voxel grid sit on a regular lattice, so the field is evaluated
by gathering, for every query point, only the lattice neighbours within R
(a spatial grid: no search, O(points × neighbours)).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

# f(a) as a polynomial in s = a²: c0 + c1 s + c2 s² + c3 s³
WYVILL_COEFFS = (1.0, -22.0 / 9.0, 17.0 / 9.0, -4.0 / 9.0)
WYVILL_VOLUME_FACTOR = 4.0 * math.pi * (1.0 / 3 - 22.0 / 45 + 17.0 / 63 - 4.0 / 81)
"""∫ f(|x|/R) dV = WYVILL_VOLUME_FACTOR · R³ (closed form of the radial integral)."""


def wyvill(a):
    """Wyvill's field function f(a), a = r / R (vectorised)."""
    a = np.asarray(a)
    s = a * a
    c0, c1, c2, c3 = WYVILL_COEFFS
    val = c0 + s * (c1 + s * (c2 + s * c3))
    return np.where(a < 1.0, val, 0.0)


def chord_integral(b, R):
    """∫ f(|x|/R) dl along a straight line at distance b from the centre, km (closed form).

    With β = b/R and half-chord w = √(1 − β²) (in units of R), f along the
    line is Σ_k c_k (β² + τ²)^k; integrating the binomial expansion gives
    R Σ_k c_k Σ_j C(k, j) β^{2(k−j)} 2 w^{2j+1} / (2j + 1). Zero for b ≥ R.
    This is the cumulative density through one metaball used by billboard
    textures (paper §4.2, [5]).
    """
    beta2 = np.minimum((np.asarray(b, dtype=np.float64) / R) ** 2, 1.0)
    w = np.sqrt(1.0 - beta2)
    total = np.zeros_like(beta2)
    for k, ck in enumerate(WYVILL_COEFFS):
        for j in range(k + 1):
            total += ck * math.comb(k, j) * beta2 ** (k - j) * 2.0 * w ** (2 * j + 1) / (2 * j + 1)
    return R * total


@dataclass(frozen=True)
class LatticeField:
    """Metaballs at the centres of a voxel grid, all with the same radius R.

    ``q[i, j, k]`` is the centre density of the metaball at voxel (i, j, k),
    whose centre is ``origin + (i + 0.5, j + 0.5, k + 0.5) * spacing``.
    Zero voxels hold no metaball.
    """

    q: np.ndarray
    """(nx, ny, nz) float32 centre densities (dimensionless)."""
    origin: np.ndarray
    """Lower corner of the grid box, km."""
    spacing: np.ndarray
    """Voxel edge lengths (3,), km."""
    radius: float
    """Effective radius R of every metaball, km."""

    @property
    def reach(self) -> np.ndarray:
        """How many lattice steps a metaball reaches along each axis."""
        return np.ceil(self.radius / self.spacing).astype(int)

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """(M, 3) centres and (M,) densities of the non-empty metaballs."""
        idx = np.argwhere(self.q > 0)
        return self.origin + (idx + 0.5) * self.spacing, self.q[tuple(idx.T)].astype(np.float64)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Box (lo, hi) outside which ρ_c = 0 (the grid box grown by R)."""
        return self.origin - self.radius, self.origin + self.spacing * np.array(self.q.shape) + self.radius

    @cached_property
    def _gather(self):
        """Lattice offsets that can reach a point of a base cell, the padded q, and a near-cloud mask."""
        h, R = self.spacing, self.radius
        reach = self.reach
        # A point lies in [base, base + 1) lattice steps per axis; its nearest
        # distance to lattice point base + o is (o − 1)·h for o > 0, |o|·h else.
        offsets = []
        for o in itertools.product(*[range(-r, r + 2) for r in reach]):
            o = np.array(o)
            dmin = np.where(o > 0, o - 1, -o) * h
            if np.sum(dmin * dmin) < R * R:
                offsets.append(o)
        offsets = np.array(offsets)
        pad = 2 * reach + 2
        qp = np.pad(self.q.astype(np.float32), [(p, p) for p in pad])
        occ = qp > 0
        near = np.zeros_like(occ)
        for o in offsets:  # near[b] = any(q[b + o] > 0)
            near |= np.roll(occ, shift=tuple(-o), axis=(0, 1, 2))
        return offsets, pad, qp, near

    def density(self, points: np.ndarray, chunk: int = 1 << 18) -> np.ndarray:
        """ρ_c at (..., 3) points in km; float64 array of shape (...)."""
        pts = np.asarray(points, dtype=np.float64)
        shape = pts.shape[:-1]
        pts = pts.reshape(-1, 3)
        out = np.zeros(len(pts), dtype=np.float64)
        offsets, pad, qp, near = self._gather
        hi = np.array(qp.shape) - 1
        inv_r = np.float32(1.0 / self.radius)
        h32 = self.spacing.astype(np.float32)
        c0, c1, c2, c3 = (np.float32(c) for c in WYVILL_COEFFS)
        for s in range(0, len(pts), chunk):
            p = pts[s:s + chunk]
            g = (p - self.origin) / self.spacing - 0.5  # continuous lattice coordinate
            base = np.floor(g)
            bi = np.clip(base.astype(np.int64) + pad, 0, hi)
            sel = np.flatnonzero(near[bi[:, 0], bi[:, 1], bi[:, 2]]
                                 & np.all((base + pad >= 0) & (base + pad <= hi), axis=1))
            if len(sel) == 0:
                continue
            b = bi[sel]
            fr = ((g[sel] - base[sel]) * self.spacing).astype(np.float32)  # km from the base point
            acc = np.zeros(len(sel), dtype=np.float32)
            for o in offsets:
                qv = qp[b[:, 0] + o[0], b[:, 1] + o[1], b[:, 2] + o[2]]
                d = fr - o.astype(np.float32) * h32
                a2 = np.einsum("ij,ij->i", d, d) * (inv_r * inv_r)
                val = c0 + a2 * (c1 + a2 * (c2 + a2 * c3))
                acc += np.where(a2 < 1.0, qv * val, np.float32(0.0))
            out[s + sel] = acc
        return out.reshape(shape)


def density_bruteforce(points: np.ndarray, centres: np.ndarray, q: np.ndarray, radius: float) -> np.ndarray:
    """Reference ρ_c: the plain sum over every metaball (tests only; O(points × metaballs))."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    d = np.linalg.norm(p[:, None, :] - centres[None, :, :], axis=-1)
    return (wyvill(d / radius) * q[None, :]).sum(axis=1).reshape(np.shape(points)[:-1])


def segment_integral(b, u0, u1, R):
    """∫ f(√(b² + u²)/R) du for u from u0 to u1 (km), the line at distance b from the centre (closed form).

    In units of R, f along the line is Σ_k c_k (β² + s²)^k with s = u/R; the
    antiderivative of the binomial expansion is Σ_k c_k Σ_j C(k, j) β^{2(k−j)}
    s^{2j+1}/(2j + 1), evaluated on [u0, u1] clipped to the chord |s| ≤ √(1 − β²).
    :func:`chord_integral` is the case u0 = −∞, u1 = +∞. Arrays broadcast; R too.
    """
    R = np.asarray(R, dtype=np.float64)
    beta2 = np.minimum((np.asarray(b, dtype=np.float64) / R) ** 2, 1.0)
    w = np.sqrt(1.0 - beta2)
    s0 = np.clip(np.asarray(u0, dtype=np.float64) / R, -w, w)
    s1 = np.clip(np.asarray(u1, dtype=np.float64) / R, -w, w)
    total = np.zeros(np.broadcast_shapes(beta2.shape, s0.shape, s1.shape))
    for k, ck in enumerate(WYVILL_COEFFS):
        for j in range(k + 1):
            total = total + ck * math.comb(k, j) * beta2 ** (k - j) * (s1 ** (2 * j + 1) - s0 ** (2 * j + 1)) / (2 * j + 1)
    return R * total


def line_integral(a: np.ndarray, b: np.ndarray, centres: np.ndarray, q: np.ndarray, radius,
                  chunk: int = 1 << 22) -> np.ndarray:
    """Exact ∫ ρ dl from a to b (km of density) through metaballs (centres, q, radius): the NumPy oracle of Eq. (10).

    ``a`` and ``b`` are (P, 3) endpoints (or broadcastable), ``radius`` a scalar
    or one radius per metaball (the octree's parent metaballs have larger
    radii). Sums :func:`segment_integral` over every metaball: O(P × M), for
    tests and small scenes.
    """
    a = np.atleast_2d(np.asarray(a, dtype=np.float64))
    b = np.atleast_2d(np.asarray(b, dtype=np.float64))
    a, b = np.broadcast_arrays(a, b)
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
    q = np.asarray(q, dtype=np.float64).reshape(-1)
    Rm = np.broadcast_to(np.asarray(radius, dtype=np.float64), q.shape)
    seg = b - a
    L = np.linalg.norm(seg, axis=1)
    d = seg / np.maximum(L, 1e-300)[:, None]
    out = np.zeros(len(a))
    step = max(1, chunk // max(len(c), 1))
    for s in range(0, len(a), step):
        rel = c[None, :, :] - a[s:s + step, None, :]             # (p, M, 3)
        t = np.einsum("pmk,pk->pm", rel, d[s:s + step])           # along the line
        b2 = np.maximum(np.einsum("pmk,pmk->pm", rel, rel) - t * t, 0.0)
        near = b2 < Rm[None, :] ** 2
        if not near.any():
            continue
        pi, mi = np.nonzero(near)
        vals = q[mi] * segment_integral(np.sqrt(b2[pi, mi]), -t[pi, mi], L[s + pi] - t[pi, mi], Rm[mi])
        np.add.at(out, s + pi, vals)
    return out
