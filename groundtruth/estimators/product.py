"""``sampling = "product"``: the default estimator, a pair (light, distance) from two strategies under MIS.

Along a ray x(t) = o + t d, light k at x_k contributes (paper Eq. 2, with the cloud and exact transmittance)

    L_k = ∫ T(o, x_t) σ_s p(cos θ) T(x_t, x_k) I_k / |x_t − x_k|² dt.

One sample draws the pair (k, t) by one of two strategies and weighs it by the balance heuristic over both
(one-sample MIS; Veach & Guibas 1995):

* A (probability ``p_equiangular``, 0.9): k ∝ Ī_k (θ_b − θ_a) / h_k, the ray's ∫ I_k / r² dt, mixed
  defensively with k ∝ Ī_k; then the equiangular angle θ (t = t₀ + h tan θ cancels the 1/r²: Kulla &
  Fajardo, EGSR 2012) from the light's angle table, which weighs the air's phase function and transmittance
  in θ. Equiangular sampling alone ignores the phase function (the haze's HG lobe is strongly forward) and
  which of many sources is near the ray.
* B: t from the tabulated free flight, pdf σ̃(t) e^{−τ̃(t)} (σ̃ the air's mean σ_t and, in the cloud box,
  σ̄_air + κ ρ per bin: it follows the cloud's σ_s T, which A knows nothing about); then k ∝ Ī_k / r_k(t)² at
  the point, with the same defensive mixture.

Each segment also takes the ground's direct light and, in a bounded atmosphere, the sun's and the sky's
(:mod:`groundtruth.estimators.shared`). What no distance sampler removes: a pixel that contains a source
averages a 1/h singularity (h the ray's distance to the source) over its footprint, so the sub-pixel
position alone carries a heavy variance there.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from .path import PathTracer
from .shared import ground_direct, sun_and_sky


class ProductIntegrator(PathTracer):
    """The product estimator (property ``p_equiangular``: strategy A's probability, 0.9)."""

    sampling = "product"

    def __init__(self, props=None):
        props = props if props is not None else mi.Properties()
        super().__init__(props)
        self.p_equiangular = float(props.get("p_equiangular", 0.9))

    def _estimate(self, o, d, sampler, active, tg, te, labels=None):
        """One-sample estimate of single scattering along the segment o + t d, t ∈ [0, min(tg, te)), W km⁻² sr⁻¹:
        the point lights (the MIS pair of the module's docstring), the ground's direct light at tg and the sun's
        and sky's. ``labels``: the hybrid's path labels (:meth:`_share`), None here."""
        med = self.medium
        use_a = sampler.next_1d(active) < self.p_equiangular
        u_light = sampler.next_1d(active)
        u_t = sampler.next_1d(active)
        t_end = self._segment_end(tg, te)
        k, t, x, pdf, ok = self._draw(o, d, use_a, u_light, u_t, t_end, active)
        L, g_scale = self._point_light(o, d, k, t, x, pdf, ok, sampler, tg, labels)
        if med.has_ground:
            L += ground_direct(med, self.lights, o, d, tg, u_light, sampler, active, g_scale)
        if med.has_sun or med.has_sky:
            L += sun_and_sky(med, o, d, t_end, sampler, active)
        return L

    def _segment_end(self, tg, te):
        """Where the point lights' estimate ends: the ground, the air box, the nearer of both, or None (the
        whole ray: no ground and unbounded air)."""
        med = self.medium
        if med.has_ground and med.bounded:
            return dr.minimum(tg, te)
        if med.has_ground:
            return tg
        return te if med.bounded else None

    def _draw(self, o, d, use_a, u_light, u_t, t_end, active):
        """The pair (light k, distance t) from strategy A (``use_a``) or B, and its density under the mixture:
        (k, t, x = o + t d, p_A P_A(k) p_A(t | k) + p_B p_B(t) P_B(k | t), valid). B's flights past the
        segment's end contribute nothing (its density stays that of the whole ray)."""
        lights, p_a = self.lights, self.p_equiangular
        # A: the light from the ray's weights, then θ from the light's angle table
        wa_tot = lights.total(o, d, o, True, active, t_end)
        ka = lights.pick(o, d, o, True, wa_tot, u_light, active & use_a, t_end)
        t_a, _ = lights.theta_sample(lights.theta_table(ka, o, d, active & use_a, tmax=t_end), u_t)
        # B: the tabulated distance (A's lanes evaluate its density at t_a in the same walk), then the light
        tau_star = -dr.log(1.0 - u_t)
        t, tau_b, sig_b, reached = self.medium.tabulated(o, d, dr.select(use_a, t_a, dr.inf),
                                                         dr.select(use_a, dr.inf, tau_star), active)
        ok = active & reached & (t >= 0.0)
        if t_end is not None:
            ok &= t < t_end
        x = o + t * d
        wb_tot = lights.total(o, d, x, False, ok)
        kb = lights.pick(o, d, x, False, wb_tot, u_light, ok & ~use_a)
        k = dr.select(use_a, ka, kb)
        pdf_a = (lights.prob(k, o, d, x, True, wa_tot, ok, t_end)
                 * lights.theta_pdf(lights.theta_table(k, o, d, ok, tmax=t_end), t))
        pdf_b = sig_b * dr.exp(-tau_b) * lights.prob(k, o, d, x, False, wb_tot, ok)
        pdf = p_a * pdf_a + (1.0 - p_a) * pdf_b
        ok &= (pdf > 0.0) & dr.isfinite(t)
        return k, t, x, pdf, ok

    def _point_light(self, o, d, k, t, x, pdf, ok, sampler, tg, labels):
        """(f(k, t) / pdf, the ground's share for :func:`~.shared.ground_direct`): light k's single scattering
        at x, T(o, x) σ_s p(cos θ) T(x, x_k) I_k / r² over the pair's density, W km⁻² sr⁻¹."""
        xk = dr.gather(mi.Point3f, self.lights.pos, k, ok)
        ik = dr.gather(mi.Color3f, self.lights.power, k, ok)
        to_l = xk - x
        r = dr.norm(to_l)
        wl = to_l / r
        val, _, _ = self.medium.scattering(x, dr.dot(wl, d), ok)
        val, ok, g_scale = self._share(o, d, t, x, dr.dot(wl, d), val, ok, tg, labels)
        tr = self.medium.transmittance(o, d, t, sampler, ok) * self.medium.transmittance(x, wl, r, sampler, ok)
        return dr.select(ok, tr * val * ik / (r * r * pdf), 0.0), g_scale  # Eq. (2)'s integrand over its pdf

    def _share(self, o, d, t, x, cos, val, ok, tg, labels):
        """The part of σ_s p this tracer counts, and of the ground's point-light term: here all of both."""
        return val, ok, mi.Float(1.0)
