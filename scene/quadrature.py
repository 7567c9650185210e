"""Deterministic quadrature of single scattering from point lights in uniform air (paper Eq. 2).

For a ray x(t) = o + t e (|e| = 1) and a point source k at x_k with intensity
I_k, single scattering in a homogeneous medium is

    L_k = ∫_0^{t_max} σ_s p(cos θ) exp(−σ_t t) exp(−σ_t s) I_k / s² dt,        # Eq. (2)

with s = |x(t) − x_k| and θ the scattering angle between the light's
propagation direction (x − x_k)/s and the direction toward the eye −e, so
cos θ = −e · (x − x_k) / s. (In the paper's symbols σ_s p = ρ_a F_λ, σ_t = ρ_a κ_a.)

The 1/s² peak is removed exactly by the equiangular substitution
t = t₀ + h tan φ (t₀ = e · (x_k − o), h = distance of x_k from the ray line),
dt / s² = dφ / h, so the remaining integrand in φ is smooth and a
Gauss–Legendre rule converges fast. This is the oracle both renderers are
checked against for a cloud-free scene; units: radiance W km⁻² sr⁻¹ for
I_k in W sr⁻¹ and lengths in km.

``truncation`` = T restricts the integral to the paper's window (Eq. 5): the
ray points whose coordinate u along the ray, measured from the closest
approach to the source, lies in [−T, T], and only sources within v ≤ T of the
ray (the domain of the paper's table, u_eye ∈ [−T, T], v_eye ∈ [0, T]).
"""

from __future__ import annotations

import numpy as np

from .optics import AirOptics


def single_scattering_point_lights(origin: np.ndarray, dirs: np.ndarray, lights: np.ndarray,
                                   intensity: np.ndarray, air: AirOptics, t_max: float = np.inf,
                                   n_nodes: int = 256, chunk: int = 4096,
                                   truncation: float | None = None) -> np.ndarray:
    """Σ_k L_k along every ray: (..., 3) radiance for dirs (..., 3), lights (n, 3), intensity (n, 3).

    ``t_max`` truncates the ray (the paper's T when compared with its table).
    The integration interval in φ is split at the closest point to the light
    (φ = 0) so that both halves are smooth.
    """
    o = np.asarray(origin, dtype=np.float64)
    d = np.asarray(dirs, dtype=np.float64)
    shape = d.shape[:-1]
    d = d.reshape(-1, 3)
    x, w = np.polynomial.legendre.leggauss(n_nodes)
    out = np.zeros((len(d), 3))
    lights = np.asarray(lights, dtype=np.float64).reshape(-1, 3)
    intensity = np.asarray(intensity, dtype=np.float64).reshape(-1, 3)
    for s0 in range(0, len(d), chunk):
        e = d[s0:s0 + chunk]
        for xk, ik in zip(lights, intensity):
            rel = xk - o
            t0 = e @ rel  # (m,)
            h = np.sqrt(np.maximum(rel @ rel - t0 * t0, 1e-300))
            phi_a = np.arctan2(-t0, h)  # t = 0
            phi_b = np.arctan2(t_max - t0, h) if np.isfinite(t_max) else np.full_like(t0, np.pi / 2)
            if truncation is not None:  # the window |u| ≤ T, u = t − t0
                phi_a = np.maximum(phi_a, np.arctan2(-truncation, h))
                phi_b = np.minimum(phi_b, np.arctan2(truncation, h))
            acc = np.zeros((len(e), 3))
            # Split at φ = 0 (the closest approach) when it lies inside the interval.
            mid = np.clip(0.0, phi_a, phi_b)
            for lo, hi in ((phi_a, mid), (mid, phi_b)):
                half = 0.5 * (hi - lo)
                phi = (lo + hi)[:, None] * 0.5 + half[:, None] * x[None, :]  # (m, n)
                t = t0[:, None] + h[:, None] * np.tan(phi)
                s = h[:, None] / np.cos(phi)
                cos_theta = -(t - t0[:, None]) / s  # −e·(x − x_k)/s, since e·(x − x_k) = t − t0
                att = np.exp(-(t + s)[..., None] * air.sigma_t)  # (m, n, 3)
                f = air.scattering_phase(cos_theta) * att / h[:, None, None]
                acc += np.einsum("mnc,n->mc", f, w) * half[:, None]
            if truncation is not None:
                acc[h >= truncation] = 0.0
                acc[phi_b <= phi_a] = 0.0
            out[s0:s0 + chunk] += acc * ik
    return out.reshape(*shape, 3)


def single_scattering_sun(scene, air: AirOptics, origin: np.ndarray, dirs: np.ndarray,
                          n_nodes: int = 256) -> np.ndarray:
    """The sun's single scattering in bounded uniform air, (..., 3) radiance W km⁻² sr⁻¹:

        L = ∫_0^{t_end} σ_s p(ω_s · e) E_s,0 exp(−σ_t ℓ(x_t, ω_s)) exp(−σ_t t) dt,

    t_end where the ray meets the ground or leaves the air box, ℓ the distance to the box toward the sun
    (:mod:`scene.atmosphere`). ℓ is piecewise linear in t (it changes slope where the sun's exit face
    changes), so the integral is split at those points and each piece integrated by Gauss–Legendre.
    """
    from .atmosphere import air_box, exit_distance, ground_distance

    lo, hi = air_box(scene)
    o = np.asarray(origin, dtype=np.float64)
    d = np.asarray(dirs, dtype=np.float64)
    shape = d.shape[:-1]
    d = d.reshape(-1, 3)
    w_s = np.asarray(scene.sun.direction())
    te = np.minimum(exit_distance(lo, hi, np.broadcast_to(o, d.shape), d), ground_distance(scene.ground, o, d))
    # where the sun's exit face changes along the ray: t at which (face_i − x_i) / ω_i ties for two axes
    breaks = [np.zeros(len(d)), te]
    faces = np.where(w_s > 0, hi, lo)
    ok = np.abs(w_s) > 1e-12
    for i in range(3):
        for j in range(i + 1, 3):
            if ok[i] and ok[j]:
                # (f_i − o_i − t d_i) / w_i = (f_j − o_j − t d_j) / w_j
                a = d[:, i] / w_s[i] - d[:, j] / w_s[j]
                b = (faces[i] - o[i]) / w_s[i] - (faces[j] - o[j]) / w_s[j]
                with np.errstate(divide="ignore", invalid="ignore"):
                    tb = np.where(np.abs(a) > 1e-15, b / a, np.nan)
                breaks.append(np.where((tb > 0) & (tb < te), tb, 0.0))
    breaks = np.sort(np.stack(breaks, axis=1), axis=1)
    x, w = np.polynomial.legendre.leggauss(n_nodes)
    sp = air.scattering_phase(d @ w_s)  # (m, 3)
    E0 = np.asarray(scene.sun.irradiance, dtype=np.float64)
    acc = np.zeros((len(d), 3))
    for k in range(breaks.shape[1] - 1):
        a, b = breaks[:, k], breaks[:, k + 1]
        half = 0.5 * (b - a)
        t = 0.5 * (a + b)[:, None] + half[:, None] * x[None, :]  # (m, n)
        pts = o + t[..., None] * d[:, None, :]
        ell = exit_distance(lo, hi, pts, w_s)
        f = np.exp(-(t + ell)[..., None] * air.sigma_t)
        acc += np.einsum("mnc,n->mc", f, w) * half[:, None]
    return (acc * sp * E0).reshape(*shape, 3)
