"""A consistent multiple-scattering estimate from two unbiased images: single scattering as rendered, the
higher orders filtered by a Gaussian image-space kernel whose bias is estimated per pixel.

Why: through haze and cloud the orders ≥ 2 are smooth on the image but carry nearly all of a path
tracer's per-pixel variance, while single scattering (the sharp glow, paper Eq. 2) converges fast under
equiangular sampling. A kernel of standard deviation r pixels pools about 4π r² pixels' samples. This is
density estimation in image space, the blur photon beams make across the camera ray (Jarosz et al.,
"A Comprehensive Theory of Volumetric Radiance Estimation using Photon Points and Beams", 2011): biased by
the blur, consistent as r → 0.

With S the single-scattering image and A the image of all orders (independent renders), M = A − S the
higher orders and G_r the normalised Gaussian of r pixels (G_0 the identity), the estimate is

    F_r = S + G_r ∗ M.

Its bias is G_r ∗ M − M ≈ (r² / 2) ∇²M. The Gaussians' semigroup, G_r ∗ G_r = G_{√2 r}, estimates it from
the image itself: b̂_r = G_{√2 r} ∗ M − G_r ∗ M (the same blur applied once more). Its variance follows
from the per-pixel variances of S and A exactly (the filter is linear). The semigroup estimate holds where
M is smooth on the kernel's scale, so the radius is chosen per pixel by the intersection of confidence
intervals (:func:`estimate`), and the error reported is √(var_r + b̂_r²). As the samples grow the
intervals narrow and the chosen radii shrink wherever M has curvature: the estimate is consistent.

Images are (H, W, 3) linear RGB radiance, W km⁻² sr⁻¹; variances are those of the images (the pixel
means), the pixels taken as independent (a path tracer's are; a light tracer's splats are not). Pixels
beyond the border are absent: the kernel is truncated at 4 r and renormalised there. The tunables are
:class:`scene.settings.ImageKernelSettings` (``[reference.image_kernel]``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import correlate1d, median_filter

from scene.settings import ImageKernelSettings

from .reference import lit_pixels

RADII = (0.0, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0)
"""The ladder of kernel radii (standard deviations, pixels) the per-pixel choice is made from; 0 is the
unfiltered all-orders image."""

TRUNCATE = 4.0
"""The kernel's support, in standard deviations."""


def _weights(r: float) -> np.ndarray:
    """The 1D Gaussian taps of standard deviation ``r`` pixels (unnormalised, truncated at :data:`TRUNCATE` r)."""
    n = max(1, int(np.ceil(TRUNCATE * r)))
    x = np.arange(-n, n + 1, dtype=np.float64)
    return np.exp(-0.5 * (x / r) ** 2)


