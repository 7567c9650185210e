"""A fast multiple-scattering approximation for the cloud: the octave sum (beyond the paper).

The paper's cloud is single scattering: S_j = ω_c Σ_k I_k e^{−τ_kj − σ r} / r²
p_HG(g, cos θ) (Eq. 9). Thunderclouds have albedo ≈ 1 and optical depths in
the hundreds, so most of their light has scattered many times. The octave
approximation of production cloud rendering (Wrenninge, Kulla & Lundqvist,
"Oz: The Great and Volumetric", SIGGRAPH 2013 talk) replaces the single
term by a sum of N terms in which the light's extinction shrinks by aⁱ, the
contribution by bⁱ and the phase eccentricity by cⁱ:

    S_j = ω_c Σ_k I_k e^{−σ r} / r² Σ_{i=0}^{N−1} bⁱ e^{−aⁱ τ_kj} p_HG(cⁱ g, cos θ)

(i = 0 is the single-scattering term). Light that has scattered many times
has crossed the cloud along many short legs, not the straight line: aⁱ
lets it through deeper, cⁱ makes it isotropic. It reuses the per-source
optical depths τ_kj that the paper's machinery already computes (Eq. 10),
so it costs N evaluations of exp and the HG phase per (source, node) pair of
the gather, and nothing else. The same sum applies to the sun's and the
sky's terms (:mod:`fastpath.beyond.sunlight`).

The same sum applies to the air's glow (:func:`fastpath.paper.glow_table.build_octave_table`):
the table is linear in its entries, so one table holds all the octaves and a
frame costs what the paper's does. The named models (``scene/fragments/ms-*.toml``,
:class:`scene.settings.MultipleScatteringSettings`) combine this sum with the
point source's radiative transfer in the air (:mod:`fastpath.beyond.glow_transport`),
the sunlight's (:mod:`fastpath.beyond.sky_transport`) and the diffusion equation in
the cloud (:mod:`fastpath.beyond.cloud_diffusion`); ``ms-study`` and ``ms-summary``
measure them against the multiple-scattering reference (results/ms-study/,
docs/method.md).
"""

from __future__ import annotations

import numpy as np

from scene.settings import DiffusionSettings, OctaveSettings


def describe_one(v, eye_emission: bool = True, air_sources: int | None = None):
    """The JSON record of one setting: None or a bool as is; the octaves', the transport table's or the
    cloud diffusion's settings with their ``model`` (the diffusion's with whether it gives the cloud's look and
    its air sources)."""
    if v is None or isinstance(v, bool):
        return v
    if isinstance(v, DiffusionSettings):
        return {"model": "diffusion", **vars(v), "eye_emission": eye_emission,
                "air_sources": v.air_sources if air_sources is None else air_sources}
    return {"model": "octaves" if isinstance(v, OctaveSettings) else "transport", **vars(v)}


def hg32(g: float, cos: np.ndarray) -> np.ndarray:
    """Henyey–Greenstein phase, float32, sr⁻¹."""
    a = np.float32((1 - g * g) / (4 * np.pi))
    den = np.float32(1 + g * g) - np.float32(2 * g) * cos
    return a / (den * np.sqrt(den))


def octave_factor(tau: np.ndarray, cos: np.ndarray, g: float, octaves: OctaveSettings | None) -> np.ndarray:
    """Σ_i bⁱ e^{−aⁱ τ} p_HG(cⁱ g, cos θ), float32 (N = 1 or None: e^{−τ} p_HG(g, cos θ), single scattering)."""
    tau = np.asarray(tau, dtype=np.float32)
    cos = np.asarray(cos, dtype=np.float32)
    if octaves is None:
        return np.exp(-tau) * hg32(g, cos)
    out = np.zeros(np.broadcast_shapes(tau.shape, cos.shape), dtype=np.float32)
    for i in range(octaves.n):
        out += np.float32(octaves.b ** i) * np.exp(-np.float32(octaves.a ** i) * tau) * hg32(g * octaves.c ** i, cos)
    return out

