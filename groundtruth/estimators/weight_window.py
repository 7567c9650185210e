"""Adjoint-driven splitting and Russian roulette of the light tracer's photons (Vorba & Křivánek 2016,
"Adjoint-driven Russian roulette and splitting in light transport simulation", ACM TOG 35(4)).

Why: photons crowd near the sources, where the image is bright, and few diffuse to the cloud's dim parts.
A weight window moves photon walks from where they add little relative to the pixels they reach to where
they add much (docs/multiple-scattering.md, "Weight windows for the light tracer").

The importance I(x), per W of a photon's weight, is the expected sum of its later vertices' contributions to
the image, each relative to its pixel's value (every lit pixel weighs alike: a reference is judged by its
per-pixel relative error). It is learned on a grid of cells over the cloud's box, with one more cell for
everywhere outside it, from a pilot batch walked without windows (:func:`learn`). After a vertex's direction is
drawn, a photon of weight W at x has r = W I(x) / E*, E* the pilot's relative contribution per photon. Where r
lies outside [:data:`LOW`, :data:`HIGH`] it becomes n copies, n = ⌊r⌋ + [u < r − ⌊r⌋] (n = 0 ends it), each
of weight W / r, and at most :data:`MAX_COPIES` copies of weight W / MAX_COPIES. E[n W / r] = W for any
I > 0, which a floor keeps, so the light tracer stays unbiased; the windows only move its variance.
Not the default: docs/multiple-scattering.md, "Weight windows for the light tracer", says what they bought.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np
from scipy.ndimage import gaussian_filter

from .records import Records

LOW, HIGH = 0.5, 2.0
"""The window: r within it leaves the photon alone."""
MAX_COPIES = 16
"""The most copies one vertex splits into."""
CELLS = 48
"""Cells of the importance grid along the cloud box's longest side."""
FLOOR = 1e-2
"""The importance's floor, as a fraction of E* / W₀ (W₀ the weight out of a walk's first vertex): the least
r a photon can have there, so that every region keeps a chance of a walk."""
PIXEL_BLUR = 1.5
"""Gaussian (pixels) the pilot's image is smoothed by before it divides the contributions."""
PIXEL_FLOOR = 0.05
"""The pixels' values are at least this fraction of the median lit pixel's."""
PILOT_PHOTONS = 20000
"""Photons the pilot walks without windows, recording their vertices."""
PILOT_SPP = 2
"""Samples per pixel of the path tracer's pilot image."""
TABLE_STEPS = 8
"""The learned table is rounded to steps of 2^(1/TABLE_STEPS) (log scale): the pilot image sums splats with
atomic float adds, whose order varies between processes, and rounding keeps those last bits out of almost
every window."""
PILOT_FIELDS = 8
"""A pilot vertex's record: lane, depth, position (3), weight out (W, channel mean), splat (W km⁻² sr⁻¹,
channel mean; 0 where none), pixel."""


class WeightWindows:
    """The learned r / W per cell (cells (nx, ny, nz) over the box [lo, hi], km, then the outside cell)."""

    def __init__(self, lo, hi, shape, ratio_per_weight: np.ndarray):
        self.lo = np.asarray(lo, dtype=np.float64)
        self.hi = np.asarray(hi, dtype=np.float64)
        self.shape = tuple(int(n) for n in shape)
        self.table = np.asarray(ratio_per_weight, dtype=np.float64)
        self._values = mi.Float(self.table.astype(np.float32))

    def cells(self, x: np.ndarray) -> np.ndarray:
        """The cells of positions x (N, 3), NumPy: the outside cell beyond the box."""
        return cell_index(x, self.lo, self.hi, self.shape)

    def _cell(self, x):
        """The flat cells of positions x (Dr.Jit Point3f), as :meth:`cells`."""
        n = mi.ScalarVector3i(*self.shape)
        u = (x - mi.ScalarPoint3f(*[float(v) for v in self.lo])) / mi.ScalarVector3f(
            *[float(v) for v in self.hi - self.lo])
        inside = dr.all((u >= 0.0) & (u < 1.0))
        i = dr.clip(mi.Vector3i(dr.floor(u * mi.ScalarVector3f(n))), 0, n - 1)
        flat = mi.UInt32((i.x * n.y + i.y) * n.z + i.z)
        return dr.select(inside, flat, mi.UInt32(int(np.prod(self.shape))))

    def copies(self, x, weight, sampler, active):
        """(n, the copies' weight scale) for photons of ``weight`` (W, channel mean) at x."""
        r = weight * dr.gather(mi.Float, self._values, self._cell(x), active)
        alone = (r >= LOW) & (r <= HIGH)
        fl = dr.floor(r)
        n = mi.UInt32(fl) + dr.select(sampler.next_1d(active) < r - fl, 1, 0)
        capped = r > MAX_COPIES
        n = dr.select(alone, 1, dr.select(capped, MAX_COPIES, n))
        scale = dr.select(alone, 1.0, dr.rcp(dr.select(capped, float(MAX_COPIES), dr.maximum(r, 1e-30))))
        return dr.select(active, n, 0), scale


