"""The bounded atmosphere and the sun, in NumPy: what both renderers need to agree on (paper Fig. 6e,f).

With ``atmosphere.bounded`` the uniform air fills an axis-aligned box and
every point of the scene (eye, cloud, strokes, ground) lies inside it. A ray
from such a point leaves the box after

    ℓ(x, ω) = min over the axes of (face − x) / ω,

and sees the sky beyond. The sun's irradiance at x (W km⁻² on a plane facing
the sun) is that outside the air times the air's transmittance along ω_s:

    E_s(x, λ) = E_s,0(λ) exp(−σ_t,air(λ) ℓ(x, ω_s)),

which is where the sunset's colour comes from: at 5° elevation under a 10 km
top, ℓ ≈ 115 km, and Rayleigh's λ⁻⁴ takes the blue first. The cloud's
transmittance toward the sun multiplies this in both renderers (the reference
by tracking, the fast path per metaball).
"""

from __future__ import annotations

import numpy as np

from .spec import Scene


def sky_lit(scene: Scene) -> bool:
    """Whether anything but the lightning emits: a sky or a sun beyond bounded air (:class:`scene.spec.AtmosphereSpec`)."""
    a = scene.atmosphere
    return a.bounded and (scene.sun.enabled or max(a.sky_radiance) > 0.0)


def air_box(scene: Scene) -> tuple[np.ndarray, np.ndarray] | None:
    """(lo, hi) of the bounded air, km, or None for unbounded air."""
    if not scene.atmosphere.bounded:
        return None
    lo, hi = scene.atmosphere.box()
    return np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)


def exit_distance(lo: np.ndarray, hi: np.ndarray, x: np.ndarray, d: np.ndarray) -> np.ndarray:
    """ℓ: distance along unit ``d`` from ``x`` (inside the box [lo, hi]) to the box, km; shapes broadcast (..., 3)."""
    x = np.asarray(x, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(d > 0, (hi - x) / d, np.where(d < 0, (lo - x) / d, np.inf))
    return np.maximum(t.min(axis=-1), 0.0)


def ground_distance(ground, origin: np.ndarray, d: np.ndarray) -> np.ndarray:
    """t where origin + t d meets the ground square (``ground``: an enabled :class:`scene.spec.GroundSpec`),
    ∞ where it misses or there is no ground; d (..., 3) unit directions."""
    d = np.asarray(d, dtype=np.float64)
    o = np.asarray(origin, dtype=np.float64)
    if not ground.enabled:
        return np.full(d.shape[:-1], np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(d[..., 2] < 0.0, (ground.height - o[..., 2]) / d[..., 2], np.inf)
    x = o + np.where(np.isfinite(t), t, 0.0)[..., None] * d
    hit = np.isfinite(t) & (t > 0) & (np.abs(x[..., 0]) <= ground.extent) & (np.abs(x[..., 1]) <= ground.extent)
    return np.where(hit, t, np.inf)


def sun_direction(scene: Scene) -> np.ndarray:
    """ω_s, unit vector toward the sun."""
    return np.asarray(scene.sun.direction(), dtype=np.float64)


def sun_irradiance(scene: Scene, sigma_t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """E_s(x, λ) above (..., 3), W km⁻²: the sun's irradiance at points x, before the cloud's shadow; 0 without
    a sun."""
    x = np.asarray(x, dtype=np.float64)
    if not scene.sun.enabled:
        return np.zeros(x.shape[:-1] + (3,))
    lo, hi = air_box(scene)
    ell = exit_distance(lo, hi, x, sun_direction(scene))
    return np.asarray(scene.sun.irradiance) * np.exp(-np.asarray(sigma_t) * ell[..., None])


def sky_radiance(scene: Scene) -> np.ndarray:
    """L_sky(λ), W km⁻² sr⁻¹ (zeros without a bounded atmosphere)."""
    return np.asarray(scene.atmosphere.sky_radiance, dtype=np.float64)
