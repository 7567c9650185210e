"""``sampling = "hybrid"``: the path tracer's share of a partition of the point lights' paths (light tracing
has the rest).

The point lights' image is an integral over paths eye → x₁ → … → x_n → light, and the scattering
coefficient at each vertex is the sum of the air's and the cloud's; expanding the product of those sums
labels every vertex *air* or *cloud*. This path tracer (directed sampling, :mod:`.directed`, at air vertices)
counts the labelled paths whose first vertex x₁ lies within D (``near``, km) of the eye, and beyond D those
whose vertices are all air; the light tracer (:mod:`.light_tracing`) counts the rest, those with a cloud
vertex and x₁ at D or farther. Each labelled path is counted once, so the sum is unbiased for any D ≥ 0.
The sun's and the sky's paths are all this tracer's. Why: a thundercloud is optically thick and lit from
next to it, so camera paths must random-walk through it before a next event finds its lit side, while
photons from the sources start where the cloud is lit.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi

from .directed import DirectedIntegrator
from .shared import roulette, sample_hg


class HybridIntegrator(DirectedIntegrator):
    """Properties ``near``: the split distance D, km (0 by default; :func:`.light_tracing.near_distance`);
    ``weight_windows`` (false): whether the light tracer splits and roulettes by the importance that
    :meth:`prepare` learns (:mod:`.weight_window`)."""

    sampling = "hybrid"
    gathers = False
    """Whether virtual point lights gather the paths whose first two segments cross clear air (:mod:`.vpl`):
    the light tracer then leaves them out."""

    def __init__(self, props=None):
        props = props if props is not None else mi.Properties()
        super().__init__(props)
        self.near = float(props.get("near", 0.0))
        self.weight_windows = bool(props.get("weight_windows", False))
        self.windows = None
        """The light tracer's :class:`~.weight_window.WeightWindows`, or None: Russian roulette alone."""

    def pilot_spp(self) -> int:
        """:data:`.weight_window.PILOT_SPP` where the windows are learned (``weight_windows`` and a cloud)."""
        from .weight_window import PILOT_SPP
        return PILOT_SPP if self.weight_windows and self.medium.has_cloud else 0

    def prepare(self, path_traced, camera, width, height, seed):
        """Learn the windows (:func:`.weight_window.pilot`) where :meth:`pilot_spp` asks for a pilot."""
        if self.pilot_spp():
            from .weight_window import pilot
            self.windows = pilot(self, path_traced, camera, width, height, seed)

    @dr.syntax
    def sample(self, scene, sampler, ray, medium=None, active=True):
        """The walk of :class:`~.path.PathTracer` with labelled vertices (:meth:`sample_component`; the next
        event's vertex is drawn apart from the path's, with its own labels, as in :mod:`.directed`). The labels
        so far: ``pure`` (every vertex air), ``t_full`` (the distance on the segment below which the whole
        σ_s p is this tracer's: D on the eye's segment, then ∞ if x₁ lies within D of the eye, else 0) and
        ``t_given`` (the distance on the segment below which the point-light share of a vertex at D or
        farther from the eye is another estimator's, negative where the rest of the path is: 0 here,
        :meth:`_given_away`)."""
        o, d, L, act, limit = self._begin(ray, sampler, active)
        eye = mi.Point3f(o)
        beta = mi.Color3f(1.0)
        depth = mi.UInt32(0)
        pure = mi.Bool(True)
        t_full = mi.Float(self.near)
        t_given = mi.Float(0.0)
        L[act] += self._estimate(o, d, sampler, act, self.medium.ground_t(o, d), self.medium.air_exit(o, d),
                                 (t_full, pure, t_given, eye))
        while act:
            act &= depth + 3 <= limit
            t, w_null, surf, act, x, f, sig_s, sc = self._next_vertex(o, d, sampler, act)
            vol = act & ~surf
            wn, _, weight, cloud = self.sample_component(x, d, sig_s, sc, sampler, vol, directed=False)
            we, _, weight_e, cloud_e = self.sample_component(x, d, sig_s, sc, sampler, vol, directed=True)
            beta_e = beta * f * weight_e
            beta[vol] *= f * weight
            t_full[act & (depth == 0)] = dr.select(t < self.near, dr.inf, 0.0)
            if dr.hint(self.medium.has_ground, mode="scalar"):
                x = self.medium.onto_ground(x, surf)
                wn, beta = self.medium.bounce(wn, beta, w_null, surf, sampler)
                we[surf] = wn
                beta_e[surf] = beta
            given_e, given = self._given_away(depth, eye, o, d, t, x, (we, wn), surf, t_given, act)
            labels_e = (t_full, pure & ~cloud_e, given_e, eye)
            ev = act & dr.any(beta_e > 0.0)  # a direction left out (directed.SIN_ALPHA_MIN) has no estimate
            L[ev] += beta_e * self._estimate(x, we, sampler, ev, self.medium.ground_t(x, we),
                                             self.medium.air_exit(x, we), labels_e)
            pure &= ~cloud
            t_given[act] = given
            if dr.hint(not (self.medium.has_sun or self.medium.has_sky), mode="scalar"):
                # nothing of this path is left for this tracer
                act &= (t_given >= 0.0) & (pure | (t_full > 0.0))
            o[act] = x
            d[act] = wn
            depth[act] += 1
            beta, act = roulette(beta, depth, act, sampler, self.rr_depth, self.rr_max)
        return mi.Spectrum(L), mi.Bool(True), []

    def photon_parts(self, camera, width, height, spp, seed, *, photons_per_sample, vpl_photons):
        """The light tracer's half (:func:`.light_tracing.light_traced_batches`, ``photons_per_sample``)."""
        from .light_tracing import light_traced_batches
        if self.medium.has_cloud:  # no cloud vertex: the path tracer has every path
            yield "light tracer", light_traced_batches(self, camera, width, height, spp, seed,
                                                       max_depth=self.max_depth,
                                                       photons_per_sample=photons_per_sample,
                                                       windows=self.windows)

    def _given_away(self, depth, eye, o, d, t, x, ws, surf, t_given, active):
        """The label ``t_given`` of each segment from x = o + t d along a direction of ``ws``: 0, the hybrid
        gives nothing of its share away (a subclass's partition does, :mod:`.vpl`)."""
        return tuple(mi.Float(0.0) for _ in ws)

    def _share(self, o, d, t, x, cos, val, ok, tg, labels):
        """This tracer's part of the point lights' σ_s p at x = o + t d: none where another estimator has the
        path (t_given < 0, or t < t_given and x at D or farther from the eye); else the whole where
        t < t_full, beyond it the air's σ_s,air p_air alone on the paths still all air (``pure``), else none;
        the ground (an air vertex, at tg) likewise."""
        t_full, pure, t_given, eye = labels
        val_air, _ = self.medium.scattering_parts(x, cos, ok)
        given = (t_given < 0.0) | ((t < t_given) & (dr.norm(x - eye) >= self.near))
        val = dr.select(given, 0.0, dr.select(t < t_full, val, dr.select(pure, val_air, 0.0)))
        g_given = (t_given < 0.0) | ((tg < t_given) & (dr.norm(o + tg * d - eye) >= self.near))
        g_scale = dr.select(~g_given & (pure | (tg < t_full)), 1.0, 0.0)
        return val, ok & dr.any(val > 0.0), g_scale

    def sample_component(self, x, d, sig_s, sc, sampler, active, directed: bool):
        """A scattering component and a direction from it (a labelled vertex): (ω, cos θ, weight σ_s,comp
        p_comp / pdf per channel, cloud?).

        The cloud's lobe with probability p_c = σ̄_s,c / σ̄_s, else the air's mixture phase. A next event's
        vertex (``directed``) mixes the lobe with the light-directed density (:meth:`_directed_direction`),
        weight σ_s,comp p_comp / (P(comp) pdf), 0 for a direction within :data:`~.directed.SIN_ALPHA_MIN` of a
        light; the path's own vertex and the light tracer's draw the lobe alone (the cloud's weight σ_s,c / p_c:
        its phase cancels). The weights are bounded."""
        med = self.medium
        inv = dr.select(sig_s > 0, dr.rcp(sig_s), 0.0)
        p_c = dr.mean(sc * inv)
        cloud = active & (sampler.next_1d(active) < p_c)
        air = active & ~cloud
        sig_air = sig_s - sc
        if directed:
            # one draw for both components: (σ_s,c, σ_s,c) is the cloud's lobe alone, (σ_s,air, 0) the air's
            comp_s = dr.select(cloud, sc, sig_air)
            w, cos, pdf, clear = self._directed_direction(x, d, comp_s, dr.select(cloud, sc, 0.0), sampler, active)
            val_air, val_cloud = med.scattering_parts(x, cos, active)
            weight = dr.select(cloud, val_cloud / dr.maximum(p_c * pdf, 1e-30),
                               val_air / dr.maximum((1.0 - p_c) * pdf, 1e-30))
            return w, cos, dr.select(active & clear, weight, 0.0), cloud
        w, cos, pdf = med.sample_phase(d, sig_air, mi.Color3f(0.0), sampler, air)
        if med.has_cloud:
            v = sampler.next_1d(cloud)
            phi = 2.0 * math.pi * sampler.next_1d(cloud)
            cos_c = sample_hg(med.g_c, v)
            sin_c = dr.safe_sqrt(1.0 - cos_c * cos_c)
            w[cloud] = mi.Frame3f(d).to_world(mi.Vector3f(sin_c * dr.cos(phi), sin_c * dr.sin(phi), cos_c))
            cos[cloud] = cos_c
        val_air, _ = med.scattering_parts(x, cos, air)
        weight = dr.select(cloud, sc / dr.maximum(p_c, 1e-30), val_air / dr.maximum((1.0 - p_c) * pdf, 1e-30))
        return w, cos, dr.select(active, weight, 0.0), cloud
