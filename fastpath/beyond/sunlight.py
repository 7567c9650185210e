"""The sun and the sky on the cloud's metaballs, fast path (paper Fig. 6e,f's sunset).

A directional light is a point source at infinity: the per-light machinery
of Eqs. (9)–(10) applies with parallel rays. For each leaf metaball j, at
its centre c_j,

    S_j^sun(λ) = ω_c(λ) E_s(c_j, λ) e^{−τ_s,j} p_HG(−ω_s · e_j)                  # Eq. (9), parallel light
    S_j^sky(λ) = ω_c(λ) L_sky(λ) e^{−σ_t,air(λ) ℓ(c_j, +z)} e^{−τ_z,j}

W km⁻² sr⁻¹, added to the point sources' S_j: E_s(c_j) the sun's irradiance
after the air (:func:`scene.atmosphere.sun_irradiance`), e_j the unit vector
leaf → eye, τ_s,j and τ_z,j the cloud's optical depths (Eq. 10) from c_j to
the cloud's bounds along ω_s and straight up. The sky term is the
approximation: it takes the sky's light as arriving with the zenith's
transmittance from every direction, with ∫ p dω = 1 (the reference traces
phase-sampled directions to the sky). The optical depths come from the
ray-march kernel (:class:`fastpath.paper.transmittance.RaymarchKernel`), one ray per
leaf and direction, whatever kernel the point sources use: the splat kernel's
cube has no parallel projection here. No LOD: a directional light has no
1/r² falloff for Eq. (12) to prune.

With the multiple-scattering models (``sky_ms``) the renderer drops S_j^sky
for the sunlit air's light from every direction (:mod:`fastpath.beyond.air_light`),
which holds the sky's as seen through the air.

:func:`sun_sky_depth_oracle` gives the same optical depths by NumPy
quadrature of the metaball field.
"""

from __future__ import annotations

import numpy as np

from scene import Storm
from scene.atmosphere import air_box, exit_distance, sun_irradiance

UP = np.array([0.0, 0.0, 1.0])


def directions(storm: Storm) -> np.ndarray:
    """(2, 3): ω_s (toward the sun; +z when there is none) and +z."""
    sc = storm.scene
    w = np.asarray(sc.sun.direction()) if sc.sun.enabled else UP
    return np.stack([w, UP])


def ray_ends(storm: Storm, centres: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The point where c + t w leaves the cloud's bounds (a little beyond), per centre."""
    lo, hi = storm.field.bounds()
    t = exit_distance(lo - 1e-3, hi + 1e-3, np.clip(centres, lo, hi), w)
    return centres + (t + 1e-3)[:, None] * w


def sun_sky_depths(storm: Storm, centres: np.ndarray, optical_depth_pairs) -> np.ndarray:
    """(2, M) optical depths τ_s, τ_z from each centre along ω_s and +z, by ``optical_depth_pairs(a, b, κ)``."""
    return np.stack([optical_depth_pairs(centres, ray_ends(storm, centres, w), storm.cloud.kappa)
                     for w in directions(storm)])


def sun_sky_source_term(storm: Storm, centres: np.ndarray, eye: np.ndarray, tau: np.ndarray,
                        octaves=None, sky: bool = True) -> np.ndarray:
    """(M, 3) S_j^sun + S_j^sky of the module docstring, W km⁻² sr⁻¹, from the (2, M) optical depths
    (``octaves``: e^{−τ} p_HG replaced by the octave sum of :mod:`fastpath.beyond.multiple_scattering`; the sky's
    term then takes Σ bⁱ e^{−aⁱ τ_z}; ``sky`` False: S_j^sun alone, for :mod:`fastpath.beyond.air_light`, whose
    light includes the sky's)."""
    from fastpath.beyond.multiple_scattering import octave_factor
    sc = storm.scene
    sig = storm.air.sigma_t
    S = np.zeros((len(centres), 3))
    if sc.sun.enabled:
        w = np.asarray(sc.sun.direction())
        e = np.asarray(eye, dtype=np.float64) - centres
        e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-12)
        f = octave_factor(tau[0], e @ (-w), storm.cloud.g, octaves)
        S += sun_irradiance(sc, sig, centres) * f[:, None]
    sky_L = np.asarray(sc.atmosphere.sky_radiance)
    if sky and sc.atmosphere.bounded and sky_L.max() > 0:
        lo, hi = air_box(sc)
        # ∫ p dω = 1 for any g: the octave sum's phase factor drops out of the sky's term
        f = octave_factor(tau[1], np.ones(len(centres)), 0.0, octaves) * np.float32(4 * np.pi)
        S += sky_L * np.exp(-sig * exit_distance(lo, hi, centres, UP)[:, None]) * f[:, None]
    return S * storm.cloud.albedo


def sun_sky_reduced_light(storm: Storm, centres: np.ndarray, tau: np.ndarray, x: np.ndarray,
                          face_reach: np.ndarray | None = None, sky: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The sun's and the sky's reduced light at each leaf for the cloud's diffusion
    (:mod:`fastpath.beyond.cloud_diffusion`): chord-mean fluence (M, 3), W km⁻², and flux (M, 3, 3), from the
    (2, M) optical depths, the leaves' optical chords x = σ_t h and their fringes per face
    (:func:`fastpath.beyond.cloud_diffusion.leaf_reach`). The sky's light is the same
    approximation as its S_j^sky: 4π L_sky with the zenith's transmittance, no net flux (``sky`` False: the
    sun's alone)."""
    from fastpath.beyond.cloud_diffusion import beam_reach, mean_chord_factor
    sc = storm.scene
    sig = storm.air.sigma_t
    phi = np.zeros((len(centres), 3))
    flux = np.zeros((len(centres), 3, 3))
    if sc.sun.enabled:
        w = np.asarray(sc.sun.direction())
        reach = None if face_reach is None else beam_reach(face_reach, np.broadcast_to(-w, centres.shape))
        e = sun_irradiance(sc, sig, centres) * (np.exp(-tau[0]) * mean_chord_factor(tau[0], x, reach))[:, None]
        phi += e
        flux += e[:, :, None] * (-w)[None, None, :]
    sky_L = np.asarray(sc.atmosphere.sky_radiance)
    if sky and sc.atmosphere.bounded and sky_L.max() > 0:
        lo, hi = air_box(sc)
        reach = None if face_reach is None else beam_reach(face_reach, np.broadcast_to(-UP, centres.shape))
        t = np.exp(-tau[1]) * mean_chord_factor(tau[1], x, reach)
        phi += 4 * np.pi * sky_L * np.exp(-sig * exit_distance(lo, hi, centres, UP)[:, None]) * t[:, None]
    return phi, flux
