"""Image error metrics. Every function takes ``(reference, test)`` in that order.

Layout: (H, W, 3) float arrays of radiance in the scene's sample space
(675/520/460 nm, W km⁻² sr⁻¹), linear, non-negative, unbounded (HDR). FLIP
converts to linear sRGB first (:func:`scene.colour_space.samples_to_linear_srgb`)
because HDR-FLIP expects linear sRGB; the other metrics are per channel in
sample space. A noisy Monte Carlo reference adds its own variance to the MSE:
:func:`rel_mse_debiased` subtracts it when the variance of the mean is known.
"""

from __future__ import annotations

import numpy as np

from scene.colour_space import samples_to_linear_srgb


def _pair(reference, test) -> tuple[np.ndarray, np.ndarray]:
    r, t = np.asarray(reference, dtype=np.float64), np.asarray(test, dtype=np.float64)
    if r.shape != t.shape:
        raise ValueError(f"reference {r.shape} and test {t.shape} differ in shape")
    return r, t


def rel_mse(reference, test) -> float:
    """Σ (t − r)² / Σ r² over pixels and channels (0 is perfect; 1 is an error as large as the image)."""
    r, t = _pair(reference, test)
    return float(np.sum((t - r) ** 2) / np.sum(r * r))


def rel_mse_debiased(reference, reference_variance, test) -> float:
    """:func:`rel_mse` minus the reference's own noise, Σ Var[r] / Σ r² (an unbiased estimate for a noisy r)."""
    r, t = _pair(reference, test)
    return float((np.sum((t - r) ** 2) - np.sum(reference_variance)) / np.sum(r * r))


def region(reference, reference_variance, test, mask) -> dict:
    """Relative MSE (raw and with the reference's noise subtracted) and brightness ratio over the (H, W) ``mask``."""
    r, t = _pair(reference, test)
    if not np.any(mask):
        return {"pixels": 0, "rel_mse": float("nan"), "rel_mse_debiased": float("nan"), "mean_ratio": [float("nan")] * 3}
    r, t, var = r[mask], t[mask], np.asarray(reference_variance)[mask]
    return {"pixels": int(np.count_nonzero(mask)), "rel_mse": float(np.sum((t - r) ** 2) / np.sum(r * r)),
            "rel_mse_debiased": float((np.sum((t - r) ** 2) - np.sum(var)) / np.sum(r * r)),
            "mean_ratio": (t.sum(axis=0) / r.sum(axis=0)).tolist()}


AWAY_PX = 3.0
"""Pixels within this many pixels of the channel's image are left out of the "away" metrics: there one ray
per pixel (the fast path) and the pixel's footprint (Mitsuba's box filter) differ most, as the glow is
singular (∝ 1/v) at the channel."""


def away_from_channel(s, storm, width: int, height: int, radius_px: float = AWAY_PX) -> np.ndarray:
    """(H, W) mask of the pixels farther than ``radius_px`` from the image of every stroke segment and source."""
    import scene
    from scene.camera import far_from_points
    cam = scene.CameraSpec(**{**s.camera.__dict__, "width": width, "height": height})
    seg = storm.segments
    return far_from_points(cam, np.concatenate([seg.p0, seg.p1, 0.5 * (seg.p0 + seg.p1), storm.sources.position]),
                           radius_px)


def rmse(reference, test) -> float:
    """Root mean squared error, radiance units."""
    r, t = _pair(reference, test)
    return float(np.sqrt(np.mean((t - r) ** 2)))


def _masked_mean(per_pixel: np.ndarray, mask) -> float:
    if mask is None:
        return float(np.mean(per_pixel))
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != per_pixel.shape:
        raise ValueError(f"mask {mask.shape} and image {per_pixel.shape} differ in shape")
    return float(np.mean(per_pixel[mask])) if mask.any() else float("nan")


def mean_rel_error(reference, test, floor: float = 1e-3, mask=None) -> float:
    """Mean over pixels of |t − r| / max(r, floor · max r), channels averaged first (a symmetric-ish MAPE).
    With an (H, W) boolean ``mask``, the mean over its pixels (max r still the whole image's, so the means of a
    mask and of its complement, weighted by their pixel counts, give the whole image's; NaN for an empty mask)."""
    r, t = _pair(reference, test)
    rl, tl = r.mean(axis=-1), t.mean(axis=-1)
    return _masked_mean(np.abs(tl - rl) / np.maximum(rl, floor * rl.max()), mask)


def pool(img: np.ndarray, k: int = 4) -> np.ndarray:
    """Mean over k×k pixel blocks of an (H, W, C) image, cropped to a multiple of k: the pooled error metrics
    (``mean_rel_error(pool(reference), pool(test))``) divide a Monte Carlo reference's per-pixel noise by k."""
    h, w = (img.shape[0] // k) * k, (img.shape[1] // k) * k
    return img[:h, :w].reshape(h // k, k, w // k, k, -1).mean(axis=(1, 3))


def mean_rel_error_noise_floor(reference, half_a, half_b, floor: float = 1e-3, mask=None) -> float:
    """What :func:`mean_rel_error` against ``reference`` would be for a noise-free perfect test, estimated from
    two independent halves of it: mean |a − b| / (2 max(r, floor · max r)). Per pixel a − b has twice the
    full reference's noise (each half has √2 of it, and they are independent), so for symmetric noise the
    mean of |a − b| / 2 is the mean |r − μ|. Same layout and ``mask`` as :func:`mean_rel_error` (channels
    averaged first)."""
    r, a = _pair(reference, half_a)
    _, b = _pair(reference, half_b)
    rl = r.mean(axis=-1)
    return _masked_mean(np.abs(a.mean(axis=-1) - b.mean(axis=-1)) / (2.0 * np.maximum(rl, floor * rl.max())), mask)


def mean_ratio(reference, test) -> list[float]:
    """Per-channel Σ t / Σ r (the overall brightness ratio)."""
    r, t = _pair(reference, test)
    return (t.sum(axis=(0, 1)) / r.sum(axis=(0, 1))).tolist()


def flip_hdr(reference, test) -> tuple[float, np.ndarray]:
    """Mean HDR-FLIP (NVIDIA's flip-evaluator) and its (H, W) error map, on linear sRGB."""
    import flip_evaluator

    r, t = _pair(reference, test)
    rs = np.ascontiguousarray(samples_to_linear_srgb(r), dtype=np.float32)
    ts = np.ascontiguousarray(samples_to_linear_srgb(t), dtype=np.float32)
    err, mean, _ = flip_evaluator.evaluate(rs, ts, "HDR", applyMagma=False)
    return float(mean), np.asarray(err)


def all_metrics(reference, test, reference_variance=None) -> dict:
    """The metrics of a comparison, as a JSON-ready dict."""
    out = {"rel_mse": rel_mse(reference, test), "rmse": rmse(reference, test),
           "mean_rel_error": mean_rel_error(reference, test), "mean_ratio": mean_ratio(reference, test),
           "flip_hdr": flip_hdr(reference, test)[0]}
    if reference_variance is not None:
        out["rel_mse_debiased"] = rel_mse_debiased(reference, reference_variance, test)
        out["reference_noise_rel_mse"] = float(np.sum(reference_variance) / np.sum(np.asarray(reference) ** 2))
    return out
