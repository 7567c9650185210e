"""``sampling = "kulla"``: the first estimator, the light ∝ intensity and equiangular sampling MIS the exponential.

Kulla & Fajardo, "Importance Sampling Techniques for Path Tracing in Participating Media", EGSR 2012: along
the ray o + t d, with t₀ the closest approach to light k and h its distance, t = t₀ + h tan θ with θ uniform
in [θ_a, π/2) has the density h / ((θ_b − θ_a)(h² + (t − t₀)²)), which cancels the integrand's 1/r². Half the
samples take it, half an exponential free flight at the air's mean extinction; one-sample MIS (balance
heuristic) combines them. The light is drawn ∝ Ī_k. It knows neither the phase function, nor which light is
near the ray, nor the cloud, nor a ground, a bounded air or a sun: it is the baseline the benchmarks
(``bench --equal-error``, :mod:`experiments.equal_error`) measure the product estimator (:mod:`.product`)
against, in one run.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi

from scene import Storm

from ..volume import CloudVolume
from .path import PathTracer


class KullaIntegrator(PathTracer):
    """The first estimator; unbounded air and point lights only (the path tracer's walk of :mod:`.path`)."""

    sampling = "kulla"
    P_EQUIANGULAR = 0.5
    """The probability of the equiangular strategy (the exponential takes the rest)."""

    def configure(self, storm: Storm, volume: CloudVolume | None, lights_pos=None, lights_power=None):
        super().configure(storm, volume, lights_pos, lights_power)
        if self.medium.has_ground:
            raise ValueError("sampling = 'kulla' (the first estimator) has no ground: use sampling = 'product'")
        if self.medium.bounded or self.medium.has_sun:
            raise ValueError("sampling = 'kulla' (the first estimator) has no bounded air, sky or sun: "
                             "use sampling = 'product'")
        self.rate = float(max(storm.air.sigma_t.mean(), 1e-3))  # the exponential's rate, km⁻¹
        return self

    def _estimate(self, o, d, sampler, active, tg, te):
        """One-sample estimate of the point lights' single scattering along o + t d, t ∈ [0, ∞), W km⁻² sr⁻¹
        (tg, te are ∞: no ground, unbounded air)."""
        lights = self.lights
        idx, pmf = lights.dist.sample_pmf(sampler.next_1d(active), active)
        xk = dr.gather(mi.Point3f, lights.pos, idx, active)
        ik = dr.gather(mi.Color3f, lights.power, idx, active)
        t, pdf = self._distance(o, d, xk, sampler, active)
        ok = active & (t >= 0.0) & (pdf > 0.0) & dr.isfinite(t)
        x = o + t * d
        to_l = xk - x
        r = dr.norm(to_l)
        wl = to_l / r
        val, _, _ = self.medium.scattering(x, dr.dot(wl, d), ok)
        tr = self.medium.transmittance(o, d, t, sampler, ok) * self.medium.transmittance(x, wl, r, sampler, ok)
        L = tr * val * ik / (r * r * pmf * pdf)  # Eq. (2)'s integrand over the sample's density
        return dr.select(ok, L, 0.0)

    def _distance(self, o, d, xk, sampler, active):
        """(t, its density under the equiangular–exponential mixture, km⁻¹) toward the light at xk."""
        rel = xk - o
        t0 = dr.dot(rel, d)
        h = dr.maximum(dr.norm(rel - t0 * d), 1e-7)
        th_a = dr.atan2(-t0, h)
        th_b = 0.5 * math.pi - 1e-7
        p_eq = self.P_EQUIANGULAR
        use_eq = sampler.next_1d(active) < p_eq
        u = sampler.next_1d(active)
        t_eq = t0 + h * dr.tan(th_a + u * (th_b - th_a))
        t_ex = -dr.log(1.0 - u) / self.rate
        t = dr.select(use_eq, t_eq, t_ex)
        pdf = (p_eq * h / ((th_b - th_a) * (h * h + dr.square(t - t0)))
               + (1.0 - p_eq) * self.rate * dr.exp(-self.rate * t))
        return t, pdf
