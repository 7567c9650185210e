"""``sampling = "directed"``: the product estimator, with each vertex's next event along a direction mixed
with a light-directed density.

Why: the next segment's equiangular estimate of light k (:mod:`.product`) is ∝ 1/h, h the segment's
closest approach to the light, and phase sampling puts the direction within α of the light with probability
∝ α², so that estimate's second moment ∝ ∫ α⁻² α dα diverges, logarithmically: the heavy tail of
multiple scattering. A density ∝ 1 / sin α about the direction to a light cancels the 1/α. One-sample MIS
(balance heuristic; Veach & Guibas 1995) with the phase function keeps every direction sampled.

Why the path itself goes on along a direction of the phase function alone, drawn apart: a mixed direction's
weight σ_s p / (σ_t pdf) has the mean c (the albedo) and the second moment c² E_p[p / pdf] > c²
(Cauchy–Schwarz; 1.075 c² for an isotropic phase and ``p_directed`` 0.5). In the throughput that factor
compounds: under Russian roulette (:data:`~.shared.RR_MAX_SURVIVAL`) a walk's second moment grows by
c² E_p[p / pdf] / q_max per vertex, above 1 for albedos c ≳ 0.97, so the variance is infinite and the mean
reads low at every finite spp (docs/multiple-scattering.md). As a next event the weight enters one segment's
estimate only.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi

from .product import ProductIntegrator

SIN_ALPHA_MIN = 1e-5
"""A next event along a direction whose angle α to a light has sin α below this is left out. Its segment's
line passes the light at h = r sin α, closer than float32 resolves, where the estimate (∝ 1/h toward the
light; its angle range θ_b − θ_a ∝ h away from it) times the weight (∝ sin α) computes 0 · ∞ or 0 / 0. The
two cones hold about 2e-5 / π of the light-directed draws and of their value: a bias far below any pass's
noise, for an estimate that is finite everywhere."""


class DirectedIntegrator(ProductIntegrator):
    """Property ``p_directed`` (0.5, in [0, 1)): the light-directed density's weight, in the air and the cloud."""

    sampling = "directed"

    def __init__(self, props=None):
        props = props if props is not None else mi.Properties()
        super().__init__(props)
        self.p_directed = float(props.get("p_directed", 0.5))
        if not 0.0 <= self.p_directed < 1.0:
            raise ValueError(f"p_directed = {self.p_directed}: must be in [0, 1)")

    def _vertex_directions(self, x, d, sig_s, sc, sampler, active):
        """The path's next direction from the mixture phase; the next event's, drawn apart, from
        :meth:`_directed_direction` (weights σ_s p / pdf per channel, km⁻¹)."""
        med = self.medium
        wn, cos, pdf = med.sample_phase(d, sig_s, sc, sampler, active)
        val, _, _ = med.scattering(x, cos, active)
        we, cos_e, pdf_e, clear = self._directed_direction(x, d, sig_s, sc, sampler, active)
        val_e, _, _ = med.scattering(x, cos_e, active)
        return wn, dr.select(active, val / pdf, 0.0), we, dr.select(active & clear, val_e / pdf_e, 0.0)

    def _directed_direction(self, x, d, sig_s, sc, sampler, active):
        """A direction at x: (ω, cos θ, pdf, clear of every light by :data:`SIN_ALPHA_MIN`), the mixture phase
        mixed with the light-directed density.

        With probability p_l = ``p_directed`` a light k from the point weights at x
        (:meth:`~.shared.PointLights.prob`), then the angle α between ω and the direction to k uniform in
        [0, π) and the azimuth uniform, pdf 1 / (2π² sin α); otherwise the phase (reusing its draws). The
        same p_l in the cloud as in the air: a vertex near a source inside the cloud has the same 1/h tail
        toward it (docs/multiple-scattering.md, Finding 4)."""
        med, lights = self.medium, self.lights
        w, cos, (u, v, phi) = med.draw_phase(d, sig_s, sc, sampler, active)
        p_l = self.p_directed
        use_l = active & (sampler.next_1d(active) < p_l)
        total = lights.total(x, d, x, False, active)
        k = lights.pick(x, d, x, False, total, u, use_l)  # u is free again on these lanes
        to_k = dr.normalize(dr.gather(mi.Point3f, lights.pos, k, use_l) - x)
        alpha = math.pi * v
        wl = mi.Frame3f(to_k).to_world(mi.Vector3f(dr.sin(alpha) * dr.cos(phi), dr.sin(alpha) * dr.sin(phi),
                                                   dr.cos(alpha)))
        w[use_l] = wl
        cos[use_l] = dr.clip(dr.dot(wl, d), -1.0, 1.0)
        pdf_l, clear = self._directed_pdf(x, w, total, active)
        return w, cos, (1.0 - p_l) * med.phase_pdf(cos, sig_s, sc) + p_l * pdf_l, clear

    @dr.syntax
    def _directed_pdf(self, x, w, total, active):
        """(the light-directed density of ω at x, sr⁻¹: Σ_k P(k) / (2π² sin α_k), α_k the angle to light k;
        whether sin α_k ≥ :data:`SIN_ALPHA_MIN` for every k)."""
        pdf = mi.Float(0.0)
        clear = mi.Bool(True)
        i = mi.UInt32(0)
        while active & (i < self.lights.n):
            to_k = dr.normalize(dr.gather(mi.Point3f, self.lights.pos, i, active) - x)
            sin_a = dr.norm(dr.cross(to_k, w))
            clear &= sin_a >= SIN_ALPHA_MIN
            pdf += (self.lights.prob(i, x, w, x, False, total, active)
                    * dr.rcp(2.0 * math.pi * math.pi * dr.maximum(sin_a, 1e-12)))
            i += 1
        return pdf, clear
