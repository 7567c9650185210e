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
sky's terms (:mod:`fastpath.sunlight`).

The same sum applies to the air's glow (:func:`fastpath.glow_table.build_octave_table`):
the table is linear in its entries, so one table holds all the octaves and a
frame costs exactly what the paper's does. The octaves are a fit, though;
the ``transport`` model (:func:`ms_model`) keeps them in the cloud only and
replaces them in the air by the point source's radiative transfer
(:mod:`fastpath.glow_transport`) and, under a sun, the sunlight's
(:mod:`fastpath.sky_transport`): no fitted parameter, the same one table.
The ``diffusion`` model (the default) adds what the paper's glow leaves out
between cloud and air: the diffusion equation in the cloud
(:mod:`fastpath.cloud_diffusion`) gives the light the cloud sends out, which
lights the air from virtual sources at its surface, and each channel
source's glow keeps only the light the cloud does not capture.

Measured with ``python -m experiments ms-study`` (results/ms-study/; the
equiangular multiple-scattering reference; T = 15 km). The *floor* is the
mean relative error that the reference's own noise gives a perfect image
(from its even and odd passes): no error below it can be told from zero.
Mean relative error of the ``transport`` model (floor; the paper's single
scattering):

* tiny's air alone, 1024 spp: 0.100 (0.093; 0.79), 4×4-pooled 0.031 (0.028),
  brightness 1.01 / 1.01 / 1.01: multiple scattering is 2.5 / 3.5 / 4.4 times
  single, and the table cannot be told from the reference. The best glow
  octaves (fitted on this scene, :data:`GLOW_OCTAVES`) reach 0.141.
* fig5 at 45×30, 4096 spp: 0.169 (0.129; 0.93), pooled 0.091 (0.063),
  brightness 0.96 / 0.96 / 0.97, relative MSE less the reference's noise
  0.010: multiple scattering is 6 / 12 / 18× single, almost all of it the
  air's. The best glow octaves: 0.254.
* tiny at 32×24, 16384 spp: 0.130 (0.085; 0.83), pooled 0.154 (0.051),
  brightness 0.89 / 0.90 / 0.89; at 64×48, 4096 spp 0.122 (0.108). What is
  missing is the cloud's.
* the sunset fig6e at 45×30, 1024 spp (its own T = 10 km): 0.150 (0.073; 0.49),
  brightness 0.99 / 0.90 / 0.88; without the sunlight's higher orders in the
  air 0.353.
