"""The sunlit air's light on the cloud (beyond the paper; the sunset of Fig. 6e,f).

The sun lights the metaballs directly (:mod:`fastpath.beyond.sunlight`, Eq. (9) with
parallel light) and through the air, which scatters its light onto the cloud
from every direction. At sunset that light is comparable to the reddened
sun's and well above the sky beyond the air (``atmosphere.sky_radiance``)
that S_j^sky takes. The path sun → air → cloud
→ eye has two scattering events, so the paper's single scattering has none
of it; the renderer adds it with the multiple-scattering models (``sky_ms``).
Clouds lit by the sky as well as the sun: Nishita, Dobashi & Nakamae, "Display
of Clouds Taking into Account Multiple Anisotropic Scattering and Sky Light",
SIGGRAPH 1996 (the paper's reference [14]).

The air's radiance arriving at x from direction ω is the sky pass's integral
(:func:`fastpath.beyond.sky.air_radiance`: the sun's single scattering, its higher
orders from :mod:`fastpath.beyond.sky_transport` and the sky seen through the air).
It is taken once per storm at ``n_heights`` altitudes over the cloud's box,
at its horizontal centre (the air's light varies over tens of km sideways
and with altitude), on ``n_directions`` Fibonacci directions binned by the
six faces of a cube:

    L_f(z) = mean of L_in(x(z), ω) over the directions ω of face f,   Ω_f = 4π n_f / n,

W km⁻² sr⁻¹ and sr. Leaf j, at c_j, gets it as the sun's light, each face as
a parallel light along its axis a_f:

    S_j^air(λ) = ω_c(λ) Σ_f Ω_f L_f(z_j, λ) e^{−τ_f,j} p_HG(−a_f · e_j)          # Eq. (9), six parallel lights

(τ_f,j the cloud's optical depth from c_j to its bounds along a_f, Eq. (10);
e_j the unit vector leaf → eye; with the octaves, e^{−τ} p_HG is their sum,
:func:`fastpath.beyond.multiple_scattering.octave_factor`). It replaces S_j^sky,
whose light L_f includes. The bins are coarse for the cloud's forward peak
(g = 0.85): a bin's light arrives along its axis (chosen over the bins'
radiance-weighted directions by comparison with hybrid references of the
sun's light alone on fig6e).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scene import Storm

from fastpath.beyond.sky import N_STEPS, air_radiance

AXES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64)
"""The bins' axes a_f: +x, −x, +y, −y, +z, −z (the direction the light comes from)."""

N_DIRECTIONS = 1024
"""Fibonacci directions of :func:`air_light`."""

N_HEIGHTS = 5
"""Altitudes of :func:`air_light` over the cloud's box."""


@dataclass(frozen=True)
class AirLight:
    """The air's radiance on the cloud, per altitude and cube face."""

    z: np.ndarray
    """(n_z,) altitudes, km."""
    L: np.ndarray
    """(n_z, 6, 3) mean radiance arriving from the directions of each face (:data:`AXES`), W km⁻² sr⁻¹."""
    omega: np.ndarray
    """(6,) the faces' solid angles, sr (sum 4π)."""

    def at(self, z: np.ndarray) -> np.ndarray:
        """(M, 6, 3) L_f at altitudes z (M,), linear between the altitudes, constant beyond."""
        z = np.asarray(z, dtype=np.float64)
        out = np.empty((len(z), 6, 3))
        for f in range(6):
            for c in range(3):
                out[:, f, c] = np.interp(z, self.z, self.L[:, f, c])
        return out


def face_of(d: np.ndarray) -> np.ndarray:
    """The cube face (index into :data:`AXES`) that each unit direction (..., 3) falls in."""
    k = np.argmax(np.abs(d), axis=-1)
    neg = np.take_along_axis(d, k[..., None], axis=-1)[..., 0] < 0
    return 2 * k + neg


