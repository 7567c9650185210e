"""``sampling = "directed"``: the product estimator, with scattering directions mixed with a light-directed density.

Why: the next segment's equiangular estimate of light k (:mod:`.product`) is ∝ 1/h, h the segment's
closest approach to the light, and phase sampling puts the direction within α of the light with probability
∝ α², so that estimate's second moment ∝ ∫ α⁻² α dα diverges, logarithmically: the heavy tail of
multiple scattering. A density ∝ 1 / sin α about the direction to a light cancels the 1/α. One-sample MIS
(balance heuristic; Veach & Guibas 1995) with the phase function keeps every direction sampled.

Only the first ``directed_depth`` vertices mix the density in. A mixed vertex's weight σ_s p / (σ_t pdf) has
the second moment c² E_p[p / pdf] > c² (Cauchy–Schwarz; 1.075 c² for an isotropic phase and p_directed 0.5),
so a walk that mixes it in at every vertex grows its second moment by c² E_p[p / pdf] / q_max per vertex
under Russian roulette (:data:`~.shared.RR_MAX_SURVIVAL`): above 1 for albedos c ≳ 0.97, where the variance
is infinite and the sample mean reads low at every finite spp. A bounded number of mixed vertices keeps it
finite.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi

from .product import ProductIntegrator


class DirectedIntegrator(ProductIntegrator):
    """Properties ``p_directed`` (0.5, in [0, 1)): the light-directed density's weight in the air;
    ``directed_depth`` (4, ≥ 0): the number of vertices from the eye that mix it in."""

    sampling = "directed"

    def __init__(self, props=None):
        props = props if props is not None else mi.Properties()
        super().__init__(props)
        self.p_directed = float(props.get("p_directed", 0.5))
        if not 0.0 <= self.p_directed < 1.0:
            raise ValueError(f"p_directed = {self.p_directed}: must be in [0, 1)")
        self.directed_depth = int(props.get("directed_depth", 4))
        if self.directed_depth < 0:
            raise ValueError(f"directed_depth = {self.directed_depth}: must be ≥ 0")

    def _sample_direction(self, x, d, sig_s, sc, sampler, active, depth):
        """A direction at the path's vertex ``depth`` (0 the eye's first) x: (ω, cos θ, pdf), the mixture phase
        mixed with the light-directed density.

        With probability p_l(x) = ``p_directed`` σ̄_s,air / σ̄_s(x), 0 from vertex ``directed_depth`` on, a light k from the point weights at x
        (:meth:`~.shared.PointLights.prob`), then the angle α between ω and the direction to k uniform in
        [0, π) and the azimuth uniform, pdf 1 / (2π² sin α); otherwise the phase (reusing its draws). p_l
        falls to 0 in the cloud, whose random walk of many vertices would compound the weights' spread."""
        med, lights = self.medium, self.lights
        w, cos, (u, v, phi) = med.draw_phase(d, sig_s, sc, sampler, active)
        p_l = self.p_directed * dr.mean(sig_s - sc) * dr.select(dr.mean(sig_s) > 0, dr.rcp(dr.mean(sig_s)), 0.0)
        p_l = dr.select(depth < self.directed_depth, p_l, 0.0)
        use_l = active & (sampler.next_1d(active) < p_l)
        total = lights.total(x, d, x, False, active)
        k = lights.pick(x, d, x, False, total, u, use_l)  # u is free again on these lanes
        to_k = dr.normalize(dr.gather(mi.Point3f, lights.pos, k, use_l) - x)
        alpha = math.pi * v
        wl = mi.Frame3f(to_k).to_world(mi.Vector3f(dr.sin(alpha) * dr.cos(phi), dr.sin(alpha) * dr.sin(phi),
                                                   dr.cos(alpha)))
        w[use_l] = wl
        cos[use_l] = dr.clip(dr.dot(wl, d), -1.0, 1.0)
        pdf = (1.0 - p_l) * med.phase_pdf(cos, sig_s, sc) + p_l * self._directed_pdf(x, w, total, active)
        return w, cos, pdf

    @dr.syntax
    def _directed_pdf(self, x, w, total, active):
        """The light-directed density of ω at x, sr⁻¹: Σ_k P(k) / (2π² sin α_k), α_k the angle to light k."""
        pdf = mi.Float(0.0)
        i = mi.UInt32(0)
        while active & (i < self.lights.n):
            to_k = dr.normalize(dr.gather(mi.Point3f, self.lights.pos, i, active) - x)
            sin_a = dr.norm(dr.cross(to_k, w))
            pdf += (self.lights.prob(i, x, w, x, False, total, active)
                    * dr.rcp(2.0 * math.pi * math.pi * dr.maximum(sin_a, 1e-12)))
            i += 1
        return pdf
