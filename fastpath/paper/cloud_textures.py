"""Precomputed textures of the cloud pass: the metaball billboard and the density volume.

* The billboard texture (Dobashi et al. 2000, the paper's [5]): the cumulative
  density through a unit metaball, C(β, s) = ∫_{−∞}^{s} f(√(β² + u²)) du
  (units of R), for β = b/R ∈ [0, 1] along x and s ∈ [−1, 1] along y. From
  it a shader gets the full chord (s = 1, the cumulative density of the view
  billboards) and any part of it (the chord ahead of a source inside a
  metaball). The attenuation ratio exp(−κ q R C) depends on the metaball's
  density, so the shaders apply the exponential themselves.
* The density volume: ρ_c (the field of :mod:`scene.field`) sampled at the
  texel centres of a grid over the field's bounds, for the ray-marching
  transmittance kernel.
"""

from __future__ import annotations

import math

import moderngl
import numpy as np

from scene.field import LatticeField, segment_integral

CHORD_TEXTURE_SIZE = 256


def chord_polynomial() -> np.ndarray:
    """Q with C(β, 1) = √(1 − β²) Q(β²): the whole chord in closed form (``chord_full`` in ``chord.glsl``).

    From :func:`scene.field.chord_integral`: Σ_k c_k Σ_j C(k, j) β^{2(k−j)} 2 w^{2j+1}/(2j + 1) with
    w² = 1 − β², a cubic in β² times w. The view pass uses it instead of a filtered texture fetch, which
    on llvmpipe (software rendering) costs more than the arithmetic.
    """
    from numpy.polynomial import polynomial as P

    from scene.field import WYVILL_COEFFS
    q = np.zeros(4)
    for k, ck in enumerate(WYVILL_COEFFS):
        for j in range(k + 1):
            term = P.polymul([0.0] * (k - j) + [1.0], P.polypow([1.0, -1.0], j)) * ck * math.comb(k, j) * 2 / (2 * j + 1)
            q[:len(term)] += term
    return q


def chord_defines() -> dict[str, str]:
    """The #defines CHORD_Q0…CHORD_Q3 of :func:`chord_polynomial`."""
    return {f"CHORD_Q{i}": f"{c:.17g}" for i, c in enumerate(chord_polynomial())}


def chord_table(n: int = CHORD_TEXTURE_SIZE) -> np.ndarray:
    """(n_s, n_β) float32 C(β, s) for β = i/(n−1), s = 2j/(n−1) − 1 (row j, column i)."""
    beta = np.linspace(0.0, 1.0, n)
    s = np.linspace(-1.0, 1.0, n)
    return segment_integral(beta[None, :], -np.inf, s[:, None], 1.0).astype(np.float32)


def chord_texture(ctx: moderngl.Context, n: int = CHORD_TEXTURE_SIZE) -> moderngl.Texture:
    """The billboard texture, R32F with bilinear filtering (read by ``chord.glsl``)."""
    tex = ctx.texture((n, n), 1, data=chord_table(n).tobytes(), dtype="f4")
    tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
    tex.repeat_x = tex.repeat_y = False
    return tex


def density_volume(field: LatticeField, oversample: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ρ_c at texel centres over ``field.bounds()``: (nz, ny, nx) float32 array (z slowest), box lo, box hi.

    The texel size is the voxel spacing divided by ``oversample``.
    """
    lo, hi = field.bounds()
    n = np.maximum(np.ceil((hi - lo) / (field.spacing / oversample)).astype(int), 1)
    axes = [lo[i] + (np.arange(n[i]) + 0.5) * (hi[i] - lo[i]) / n[i] for i in range(3)]
    Z, Y, X = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    rho = field.density(np.stack([X, Y, Z], axis=-1)).astype(np.float32)
    return rho, lo, hi