* the cloud alone (tiny without air): multiple scattering is 7.5 times single
  scattering, and the fast path's single-scattering cloud holds 4 % of the
  latter (light taken at the centres of metaballs 3.75 mean free paths in
  radius, the paper's approximation); Wrenninge et al.'s a = b = c = ½, N = 4
  (:class:`OctaveSettings`' defaults) raise its light 37×, to a fifth of the
  reference's, :data:`CLOUD_OCTAVES` to 0.85 of it. The grid's setting with
  the lowest relative MSE there (N = 8, a = 0.05, b = 0.5) gives fig6e a
  brightness of 1.27 / 1.14 / 1.11 in the wrong places (0.330 against 0.147
  at 45×30: the light goes deep into the cloud, where the reference has
  little). No octave setting fits every scene: the target of 10 % is not met
  on any scene with a cloud.

Frame time at 720 px (median of 3 warm frames, one run): ×1.00–1.06 of the
paper's single scattering; the tables cost 8–17 s once per storm on this
2-core machine (3–4 s in fig6e's bounded slab, whose photons leave it) and are kept on disk (:func:`fastpath.glow_transport.cached_transport_table`).

The models side by side (``python -m experiments ms-summary``,
results/ms-study/summary.json; mean relative error, 4×4-pooled in brackets,
all with T = 15 km and the hybrid reference: tiny 32×24 at 65536 spp (floor
0.047) / fig5 24×16 at 49152 spp (floor 0.067) / fig6e 45×30 at 4096 spp
(floor 0.045); the references are stored in tests/references):

* ``transport``: 0.158 (0.175) / 0.116 (0.092) / 0.130 (0.107), mean 0.135 (0.125);
* ``diffusion``: 0.091 (0.065) / 0.094 (0.072) / 0.091 (0.080), mean 0.092 (0.072);
  brightness 1.01–1.03 / 0.91–0.94 / 0.97–1.06; fig6e's cloud pixels 0.272 (floor 0.089), its clear air
  0.050 (0.035);
* ``diffusion-cloud``: 0.090 (0.059) / 0.094 (0.072) / 0.111 (0.101), mean 0.098 (0.077):
  the diffusion's look of the cloud.

(fig6e's numbers since the sky pass's exact sky light, its higher orders, the cloud's shadow on the
sunlit air and the glow's end at the air box: :mod:`fastpath.sky`; ``diffusion`` read 0.102 (0.093)
before.)

``diffusion`` has the lowest mean and is the default. Its glow of each
channel source is split: the single scattering takes the cloud's shadow from
the source per pixel (:mod:`fastpath.source_shadow`), the higher orders that
shadow spread over the directions their light came from (its mean over the
sphere is the isotropic factor 1 − Ω_k / 4π), on a coarse pass; the light
that the cloud sends out comes from 16 virtual sources placed by a median
cut on the faces' power, each with its faces' exitant profile. The
ablations (:func:`ms_ablation`, the summary's ``ablations``), on the same
references:

* ``diffusion-unshadowed`` (every order of the channel's glow isotropic):
  0.091 (0.079) / 0.133 (0.142) / 0.129 (0.108), mean 0.118 (0.109);
* ``diffusion-isotropic-higher-orders`` (the higher orders by 1 − Ω_k / 4π
  everywhere): 0.084 (0.071) / 0.123 (0.130) / 0.093 (0.082), mean 0.100
  (0.094);
* ``diffusion-isotropic-air-sources`` (the virtual sources' light in every
  direction): 0.075 (0.057) / 0.126 (0.097) / 0.098 (0.079), mean 0.099
  (0.078);
* ``diffusion-buildup`` (the cloud lit with the air's buildup factor,
  :class:`fastpath.glow_transport.AirBuildup`: the light the air scatters on
  the way to the cloud, 1.34× the direct light at 1 km in fig5's air):
  0.116 (0.082) / 0.102 (0.069) / 0.093 (0.080), mean 0.104 (0.077). It
  brightens every scene by 1–7 % and is left off.

The model as it stood before the last three parts (isotropic higher orders,
isotropic virtual sources on a grid of bins, their glow scaled by their
visibility to the eye) gave 0.091 (0.087) / 0.123 (0.088) / 0.121 (0.087),
mean 0.112 (0.088) on the references before these (32768 / 16384 / 1024
spp), where ``diffusion`` read 0.100 / 0.111 / 0.114. Under a sun (fig6e) three parts
of the sunset's light are in the frame in every model built on
``transport``: the sunlit air between the eye and the cloud (the sky pass
split at the cloud's depth, :mod:`fastpath.sky`), the sunlit air's light on
the cloud (:mod:`fastpath.air_light`) and the loss of the glow's higher
orders through the top of a bounded atmosphere
(:func:`fastpath.glow_transport.source_slab`). Its frame at the paper's
720 px costs ×1.30 on tiny, ×1.23 on fig5 and ×1.19 on fig6e (the studies'
``timing``, the models in turn; at 180 px fig6e ×1.43–1.46); its solve and the sources'
shadow maps, once per lighting, 0.04 s (tiny) to 1.3 s (fig5, fig6e).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class OctaveSettings:
    """The octave sum's parameters."""

    n: int = 4
    """N: number of terms (1 is single scattering), in [1, 16]."""
    a: float = 0.5
    """Extinction scale per octave, in (0, 1]."""
    b: float = 0.5
    """Contribution scale per octave, in (0, 1]."""
    c: float = 0.5
    """Phase-eccentricity scale per octave, in [0, 1]."""

    def __post_init__(self):
        if not isinstance(self.n, int) or not 1 <= self.n <= 16:
            raise ValueError(f"octaves.n = {self.n!r}: must be an integer in [1, 16]")
        for name, lo_open in (("a", True), ("b", True), ("c", False)):
            v = getattr(self, name)
            if not (0.0 < v <= 1.0 if lo_open else 0.0 <= v <= 1.0):
                raise ValueError(f"octaves.{name} = {v!r}: must be in {'(0' if lo_open else '[0'}, 1]")

    def key(self) -> tuple:
        return (self.n, self.a, self.b, self.c)


CLOUD_OCTAVES = OctaveSettings(n=4, a=0.5, b=0.95, c=0.5)
"""The cloud's octaves, chosen by measurement (``python -m experiments ms-summary``,
results/ms-study/summary.json): over the ``--grid`` of ``ms-study``, each with the transport glow, the lowest
mean over tiny, fig5 and the sunset fig6e of the mean relative error against their lowest-noise
multiple-scattering references. Wrenninge et al.'s a = b = c = ½ (:class:`OctaveSettings`' defaults) is
the grid's default row."""
GLOW_OCTAVES = OctaveSettings(n=2, a=0.15, b=0.4, c=0.0)
"""The glow's octaves: the lowest mean relative error on tiny's air alone (results/ms-study/tiny-air-only)."""

MS_MODELS = ("octaves", "transport", "diffusion", "diffusion-cloud")
"""The named multiple-scattering approximations of the fast path (:func:`ms_model`)."""
DEFAULT_MS_MODEL = "diffusion"
"""The one ``compare`` and ``figures`` use: the named model with the lowest mean over tiny, fig5 and fig6e of
the mean relative error against their lowest-noise multiple-scattering references (``python -m experiments
ms-summary``, results/ms-study/summary.json: ``best_model``)."""


MS_TRUNCATION_KM = 15.0
"""The glow table's truncation T under a multiple-scattering approximation: at least this (km). The air's
higher orders spread over many mean free paths (1/σ_t ≈ 3–4 km in fig5's air), which the paper's T = 1.5 km
cuts off; results/ms-study measures with T = 15 km."""


def ms_truncation(truncation: float) -> float:
    """T for a frame with a multiple-scattering approximation: the scene's, raised to :data:`MS_TRUNCATION_KM`."""
    return max(float(truncation), MS_TRUNCATION_KM)


def ms_model(name: str) -> dict:
    """Keyword arguments of :meth:`fastpath.renderer.FastRenderer.render` for a named approximation.

    * ``octaves``: the octave sum in the cloud (:data:`CLOUD_OCTAVES`) and in the glow (:data:`GLOW_OCTAVES`);
    * ``transport``: the octave sum in the cloud; for the glow, the point source's radiative transfer in
      the air (:mod:`fastpath.glow_transport`: no fitted parameter); under a sun, its light's higher orders
      in the air (:mod:`fastpath.sky_transport`).
    * ``diffusion``: ``transport``, and the cloud lights the air: the diffusion equation in the cloud
      (:mod:`fastpath.cloud_diffusion`) gives the light the cloud sends out, which the glow takes from
      virtual point sources where it leaves, with the faces' exitant profile, while each source's glow
      keeps only the light the cloud does not capture: its single scattering through the cloud's shadow
      from the source, per pixel (:mod:`fastpath.source_shadow`), its higher orders through that shadow
      spread over the directions their light came from (whose mean is 1 − Ω_k / 4π). The cloud's look stays
      the octave sum.
    * ``diffusion-cloud``: ``diffusion`` with the cloud's look from the diffusion as well (its orders ≥ 2
      toward the eye, in place of the octaves).

    Render such a frame with the table's T raised by :func:`ms_truncation` (``compare``, ``figures`` and
    ``render --multiple-scattering`` do).
    """
    from .glow_transport import TransportSettings
    if name == "octaves":
        return {"octaves": CLOUD_OCTAVES, "glow_ms": GLOW_OCTAVES}
    if name == "transport":
        return {"octaves": CLOUD_OCTAVES, "glow_ms": TransportSettings(), "sky_ms": True}
    from .cloud_diffusion import DiffusionSettings
    if name == "diffusion":
        return {"octaves": CLOUD_OCTAVES, "glow_ms": TransportSettings(), "sky_ms": True,
                "diffusion": DiffusionSettings(eye_emission=False)}
    if name == "diffusion-cloud":
        return {"glow_ms": TransportSettings(), "sky_ms": True, "diffusion": DiffusionSettings()}
    raise ValueError(f"multiple scattering = {name!r}: must be one of {MS_MODELS}")


ABLATIONS = ("diffusion-unshadowed", "diffusion-buildup", "diffusion-isotropic-air-sources",
             "diffusion-isotropic-higher-orders")
"""Variants of the named models that ``ms-study`` also measures, to show what one of their parts does
(:func:`ms_ablation`); never a default."""


def ms_ablation(name: str) -> dict:
    """Keyword arguments of :meth:`fastpath.renderer.FastRenderer.render` for an ablation:

    * ``diffusion-unshadowed``: ``diffusion`` with every order of each channel source's glow scaled by the
      isotropic factor (``DiffusionSettings(direct_shadow=False)``: no shadow of the cloud from the source).
    * ``diffusion-buildup``: ``diffusion`` with the cloud lit by the sources' light with the air's buildup
      factor (``air_buildup=True``: Eq. 9's direct light and the light the air scatters on the way).
    * ``diffusion-isotropic-air-sources``: ``diffusion`` with the virtual sources sending their light evenly
      in every direction (``air_profile="isotropic"``).
    * ``diffusion-isotropic-higher-orders``: ``diffusion`` with the channel sources' higher orders in the air
      scaled by 1 − Ω_k / 4π everywhere (``higher_orders="isotropic"``) instead of the diffuse shadow.
    """
    from .cloud_diffusion import DiffusionSettings
    parts = {"diffusion-unshadowed": {"direct_shadow": False}, "diffusion-buildup": {"air_buildup": True},
             "diffusion-isotropic-air-sources": {"air_profile": "isotropic"},
             "diffusion-isotropic-higher-orders": {"higher_orders": "isotropic"}}
    if name in parts:
        return {**ms_model("diffusion"), "diffusion": DiffusionSettings(eye_emission=False, **parts[name])}
    raise ValueError(f"ablation = {name!r}: must be one of {ABLATIONS}")


def describe_one(v):
    """The JSON record of one setting: None or a bool as is; the octaves', the transport table's or the
    cloud diffusion's settings with their ``model``."""
    from .cloud_diffusion import DiffusionSettings
    if v is None or isinstance(v, bool):
        return v
    if isinstance(v, DiffusionSettings):
        return {"model": "diffusion", **vars(v)}
    return {"model": "octaves" if isinstance(v, OctaveSettings) else "transport", **vars(v)}


def describe(kwargs: dict) -> dict:
    """The JSON record of :func:`ms_model`'s keyword arguments (written beside every result that uses them)."""
    return {k: describe_one(v) for k, v in kwargs.items()}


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


def octave_oracle(tau: float, cos: float, g: float, octaves: OctaveSettings) -> float:
    """The same sum in plain float64 Python, term by term."""
    total = 0.0
    for i in range(octaves.n):
        gi = g * octaves.c ** i
        den = 1 + gi * gi - 2 * gi * cos
        total += octaves.b ** i * np.exp(-octaves.a ** i * tau) * (1 - gi * gi) / (4 * np.pi * den ** 1.5)
    return float(total)