def pilot(integ, path_traced: np.ndarray, camera, width: int, height: int, seed: int) -> WeightWindows | None:
    """The windows of the hybrid ``integ`` (configured, with a cloud) for its light tracer's share of the image
    of ``camera`` at width × height, learned (:func:`learn`) from :func:`pilot_walks`; None where no pilot
    photon met anything (the light tracer then has no vertex to window: Russian roulette stays)."""
    med = integ.medium
    records, image = pilot_walks(integ, path_traced, camera, width, height, seed)
    return learn(records, image, PILOT_PHOTONS, list(med.lo), list(med.hi)) if len(records) else None


def pilot_walks(integ, path_traced: np.ndarray, camera, width: int, height: int, seed: int):
    """The pilot: the vertex records (N, :data:`PILOT_FIELDS`, by lane then depth) of :data:`PILOT_PHOTONS`
    photons walked without windows (seeded by ``seed``, apart from every pass's), and the pilot image
    (H, W, 3), W km⁻² sr⁻¹: ``path_traced`` (the path tracer's share) plus the light tracer's and, where
    ``integ.gathers``, the virtual lights'."""
    from .light_tracing import PinholeSplat, trace_photons
    splat = PinholeSplat(camera, width, height)
    pilot_seed = seed_of_pilot(seed, 1)
    image = np.asarray(path_traced, dtype=np.float64)
    if integ.gathers:
        from .vpl import gathered_batches
        image = image + np.mean(gathered_batches(integ, camera, width, height, PILOT_PHOTONS // 8, pilot_seed,
                                                 max_depth=integ.max_depth), axis=0)
    cap = 64 * PILOT_PHOTONS
    while True:
        record = Records(PILOT_FIELDS, cap)
        lt = trace_photons(integ, splat, PILOT_PHOTONS, pilot_seed, max_depth=integ.max_depth, partition=True,
                           near=integ.near, record=record)
        if not record.overflowed():
            break
        cap = record.needed() + record.needed() // 4
    return record.read(1, 0), image + lt


def seed_of_pilot(seed: int, part: int) -> int:
    """The pilot's seed for its ``part`` (0: the path tracer's image, 1: the photons and the virtual lights)
    of a render seeded by ``seed``: a 31-bit hash, so that it is no pass's seed but by chance."""
    return (int(seed) * 0x2545F491 + (part + 1) * 0x5F3759DF) & 0x7FFFFFFF


def cell_index(x: np.ndarray, lo, hi, shape) -> np.ndarray:
    """Flat cell indices of positions x (N, 3) km on a grid ``shape`` over [lo, hi]; prod(shape) outside."""
    u = (np.asarray(x, dtype=np.float64) - lo) / (np.asarray(hi) - lo)
    inside = np.all((u >= 0.0) & (u < 1.0), axis=1)
    n = np.asarray(shape)
    i = np.clip(np.floor(u * n).astype(np.int64), 0, n - 1)
    flat = (i[:, 0] * n[1] + i[:, 1]) * n[2] + i[:, 2]
    return np.where(inside, flat, int(np.prod(n)))