def _sep(img: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The separable correlation of the first two axes of ``img`` with taps ``w``, zero beyond the border."""
    out = correlate1d(img, w, axis=0, mode="constant", cval=0.0)
    return correlate1d(out, w, axis=1, mode="constant", cval=0.0)


@dataclass(frozen=True)
class Blur:
    """G_r on an (H, W) grid, applied to (H, W, C) arrays: the filtered image, the filtered variance, and the
    centre tap k_pp."""

    r: float
    shape: tuple[int, int]

    def _norm(self, w: np.ndarray) -> np.ndarray:
        return _sep(np.ones(self.shape + (1,)), w)

    def apply(self, img: np.ndarray) -> np.ndarray:
        """G_r ∗ img (the identity at r = 0)."""
        if self.r == 0.0:
            return np.asarray(img, dtype=np.float64)
        w = _weights(self.r)
        return _sep(np.asarray(img, dtype=np.float64), w) / self._norm(w)

    def variance(self, var: np.ndarray) -> np.ndarray:
        """Var(G_r ∗ X) for independent pixels of variance ``var``: Σ_q k_pq² var_q."""
        if self.r == 0.0:
            return np.asarray(var, dtype=np.float64)
        w = _weights(self.r)
        return _sep(np.asarray(var, dtype=np.float64), w * w) / self._norm(w) ** 2

    def centre(self) -> np.ndarray:
        """k_pp, the weight of a pixel in its own filtered value ((H, W, 1))."""
        if self.r == 0.0:
            return np.ones(self.shape + (1,))
        w = _weights(self.r)
        return 1.0 / self._norm(w)  # the centre tap is exp(0) = 1 in each axis


@dataclass(frozen=True)
class KernelEstimate:
    """The estimate F (H, W, 3), its estimated variance and bias, and the radius chosen per pixel (H, W)."""

    mean: np.ndarray
    variance: np.ndarray
    bias: np.ndarray
    radius: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """The estimated root-mean-square error per pixel and channel, √(var + b̂²)."""
        return np.sqrt(self.variance + self.bias ** 2)

    def sum_error(self) -> np.ndarray:
        """The error of the channel sum (H, W): √(sd_Σ² + (Σ b̂)²), with sd_Σ = Σ_c sd_c (:func:`channel_sum_sd`)."""
        return np.sqrt(channel_sum_sd(self.variance) ** 2 + self.bias.sum(axis=-1) ** 2)

    def rel_error(self) -> dict:
        """The per-pixel relative error of the channel sum (:meth:`sum_error` / Σ F; median, p95 over the lit
        pixels), and the radii chosen there (median, largest)."""
        m = self.mean.sum(axis=-1)
        lit = lit_pixels(m)
        if not lit.any():
            return {"median": None, "p95": None, "pixels": 0, "radius_median": None, "radius_max": None}
        e = self.sum_error()[lit] / m[lit]
        return {"median": float(np.median(e)), "p95": float(np.percentile(e, 95)), "pixels": int(lit.sum()),
                "radius_median": float(np.median(self.radius[lit])), "radius_max": float(self.radius[lit].max())}


def channel_sum_sd(var: np.ndarray) -> np.ndarray:
    """The standard deviation of the channel sum (H, W) from per-channel variances (H, W, 3): Σ_c sd_c, its
    bound for channels made by the same paths (fully correlated), which they nearly are."""
    return np.sqrt(np.asarray(var, dtype=np.float64)).sum(axis=-1)


def filtered(single: np.ndarray, single_var: np.ndarray, full: np.ndarray, full_var: np.ndarray, r: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F_r, Var F_r, b̂_r) at one radius ``r`` (pixels) from S, Var S, A, Var A.

    F_r = (δ − G_r) ∗ S + G_r ∗ A, so Var F_r = (1 − 2 k_pp) Var S + G_r² ∗ (Var S + Var A)."""
    shape = tuple(np.shape(full)[:2])
    g = Blur(r, shape)
    m = np.asarray(full, dtype=np.float64) - single
    gm = g.apply(m)
    var = (1.0 - 2.0 * g.centre()) * single_var + g.variance(np.asarray(single_var) + full_var)
    bias = Blur(np.sqrt(2.0) * r, shape).apply(m) - gm if r > 0.0 else np.zeros_like(gm)
    return single + gm, np.maximum(var, 0.0), bias


def spread_variance(single_var: np.ndarray, passes: list[np.ndarray], counts: list[int], radius: np.ndarray
                    ) -> np.ndarray:
    """Var F (H, W, 3) at the radius chosen per pixel (``radius``, (H, W)) from the spread of the
    independent passes A_p of the all-orders image (sample counts n_p, N = Σ n_p), each filtered as the
    estimate filters their mean: Σ_p n_p (G∗A_p − G∗Ā)² / ((P − 1) N), plus the single-scattering image's
    own term (1 − 2 k_pp) Var S + G² ∗ Var S. The spread holds however a pass's pixels are correlated;
    :func:`filtered`'s variance takes them as independent, which a light tracer's splats are not."""
    n = np.asarray(counts, dtype=np.float64)
    if len(passes) < 2 or len(passes) != len(n):
        raise ValueError(f"spread of {len(passes)} passes with {len(n)} counts: needs at least 2, one count each")
    shape = tuple(np.shape(passes[0])[:2])
    mean = sum(c * np.asarray(a, dtype=np.float64) for c, a in zip(n, passes)) / n.sum()
    out = np.zeros(mean.shape)
    for r in np.unique(radius):
        g, at = Blur(float(r), shape), radius == r
        g_mean = g.apply(mean)
        spread = sum(c * (g.apply(a) - g_mean) ** 2 for c, a in zip(n, passes)) / ((len(n) - 1) * n.sum())
        own = (1.0 - 2.0 * g.centre()) * single_var + g.variance(single_var)
        out[at] = (spread + np.maximum(own, 0.0))[at]
    return out


def ladder(shape: tuple[int, int], size_fraction: float = ImageKernelSettings.size_fraction,
           radii: tuple[float, ...] = RADII) -> tuple[float, ...]:
    """The radii of ``radii`` an image of ``shape`` (H, W) admits: up to min(H, W) / ``size_fraction``."""
    top = min(shape) / size_fraction
    return tuple(r for r in radii if r <= top)


def ici_limit(means: list[np.ndarray], sds: list[np.ndarray], gamma: float = ImageKernelSettings.gamma,
              window: int = ImageKernelSettings.limit_window) -> np.ndarray:
    """Per pixel (H, W), the index of the largest radius up to which the intervals mean ± γ sd of the radii
    still have a common point (the intersection of confidence intervals; Goldenshluger & Nemirovski 1997;
    Katkovnik 1999), median-filtered over ``window`` pixels: a structure that stops the ladder is coherent
    across pixels, a stop a heavy-tailed sample causes is not."""
    lo, hi = means[0] - gamma * sds[0], means[0] + gamma * sds[0]
    limit = np.zeros(means[0].shape, dtype=int)
    alive = np.ones(means[0].shape, dtype=bool)
    for j in range(1, len(means)):
        lo, hi = np.maximum(lo, means[j] - gamma * sds[j]), np.minimum(hi, means[j] + gamma * sds[j])
        alive &= lo <= hi
        limit[alive] = j
    return median_filter(limit, size=window, mode="nearest")


def pooled_variance(var: np.ndarray, pool: float = ImageKernelSettings.variance_pool) -> np.ndarray:
    """Each pixel's variance or its neighbours' (a Gaussian of ``pool`` pixels; 0: its own), the larger."""
    return np.maximum(var, Blur(pool, tuple(np.shape(var)[:2])).apply(var))


def estimate(single: np.ndarray, single_var: np.ndarray, full: np.ndarray, full_var: np.ndarray,
             settings: ImageKernelSettings = ImageKernelSettings(), radii: tuple[float, ...] | None = None
             ) -> KernelEstimate:
    """The estimate with its radius per pixel from the ladder ``radii`` (ascending from 0; None:
    :func:`ladder`) by :func:`ici_limit` on the channel sums, the variances pooled first
    (:func:`pooled_variance`). A blur that reaches structure moves F beyond the smaller radii's intervals
    and stops the ladder there, so the semigroup bias estimate is used only where the image is smooth on
    the kernel's scale."""
    k = settings
    radii = ladder(tuple(np.shape(full)[:2]), k.size_fraction) if radii is None else radii
    single_var, full_var = pooled_variance(single_var, k.variance_pool), pooled_variance(full_var, k.variance_pool)
    means, sds = [], []
    for r in radii:
        f, v, _ = filtered(single, single_var, full, full_var, float(r))
        means.append(f.sum(axis=-1))
        sds.append(channel_sum_sd(v))
    limit = ici_limit(means, sds, k.gamma, k.limit_window)
    out = [np.zeros_like(np.asarray(full, dtype=np.float64)) for _ in range(3)]
    for j, r in enumerate(radii):
        at = (limit == j)[..., None]
        if at.any():
            for i, a in enumerate(filtered(single, single_var, full, full_var, float(r))):
                out[i] = np.where(at, a, out[i])
    return KernelEstimate(*out, np.asarray(radii, dtype=np.float64)[limit])
