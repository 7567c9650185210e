"""A low-variance reference: equiangular next-event estimation for point lights in media.

Kulla & Fajardo, "Importance Sampling Techniques for Path Tracing in
Participating Media", EGSR 2012. Along a ray x(t) = o + t d, light k at x_k
contributes ∫ T(0,t) σ_s p(cos θ) T(x_t, x_k) I_k / |x_t − x_k|² dt. Sampling t
with pdf ∝ 1 / (h² + (t − t₀)²) (t₀ the closest approach, h its distance)
cancels the 1/r² exactly; it is combined by one-sample multiple importance
sampling (balance heuristic) with exponential distance sampling at the air's
mean extinction, which serves the far part of the ray. The light is chosen
proportionally to its intensity (channel mean).

* Transmittance: the uniform air analytically, exp(−σ_t,air ℓ); the cloud
  (grey σ_t,c = κ_c ρ_c) by ratio tracking (Cramer 1978; Novák et al. 2014)
  against the majorant κ_c max ρ_c inside the box: unbiased.
* Phase: the exact per-channel mixture of the paper's model (:mod:`scene.optics`):
  σ_s p = σ_s,R p_R + σ_s,M p_HG(g_M) + ω_c κ_c ρ_c p_HG(g_c).
* Multiple scattering (``max_depth`` ≠ 2): the path continues from a real
  collision found by delta tracking with piecewise majorants (air outside the
  box, air + cloud inside; spectral null-collision weights), its direction
  sampled from the mixture phase; the equiangular estimate is made on every
  path segment; Russian roulette after ``rr_depth``. ``max_depth`` means what
  it means for ``volpath``: 2 is single scattering, −1 unbounded.

Status: validated against the quadrature of Eq. 2 in air, and per pixel
against a line-integral oracle through the cloud (slow test); through clouds
its variance is high (distance sampling ignores where the cloud's σ_s is), so
it is not yet the low-variance reference of cloudy scenes that issue #4 asks for.

The cloud density is the same grid the stock reference uses
(:func:`groundtruth.volume.converged_cloud`), read through a Mitsuba
``gridvolume`` (trilinear): both integrators see one medium.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np

from scene import Storm

from .volume import CloudVolume

INV_4PI = 1.0 / (4.0 * math.pi)


def _hg(g: float, c):
    denom = 1.0 + g * g - 2.0 * g * c
    return INV_4PI * (1.0 - g * g) / (denom * dr.sqrt(denom))


def _rayleigh(c):
    return 3.0 / (16.0 * math.pi) * (1.0 + c * c)


def _sample_hg(g: float, u):
    """cos θ of a Henyey–Greenstein sample (g > 0 forward)."""
    if abs(g) < 1e-4:
        return 1.0 - 2.0 * u
    s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u)
    return dr.clip((1.0 + g * g - s * s) / (2.0 * g), -1.0, 1.0)


def _sample_rayleigh(u):
    """cos θ with pdf ∝ 1 + cos²θ: the real root of μ³ + 3μ + 4 − 8u = 0 (Cardano)."""
    z = 2.0 * u - 1.0
    a = dr.cbrt(2.0 * z + dr.sqrt(4.0 * z * z + 1.0))
    return dr.clip(a - 1.0 / a, -1.0, 1.0)


class EquiangularIntegrator(mi.SamplingIntegrator):
    """Plugin ``equiangular`` (configure it with :meth:`configure` before rendering)."""

    def __init__(self, props=None):
        mi.SamplingIntegrator.__init__(self, props if props is not None else mi.Properties())
        props = props if props is not None else mi.Properties()
        self.max_depth = int(props.get("max_depth", 2))
        self.rr_depth = int(props.get("rr_depth", 5))
        self.p_equiangular = float(props.get("p_equiangular", 0.5))

    # ------------------------------------------------------------------ set-up
    def configure(self, storm: Storm, volume: CloudVolume | None, lights_pos=None, lights_power=None):
        pos = np.asarray(storm.sources.position if lights_pos is None else lights_pos, dtype=np.float32)
        power = np.asarray(storm.sources.intensity if lights_power is None else lights_power, dtype=np.float32)
        self.n_lights = len(pos)
        self.light_pos = mi.Point3f(pos[:, 0], pos[:, 1], pos[:, 2])
        self.light_power = mi.Color3f(power[:, 0], power[:, 1], power[:, 2])
        self.light_dist = mi.DiscreteDistribution(mi.Float(power.mean(axis=1).astype(np.float32)))
        air = storm.air
        self.sig_t_air = mi.ScalarColor3f(*[float(x) for x in air.sigma_t])
        self.sig_s_r = mi.ScalarColor3f(*[float(x) for x in air.sigma_s_rayleigh])
        self.sig_s_m = mi.ScalarColor3f(*[float(x) for x in air.sigma_s_haze])
        self.g_m = float(air.haze_g)
        self.maj_air = float(max(air.sigma_t.max(), 1e-6))
        self.vacuum_air = bool(air.sigma_t.max() < 1e-6)  # no air: a path that leaves the box escapes
        self.rate = float(max(air.sigma_t.mean(), 1e-3))
        self.has_cloud = volume is not None and float(volume.rho.max()) > 0 and storm.cloud.kappa > 0
        if self.has_cloud:
            rho = np.ascontiguousarray(np.transpose(volume.rho, (2, 1, 0))[..., None], dtype=np.float32)
            to_world = mi.ScalarTransform4f().translate(volume.lo.tolist()).scale((volume.hi - volume.lo).tolist())
            self.rho_vol = mi.load_dict({"type": "gridvolume", "grid": mi.VolumeGrid(rho), "to_world": to_world})
            self.kappa = float(storm.cloud.kappa)
            self.albedo_c = mi.ScalarColor3f(*[float(x) for x in storm.cloud.albedo])
            self.g_c = float(storm.cloud.g)
            self.lo = mi.ScalarPoint3f(*[float(x) for x in volume.lo])
            self.hi = mi.ScalarPoint3f(*[float(x) for x in volume.hi])
            self.maj_cloud = self.kappa * float(volume.rho.max()) * 1.0001
            self.maj_box = self.maj_air + self.maj_cloud
        return self

    # ------------------------------------------------------------------ medium
    def _rho(self, p, active):
        """ρ_c at p: the grid inside the box, 0 outside (a gridvolume clamps to its border instead)."""
        inside = dr.all((p >= self.lo) & (p <= self.hi))
        it = dr.zeros(mi.Interaction3f)
        it.p = p
        return dr.select(inside, self.rho_vol.eval_1(it, active & inside), 0.0)

    def _box(self, o, d):
        """(t_near, t_far) of the cloud box along o + t d (t_near > t_far: missed)."""
        dd = dr.select(dr.abs(d) < 1e-12, 1e-12, d)
        inv = dr.rcp(dd)
        ta = (self.lo - o) * inv
        tb = (self.hi - o) * inv
        return dr.max(dr.minimum(ta, tb)), dr.min(dr.maximum(ta, tb))

    @dr.syntax
    def _cloud_tr(self, o, d, tmax, sampler, active):
        """Ratio-tracking estimate of the cloud's transmittance on [0, tmax] of o + t d.

        Tracking runs in a parameter s from the box entry, not in t from o: for an
        origin far from the box (an equiangular distance can be 10⁶ km) the float32
        t + step would round back to t and the loop would never end.
        """
        tn, tf = self._box(o, d)
        t0 = dr.maximum(tn, 0.0)
        ob = o + t0 * d
        s1 = dr.minimum(tf, tmax) - t0
        s = mi.Float(0.0)
        tr = mi.Float(1.0)
        act = mi.Bool(active & (s1 > 0.0))
        inv_maj = 1.0 / self.maj_cloud
        while act:
            s += -dr.log(1.0 - sampler.next_1d(act)) * inv_maj
            act &= s < s1
            rho = self._rho(ob + s * d, act)
            tr[act] *= 1.0 - self.kappa * rho * inv_maj
        return tr

    def _transmittance(self, o, d, dist, sampler, active):
        tr = dr.exp(-mi.Color3f(self.sig_t_air) * dist)
        if self.has_cloud:
            # where the air alone leaves nothing, the product is 0 whatever the cloud does: skip tracking
            tr *= self._cloud_tr(o, d, dist, sampler, active & (dr.max(tr) > 0.0))
        return tr

    def _scattering(self, x, cos, active):
        """(σ_s p(cos θ), σ_s, cloud σ_s) at x per channel, km⁻¹ sr⁻¹ and km⁻¹."""
        sr = mi.Color3f(self.sig_s_r)
        sm = mi.Color3f(self.sig_s_m)
        val = sr * _rayleigh(cos) + sm * _hg(self.g_m, cos)
        sig_s = sr + sm
        sc = mi.Color3f(0.0)
        if self.has_cloud:
            sc = mi.Color3f(self.albedo_c) * (self.kappa * self._rho(x, active))
            val += sc * _hg(self.g_c, cos)
            sig_s += sc
        return val, sig_s, sc

    # ------------------------------------------------------------------ estimators
    def _single(self, o, d, sampler, active):
        """One-sample estimate of single scattering along o + t d, t ∈ [0, ∞), from the point lights."""
        idx, pmf = self.light_dist.sample_pmf(sampler.next_1d(active), active)
        xk = dr.gather(mi.Point3f, self.light_pos, idx, active)
        ik = dr.gather(mi.Color3f, self.light_power, idx, active)
        rel = xk - o
        t0 = dr.dot(rel, d)
        h = dr.maximum(dr.norm(rel - t0 * d), 1e-7)
        th_a = dr.atan2(-t0, h)
        th_b = 0.5 * math.pi - 1e-7
        use_eq = sampler.next_1d(active) < self.p_equiangular
        u = sampler.next_1d(active)
        t_eq = t0 + h * dr.tan(th_a + u * (th_b - th_a))
        t_ex = -dr.log(1.0 - u) / self.rate
        t = dr.select(use_eq, t_eq, t_ex)
        pdf = (self.p_equiangular * h / ((th_b - th_a) * (h * h + dr.square(t - t0)))
               + (1.0 - self.p_equiangular) * self.rate * dr.exp(-self.rate * t))
        ok = active & (t >= 0.0) & (pdf > 0.0) & dr.isfinite(t)
        x = o + t * d
        to_l = xk - x
        r = dr.norm(to_l)
        wl = to_l / r
        val, _, _ = self._scattering(x, dr.dot(wl, d), ok)
        tr = self._transmittance(o, d, t, sampler, ok) * self._transmittance(x, wl, r, sampler, ok)
        L = tr * val * ik / (r * r * pmf * pdf)
        return dr.select(ok, L, 0.0)

    @dr.syntax
    def _collide(self, o, d, sampler, active):
        """Delta tracking to the next real collision: (t, null-collision weight, found)."""
        t = mi.Float(0.0)
        w = mi.Color3f(1.0)
        found = mi.Bool(False)
        act = mi.Bool(active)
        tn, tf = mi.Float(dr.inf), mi.Float(-dr.inf)
        if dr.hint(self.has_cloud, mode="scalar"):
            tn, tf = self._box(o, d)
        has_box = tf > dr.maximum(tn, 0.0)
        while act:
            in_box = has_box & (t >= tn) & (t < tf)
            maj = dr.select(in_box, self.maj_box if self.has_cloud else self.maj_air, self.maj_air)
            boundary = dr.select(has_box & (t < tn), tn, dr.select(in_box, tf, dr.inf))
            if dr.hint(self.vacuum_air, mode="scalar"):
                act &= in_box | (boundary < dr.inf)  # outside the box, with nothing ahead: escaped
            step = -dr.log(1.0 - sampler.next_1d(act)) / maj
            cross = t + step >= boundary
            t[act] = dr.select(cross, boundary, t + step)
            coll = act & ~cross
            sig_t = mi.Color3f(self.sig_t_air)
            if dr.hint(self.has_cloud, mode="scalar"):
                sig_t += self.kappa * self._rho(o + t * d, coll & in_box) * dr.select(in_box, 1.0, 0.0)
            p_real = dr.mean(sig_t) / maj
            real = coll & (sampler.next_1d(coll) < p_real)
            null = coll & ~real
            w[null] *= (maj - sig_t) / (maj * (1.0 - p_real))
            found |= real
            act &= ~real
        return t, w, found

    def _sample_direction(self, x, d, sig_s, sc, sampler, active):
        """A direction from the per-channel mixture phase at x: (ω, pdf)."""
        sr = mi.Color3f(self.sig_s_r)
        inv = dr.select(sig_s > 0, dr.rcp(sig_s), 0.0)
        p_c = dr.mean(sc * inv)
        p_r = dr.mean(sr * inv)
        u = sampler.next_1d(active)
        v = sampler.next_1d(active)
        cos_m = _sample_hg(self.g_m, v)
        cos = dr.select(u < p_c + p_r, _sample_rayleigh(v), cos_m)
        if self.has_cloud:
            cos = dr.select(u < p_c, _sample_hg(self.g_c, v), cos)
        sin = dr.safe_sqrt(1.0 - cos * cos)
        phi = 2.0 * math.pi * sampler.next_1d(active)
        w = mi.Frame3f(d).to_world(mi.Vector3f(sin * dr.cos(phi), sin * dr.sin(phi), cos))
        pdf = p_r * _rayleigh(cos) + (1.0 - p_c - p_r) * _hg(self.g_m, cos)
        if self.has_cloud:
            pdf += p_c * _hg(self.g_c, cos)
        return w, cos, pdf

    @dr.syntax
    def sample(self, scene, sampler, ray, medium=None, active=True):
        o = mi.Point3f(ray.o)
        d = mi.Vector3f(ray.d)
        L = mi.Color3f(0.0)
        beta = mi.Color3f(1.0)
        depth = mi.UInt32(0)
        act = mi.Bool(active)
        # Another scattering vertex (order depth + 2) is allowed while depth + 3 ≤ max_depth.
        limit = mi.UInt32(2**31 if self.max_depth < 0 else self.max_depth)
        while act:
            L[act] += beta * self._single(o, d, sampler, act)
            act &= depth + 3 <= limit
            t, w_null, found = self._collide(o, d, sampler, act)
            act &= found
            x = o + t * d
            sig_t = mi.Color3f(self.sig_t_air)
            if dr.hint(self.has_cloud, mode="scalar"):
                tn, tf = self._box(o, d)
                inside = (t >= tn) & (t < tf)
                sig_t += self.kappa * self._rho(x, act & inside) * dr.select(inside, 1.0, 0.0)
            _, sig_s, sc = self._scattering(x, 0.0, act)
            wn, cos, pdf = self._sample_direction(x, d, sig_s, sc, sampler, act)
            val, _, _ = self._scattering(x, cos, act)
            beta[act] *= w_null * val / (dr.mean(sig_t) * pdf)
            o[act] = x
            d[act] = wn
            depth[act] += 1
            rr = act & (depth >= self.rr_depth)
            q = dr.minimum(dr.max(beta), 0.95)
            survive = sampler.next_1d(rr) < q
            beta[rr & survive] *= dr.rcp(q)
            act &= ~rr | survive
            act &= dr.any(beta > 0)
        return mi.Spectrum(L), mi.Bool(True), []

    def aov_names(self):
        return []

    def to_string(self):
        return f"EquiangularIntegrator[max_depth={self.max_depth}, lights={getattr(self, 'n_lights', 0)}]"


def equiangular_scene(storm: Storm, volume: CloudVolume | None, *, scattering: str = "single", width: int,
                      height: int, spp: int, seed: int = 0, max_depth: int | None = None,
                      lights_pos=None, lights_power=None, camera=None) -> tuple["mi.Scene", tuple]:
    """A Mitsuba scene holding only the sensor, rendered by the equiangular integrator (with channel moments).

    Returns (scene, keep-alive): the second item holds the Python integrator objects, which must outlive
    every render of the scene.
    """
    from .mitsuba_scene import SCATTERING, scene_dict
    from .moments import ChannelMoments

    depth = SCATTERING[scattering] if max_depth is None else max_depth
    props = mi.Properties()
    props["max_depth"] = depth
    integ = EquiangularIntegrator(props).configure(storm, volume, lights_pos, lights_power)
    cam = camera or storm.scene.camera
    d = scene_dict(cam, storm.air, _NoLights(), width=width, height=height, spp=spp, seed=seed)
    wrapper_props = mi.Properties()
    wrapper_props["nested"] = integ
    d["integrator"] = ChannelMoments(wrapper_props)
    d.pop("air")
    d["sensor"].pop("medium")
    return mi.load_dict(d), (integ, d["integrator"])


class _NoLights:
    position = np.zeros((0, 3))
    intensity = np.zeros((0, 3))