def air_light(storm: Storm, sun_ms=None, n_directions: int = N_DIRECTIONS, n_heights: int = N_HEIGHTS,
              n_steps: int = N_STEPS, table=None, shadow=None) -> AirLight:
    """:class:`AirLight` of the module docstring (``sun_ms``: the air's higher orders, a
    :class:`fastpath.beyond.sky_transport.SunSource`, or None; ``table``, ``shadow``: the sky's table and the cloud's
    shadow on the sunlight, as :func:`fastpath.beyond.sky.air_radiance` takes them)."""
    if n_directions < 6 or n_heights < 1:
        raise ValueError(f"air light: n_directions = {n_directions} (at least 6), n_heights = {n_heights} (at least 1)")
    from fastpath.beyond.cloud_diffusion import fibonacci_directions
    lo, hi = storm.field.bounds()
    d = fibonacci_directions(n_directions)
    face = face_of(d)
    counts = np.bincount(face, minlength=6)
    z = np.linspace(lo[2], hi[2], n_heights)
    L = np.zeros((n_heights, 6, 3))
    for a, za in enumerate(z):
        x = np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), za])
        rad = air_radiance(storm, x, d, n_steps, sun_ms, table=table, shadow=shadow)
        for f in range(6):
            L[a, f] = rad[face == f].mean(axis=0)
    return AirLight(z=z, L=L, omega=4.0 * np.pi * counts / n_directions)


def air_light_depths(storm: Storm, centres: np.ndarray, optical_depth_pairs) -> np.ndarray:
    """(6, M) the cloud's optical depths from each centre to its bounds along the six axes, by
    ``optical_depth_pairs(a, b, κ)`` (:meth:`fastpath.paper.transmittance.RaymarchKernel.optical_depth_pairs`)."""
    from fastpath.beyond.sunlight import ray_ends
    return np.stack([optical_depth_pairs(centres, ray_ends(storm, centres, a), storm.cloud.kappa) for a in AXES])


def air_light_term(storm: Storm, centres: np.ndarray, eye: np.ndarray, tau: np.ndarray, light: AirLight,
                   octaves=None) -> np.ndarray:
    """(M, 3) S_j^air of the module docstring, W km⁻² sr⁻¹, from the (6, M) optical depths
    (:func:`air_light_depths`); ``octaves``: e^{−τ} p_HG replaced by the octave sum."""
    from fastpath.beyond.multiple_scattering import octave_factor
    e = np.asarray(eye, dtype=np.float64) - centres
    e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-12)
    L = light.at(centres[:, 2])
    S = np.zeros((len(centres), 3))
    for f, a in enumerate(AXES):
        S += light.omega[f] * L[:, f] * octave_factor(tau[f], e @ (-a), storm.cloud.g, octaves)[:, None]
    return S * storm.cloud.albedo


def air_light_reduced(centres: np.ndarray, tau: np.ndarray, light: AirLight, x: np.ndarray,
                      face_reach: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The air light's reduced light at each leaf for the cloud's diffusion (:mod:`fastpath.beyond.cloud_diffusion`),
    as :func:`fastpath.beyond.sunlight.sun_sky_reduced_light` takes the sun's: chord-mean fluence (M, 3), W km⁻²,
    and flux (M, 3, 3), each face a parallel light of irradiance Ω_f L_f along −a_f."""
    from fastpath.beyond.cloud_diffusion import beam_reach, mean_chord_factor
    L = light.at(centres[:, 2])
    phi = np.zeros((len(centres), 3))
    flux = np.zeros((len(centres), 3, 3))
    for f, a in enumerate(AXES):
        reach = None if face_reach is None else beam_reach(face_reach, np.broadcast_to(-a, centres.shape))
        e = light.omega[f] * L[:, f] * (np.exp(-tau[f]) * mean_chord_factor(tau[f], x, reach))[:, None]
        phi += e
        flux += e[:, :, None] * (-a)[None, None, :]
    return phi, flux