def grid_shape(lo, hi, cells: int = CELLS) -> tuple[int, int, int]:
    """Cells per axis: ``cells`` along the longest side, cubes as near as can be."""
    ext = np.asarray(hi, dtype=np.float64) - np.asarray(lo, dtype=np.float64)
    return tuple(int(max(1, round(cells * e / ext.max()))) for e in ext)


def pixel_values(image: np.ndarray) -> np.ndarray:
    """The pilot's image (H, W, 3) as the pixels' values that contributions are relative to: its channel mean,
    smoothed (:data:`PIXEL_BLUR`) and floored (:data:`PIXEL_FLOOR`)."""
    v = gaussian_filter(np.asarray(image, dtype=np.float64).mean(axis=2), PIXEL_BLUR)
    lit = v[v > 0]
    floor = PIXEL_FLOOR * float(np.median(lit)) if lit.size else 1.0
    return np.maximum(v, floor)


def learn(records: np.ndarray, image: np.ndarray, n_photons: int, lo, hi) -> WeightWindows:
    """The windows from a pilot's vertex records (N, :data:`PILOT_FIELDS`, sorted by lane then depth) and its
    image (H, W, 3) of ``n_photons`` photons: I per cell is Σ F / Σ W over the cell's vertices, both sums
    smoothed by a Gaussian of one cell, F a vertex's later relative contributions and W its weight out."""
    if len(records) == 0:
        raise ValueError("the pilot recorded no photon vertex: no windows can be learned")
    lane, depth, x, w = records[:, 0], records[:, 1], records[:, 2:5], records[:, 5]
    rel = relative_contributions(records, image)
    later = _later_sums(lane, rel)
    shape = grid_shape(lo, hi, CELLS)
    cell = cell_index(x, lo, hi, shape)
    size = int(np.prod(shape)) + 1
    sum_f = np.bincount(cell, later, size)
    sum_w = np.bincount(cell, w, size)
    inner_f = gaussian_filter(sum_f[:-1].reshape(shape), 1.0).reshape(-1)
    inner_w = gaussian_filter(sum_w[:-1].reshape(shape), 1.0).reshape(-1)
    f = np.append(inner_f, sum_f[-1])
    wsum = np.append(inner_w, sum_w[-1])
    importance = np.where(wsum > 0, f / np.maximum(wsum, 1e-300), 0.0)
    e_star = max(float(rel.sum()) / n_photons, 1e-300)
    first = depth == 1
    w0 = float(w[first].mean()) if first.any() else float(w.mean())
    importance = np.maximum(importance, FLOOR * e_star / max(w0, 1e-300))
    ratio = np.exp2(np.round(np.log2(importance / e_star) * TABLE_STEPS) / TABLE_STEPS)
    return WeightWindows(lo, hi, shape, ratio)


def relative_contributions(records: np.ndarray, image: np.ndarray) -> np.ndarray:
    """Each recorded vertex's splat relative to its pixel's value (:func:`pixel_values` of ``image``); 0 where
    it splatted nothing."""
    value, pix = records[:, 6], records[:, 7].astype(np.int64)
    pv = pixel_values(image).reshape(-1)
    return np.where(value > 0, value / pv[np.clip(pix, 0, pv.size - 1)], 0.0)


def _later_sums(lane: np.ndarray, value: np.ndarray) -> np.ndarray:
    """Per record, the sum of ``value`` over the later records of its lane (records sorted by lane, then
    depth): suffix(i) − value(i) − suffix(e + 1), e the lane's last record, at least 0 (the differences of
    the suffix sums round)."""
    suffix = np.append(np.cumsum(value[::-1])[::-1], 0.0)
    ends = np.flatnonzero(np.r_[lane[1:] != lane[:-1], True])
    end = ends[np.searchsorted(ends, np.arange(len(lane)))]
    return np.maximum(suffix[:-1] - value - suffix[end + 1], 0.0)
