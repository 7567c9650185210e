"""Conversions between the three wavelength samples and display RGB.

The renderers carry radiance at 675, 520 and 460 nm (:data:`scene.optics.
WAVELENGTHS_NM`). For display and for user-given colours we need a map to and
from linear sRGB. It is built with colour-science from the CIE 1931 2° colour
matching functions: column c of ``M`` is the linear sRGB of monochromatic light
at sample c (CMFs → XYZ → sRGB under colour-science's sRGB definition, D65),
scaled so that equal values at the three samples (a flat spectrum) map to a
neutral grey of the same value (white balance). So

    rgb_linear = M @ samples,      samples = M⁻¹ @ rgb_linear.

Monochromatic primaries lie outside the sRGB gamut, so ``M`` has negative
off-diagonal entries; display conversion clips the result at 0. A user colour
whose samples come out negative (a colour the three samples cannot make) is
clipped at 0 too and renormalised to keep its luminance; white maps to (1,1,1).
"""

from __future__ import annotations

from functools import lru_cache

import colour
import numpy as np

from .optics import WAVELENGTHS_NM


@lru_cache(maxsize=1)
def samples_to_srgb_matrix() -> np.ndarray:
    """3×3 matrix M mapping sample-space values to linear sRGB (see module docstring)."""
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    xyz = np.array([cmfs[float(w)] for w in WAVELENGTHS_NM])  # (3 samples, XYZ)
    rgb = colour.XYZ_to_RGB(xyz, colour.RGB_COLOURSPACES["sRGB"], apply_cctf_encoding=False)
    m = np.asarray(rgb, dtype=np.float64).T  # columns: samples
    white = np.linalg.solve(m, np.ones(3))  # column scales so that M @ 1 = 1
    if np.any(white <= 0):
        raise RuntimeError("white balance of the sample primaries failed")
    m = m * white[None, :]
    m.setflags(write=False)
    return m


def samples_to_linear_srgb(samples: np.ndarray, clip: bool = True) -> np.ndarray:
    """(..., 3) sample-space values → linear sRGB (clipped at 0 unless ``clip=False``)."""
    rgb = np.asarray(samples, dtype=np.float64) @ samples_to_srgb_matrix().T
    return np.maximum(rgb, 0.0) if clip else rgb


def linear_srgb_to_samples(rgb) -> np.ndarray:
    """A user colour in linear sRGB → non-negative values at the three samples.

    Exact (M⁻¹ rgb) when the result is non-negative; otherwise clipped at 0 and
    rescaled to the luminance-preserving magnitude (see module docstring).
    """
    rgb = np.asarray(rgb, dtype=np.float64)
    s = rgb @ np.linalg.inv(samples_to_srgb_matrix()).T
    if np.all(s >= 0):
        return s
    lum = colour.RGB_luminance(rgb, colour.RGB_COLOURSPACES["sRGB"].primaries,
                               colour.RGB_COLOURSPACES["sRGB"].whitepoint)
    s = np.maximum(s, 0.0)
    l2 = colour.RGB_luminance(samples_to_linear_srgb(s), colour.RGB_COLOURSPACES["sRGB"].primaries,
                              colour.RGB_COLOURSPACES["sRGB"].whitepoint)
    return s * (lum / l2) if l2 > 0 else s


def to_display(samples: np.ndarray, exposure: float = 1.0) -> np.ndarray:
    """Sample-space radiance → 8-bit-ready display sRGB in [0, 1] (exposure, clip, sRGB transfer)."""
    rgb = np.clip(samples_to_linear_srgb(np.asarray(samples) * exposure), 0.0, 1.0)
    return np.asarray(colour.cctf_encoding(rgb, function="sRGB"))
