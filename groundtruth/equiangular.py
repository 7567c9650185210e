"""A low-variance reference: equiangular next-event estimation for point lights in media.

Kulla & Fajardo, "Importance Sampling Techniques for Path Tracing in
Participating Media", EGSR 2012. Along a ray x(t) = o + t d, light k at x_k
contributes ∫ T(0,t) σ_s p(cos θ) T(x_t, x_k) I_k / |x_t − x_k|² dt. Writing
t = t₀ + h tan θ (t₀ the closest approach, h its distance) cancels the 1/r²
exactly: dt / r² = dθ / h.

The estimator (``sampling = "product"``, the default) draws the pair (light k,
distance t) by one of two strategies and weighs the sample by the balance
heuristic over both (one-sample MIS):

* A (probability ``p_equiangular`` = 0.9): k ∝ Ī_k (π/2 − θ_a,k) / h_k, the
  ray's ∫ I_k / r² dt, mixed defensively with k ∝ Ī_k (``light_defensive``);
  then θ from a table of ``n_theta`` bins over [θ_a, π/2) weighing the air's
  integrand in θ, (σ_s,R p_R + σ_s,M p_HG)(cos = −sin θ) e^{−σ̄ (t + r)},
  plus a floor. Equiangular sampling alone ignores the phase function (the
  haze HG, g = 0.7, spans a factor 180 from forward to backward) and the light's distance to the
  ray (50 sources of which one dominates near the stroke): on fig5 the table
  and the ray's light choice cut the per-sample relative variance c from 11.5
  to 1.0.
* B: t from a tabulated free flight, pdf σ̃(t) e^{−τ̃(t)} with σ̃ the air's
  mean σ_t and, in the cloud box, σ̄_air + κ ρ at the midpoints of bins one grid
  cell long (a deterministic approximation used only as a density: the
  estimate uses the exact, tracked transmittance); then k ∝ Ī_k / r_k(t)² at
  the point (with the same defensive mixture). It follows the cloud's σ_s T,
  which A knows nothing about.

``sampling = "kulla"`` is the first estimator (light ∝ intensity,
equiangular MIS exponential at the air's mean extinction), kept so that the
gain is measured in one run (``bench --equal-error``).

* Transmittance: the uniform air analytically, exp(−σ_t,air ℓ); the cloud
  (grey σ_t,c = κ_c ρ_c) by ratio tracking (Cramer 1978; Novák et al. 2014)
  against the majorant κ_c max ρ_c inside the box: unbiased.
* Phase: the exact per-channel mixture of the paper's model (:mod:`scene.optics`):
  σ_s p = σ_s,R p_R + σ_s,M p_HG(g_M) + ω_c κ_c ρ_c p_HG(g_c).
* Multiple scattering (``max_depth`` ≠ 2): the path continues from a real
  collision found by delta tracking with piecewise majorants (air outside the
  box, air + cloud inside; spectral null-collision weights), its direction
  sampled from the mixture phase; the estimate above is made on every path
  segment; Russian roulette after ``rr_depth``. ``max_depth`` means what it
  means for ``volpath``: 2 is single scattering, −1 unbounded.

* ``sampling = "directed"``: the scattering directions mixed with a light-directed density whose
  1/sin α cancels the next segment's 1/h (:meth:`EquiangularIntegrator._sample_direction`): double
  scattering's per-sample relative variance on tiny, median pixel 8.2 → 4.4, 99th percentile 202 → 60.
  ``sampling = "hybrid"``: directed, with labelled vertices, for the point lights' all-air paths (and
  those whose first vertex is near the eye), light tracing for their paths through the cloud
  (:mod:`groundtruth.light_tracing`).

* A bounded atmosphere, a sun and a sky (paper Fig. 6e,f; :mod:`scene.atmosphere`): every path segment ends
  at the ground or where it leaves the air box, and the air's transmittance counts only the length inside
  it. Per segment one more distance sample, from the tabulated free flight truncated to the segment, takes
  the sun's next event (σ_s p E_s,0 and the tracked transmittance toward the sun) and a phase-sampled sky
  direction (σ_s L_sky and the transmittance to the sky); the ground adds the sun's (ρ/π) cos θ E_s,0 term
  and a cosine-sampled sky; the camera sees the sky through the air. Checked against the sun's quadrature
  (:func:`scene.quadrature.single_scattering_sun`) and against volpath through cloud and ground
  (tests/groundtruth/test_sunset.py).

Validation: the quadrature of Eq. 2 in air (isotropic, Rayleigh, HG); each
strategy alone and the first estimator against the default mixture through
cloud and air; per pixel against a line-integral oracle through the cloud and
against stock ``volpath`` at depths 2, 3 and −1 (slow tests).

What no distance sampler removes: the pixels that contain a source. Their
radiance is the footprint average of a 1/h singularity (h the ray's distance
to the source), so the sub-pixel position alone has a heavy variance. With
the first estimator the 20 brightest pixels of fig5 at 90×60 carried 70 % of
the image's variance; with this one the per-sample relative variance is ≈ 1
everywhere (c = 1.03 over the image, 1.11 without the 30 brightest pixels).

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
INV_PI = 1.0 / math.pi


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


def _theta_end(t0, h, tmax):
    """θ_b of the segment's end: π/2 (less a margin that keeps tan finite) without one."""
    end = 0.5 * math.pi - 1e-7
    return end if tmax is None else dr.minimum(dr.atan2(tmax - t0, h), end)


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
        self.p_equiangular = float(props.get("p_equiangular", 0.9))
        self.sampling = str(props.get("sampling", "product"))
        if self.sampling not in ("product", "directed", "hybrid", "kulla"):
            raise ValueError(f"sampling = {self.sampling!r}: must be 'product', 'directed', 'hybrid' or 'kulla'")
        self.product_sampling = self.sampling != "kulla"
        self.directed = self.sampling in ("directed", "hybrid")
        self.hybrid = self.sampling == "hybrid"
        self.near = float(props.get("near", 0.0))  # the hybrid's split distance D (km), set by configure's caller
        self.p_directed = float(props.get("p_directed", 0.5))
        if not 0.0 <= self.p_directed < 1.0:
            raise ValueError(f"p_directed = {self.p_directed}: must be in [0, 1)")
        self.bin_cells = float(props.get("bin_cells", 1.0))
        self.light_defensive = float(props.get("light_defensive", 0.5))
        self.n_theta = int(props.get("n_theta", 16))
        self.light_table = int(props.get("light_table", 0))
        self.theta_floor = float(props.get("theta_floor", 0.01))

    # ------------------------------------------------------------------ set-up
    def configure(self, storm: Storm, volume: CloudVolume | None, lights_pos=None, lights_power=None):
        pos = np.asarray(storm.sources.position if lights_pos is None else lights_pos, dtype=np.float32)
        power = np.asarray(storm.sources.intensity if lights_power is None else lights_power, dtype=np.float32)
        self.n_lights = len(pos)
        self.light_pos = mi.Point3f(pos[:, 0], pos[:, 1], pos[:, 2])
        self.light_power = mi.Color3f(power[:, 0], power[:, 1], power[:, 2])
        self.light_dist = mi.DiscreteDistribution(mi.Float(power.mean(axis=1).astype(np.float32)))
        self.light_mean = mi.Float(power.mean(axis=1).astype(np.float32))
        self.light_mean_sum = float(max(power.mean(axis=1).sum(), 1e-30))
        air = storm.air
        self.sig_t_air = mi.ScalarColor3f(*[float(x) for x in air.sigma_t])
        self.sig_s_r = mi.ScalarColor3f(*[float(x) for x in air.sigma_s_rayleigh])
        self.sig_s_m = mi.ScalarColor3f(*[float(x) for x in air.sigma_s_haze])
        self.g_m = float(air.haze_g)
        self.maj_air = float(max(air.sigma_t.max(), 1e-6))
        self.vacuum_air = bool(air.sigma_t.max() < 1e-6)  # no air: a path that leaves the box escapes
        self.rate = float(max(air.sigma_t.mean(), 1e-3))
        self.rate_air = float(air.sigma_t.mean())  # the tabulated free flight's σ̃ outside the cloud (grey)
        g = storm.scene.ground
        self.has_ground = bool(g.enabled)
        if self.has_ground and not self.product_sampling:
            raise ValueError("sampling = 'kulla' (the first estimator) has no ground: use sampling = 'product'")
        self.g_height = float(g.height)
        self.g_extent = float(g.extent)
        self.g_albedo = mi.ScalarColor3f(*[float(x) for x in g.albedo])
        a = storm.scene.atmosphere
        self.bounded = bool(a.bounded)
        self.has_sky = self.bounded and max(a.sky_radiance) > 0.0
        self.has_sun = bool(storm.scene.sun.enabled)
        if (self.bounded or self.has_sun) and not self.product_sampling:
            raise ValueError("sampling = 'kulla' (the first estimator) has no bounded air, sky or sun: "
                             "use sampling = 'product'")
        if self.bounded:
            lo, hi = a.box()
            self.air_lo = mi.ScalarPoint3f(*[float(x) for x in lo])
            self.air_hi = mi.ScalarPoint3f(*[float(x) for x in hi])
        self.sky = mi.ScalarColor3f(*[float(x) for x in a.sky_radiance])
        self.sun_dir = mi.ScalarVector3f(*[float(x) for x in storm.scene.sun.direction()])
        self.sun_E = mi.ScalarColor3f(*[float(x) for x in storm.scene.sun.irradiance])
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
            self.bin = self.bin_cells * float(np.max(volume.cell))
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

    def _ground_t(self, o, d):
        """t where o + t d meets the ground square (∞ if it does not, or there is no ground)."""
        if not self.has_ground:
            return mi.Float(dr.inf)
        dz = dr.select(dr.abs(d.z) < 1e-12, -1e-12, d.z)
        t = (self.g_height - o.z) / dz
        p = o + t * d
        hit = (t > 0.0) & (dr.abs(p.x) <= self.g_extent) & (dr.abs(p.y) <= self.g_extent)
        return dr.select(hit, t, dr.inf)

    def _air_exit(self, o, d):
        """t where o + t d (o inside) leaves the bounded air (∞ for unbounded air)."""
        if not self.bounded:
            return mi.Float(dr.inf)
        dd = dr.select(dr.abs(d) < 1e-12, 1e-12, d)
        inv = dr.rcp(dd)
        ta = (self.air_lo - o) * inv
        tb = (self.air_hi - o) * inv
        return dr.maximum(dr.min(dr.maximum(ta, tb)), 0.0)

    def _transmittance(self, o, d, dist, sampler, active):
        """T(o, o + dist d) per channel: the air (only inside its box, if bounded), the ground, the cloud;
        dist = ∞ gives the transmittance to the sky."""
        air_len = dr.minimum(dist, self._air_exit(o, d)) if self.bounded else dist
        tr = dr.exp(-mi.Color3f(self.sig_t_air) * air_len)
        if self.has_ground:  # the opaque ground between the ends (a shadow ray to a light)
            tr = dr.select(self._ground_t(o, d) < dist * (1.0 - 1e-5), 0.0, tr)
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

    # ------------------------------------------------------------------ light selection
    def _light_weight(self, i, o, d, x, ray: bool, active, tmax=None):
        """The unnormalised selection weight of light i: w_A = Ī_i ∫₀^tmax dt / r_i(t)² = Ī_i (θ_b − θ_a) / h
        for the ray o + t d (ray=True; tmax the ground hit or ∞), or w_B = Ī_i / |x − x_i|² at the point x."""
        xk = dr.gather(mi.Point3f, self.light_pos, i, active)
        mean = dr.gather(mi.Float, self.light_mean, i, active)
        if dr.hint(ray and self.light_table > 0, mode="scalar"):
            t0, h, th_a, dth, g, total = self._theta_table(i, o, d, active, self.light_table, floor=False, tmax=tmax)
            return mean * total * dth / h
        if dr.hint(ray, mode="scalar"):
            rel = xk - o
            t0 = dr.dot(rel, d)
            h = dr.maximum(dr.norm(rel - t0 * d), 1e-7)
            return mean * (_theta_end(t0, h, tmax) - dr.atan2(-t0, h)) / h
        return mean * dr.rcp(dr.maximum(dr.squared_norm(xk - x), 1e-12))

    def _light_prob(self, i, o, d, x, ray: bool, total, active, tmax=None):
        """P(i): the defensive mixture (1 − a) w_i / Σ w + a Ī_i / Σ Ī, a = ``light_defensive``.

        The geometric weight ignores the cloud: a light deep inside it has a large w and no
        contribution; the intensity term bounds the loss there to a factor 1 / a."""
        a = self.light_defensive
        mean = dr.gather(mi.Float, self.light_mean, i, active)
        return (1.0 - a) * self._light_weight(i, o, d, x, ray, active, tmax) / total + a * mean / self.light_mean_sum

    @dr.syntax
    def _light_total(self, o, d, x, ray: bool, active, tmax=None):
        """Σ_i w_i (see :meth:`_light_weight`)."""
        total = mi.Float(0.0)
        i = mi.UInt32(0)
        while active & (i < self.n_lights):
            total += self._light_weight(i, o, d, x, ray, active, tmax)
            i += 1
        return dr.maximum(total, 1e-30)

    @dr.syntax
    def _light_pick(self, o, d, x, ray: bool, total, u, active, tmax=None):
        """A light drawn from :meth:`_light_prob` by inverting its CDF at u."""
        cum = mi.Float(0.0)
        idx = mi.UInt32(self.n_lights - 1)
        found = mi.Bool(False)
        i = mi.UInt32(0)
        while active & (i < self.n_lights):
            cum += self._light_prob(i, o, d, x, ray, total, active, tmax)
            hit = ~found & (cum > u)
            idx[hit] = i
            found |= hit
            i += 1
        return idx

    # ------------------------------------------------------------------ the angle table
    def _theta_table(self, k, o, d, active, n=None, floor=True, tmax=None):
        """The equiangular variable θ (t = t₀ + h tan θ, θ ∈ [θ_a, θ_b), θ_b that of tmax) of light k, in bins.

        Bin j weighs the air's single-scattering integrand in θ at its centre, the channel mean of
        (σ_s,R p_R + σ_s,M p_HG)(cos = −sin θ) e^{−σ̄ (t + r)} (the 1/r² is already cancelled), plus
        ``theta_floor`` times the mean so that every θ keeps a density (the cloud is not in the
        table; strategy B follows it). Returns (t₀, h, θ_a, Δθ, weights, their sum).
        """
        xk = dr.gather(mi.Point3f, self.light_pos, k, active)
        rel = xk - o
        t0 = dr.dot(rel, d)
        h = dr.maximum(dr.norm(rel - t0 * d), 1e-7)
        th_a = dr.atan2(-t0, h)
        n = self.n_theta if n is None else n
        dth = (_theta_end(t0, h, tmax) - th_a) / n
        sr = dr.mean(mi.Color3f(self.sig_s_r))
        sm = dr.mean(mi.Color3f(self.sig_s_m))
        g = []
        for j in range(n):
            th = th_a + (j + 0.5) * dth
            c = -dr.sin(th)
            tj = t0 + h * dr.tan(th)
            rj = h / dr.maximum(dr.cos(th), 1e-12)
            g.append((sr * _rayleigh(c) + sm * _hg(self.g_m, c)) * dr.exp(-self.rate_air * (tj + rj)))
        if not floor:
            return t0, h, th_a, dth, g, sum(g)
        mean = sum(g) / n
        g = [gj + self.theta_floor * mean + 1e-30 for gj in g]
        return t0, h, th_a, dth, g, sum(g)

    def _theta_sample(self, table, u):
        """(t, pdf of t): bin j with probability g_j / Σ g, θ uniform in it (u reused)."""
        t0, h, th_a, dth, g, total = table
        target = u * total
        cum = mi.Float(0.0)
        th = mi.Float(th_a + len(g) * dth)  # θ_b: reached only by rounding
        pick = mi.Float(g[-1])
        found = mi.Bool(False)
        for j, gj in enumerate(g):
            hit = ~found & (cum + gj > target)
            th = dr.select(hit, th_a + (j + dr.clip((target - cum) / gj, 0.0, 1.0)) * dth, th)
            pick = dr.select(hit, gj, pick)
            found |= hit
            cum += gj
        t = t0 + h * dr.tan(th)
        return t, pick / (total * dth) * h / (h * h + dr.square(t - t0))

    def _theta_pdf(self, table, t):
        """The density of t under :meth:`_theta_sample` (0 for t < 0)."""
        t0, h, th_a, dth, g, total = table
        j = dr.clip(dr.floor((dr.atan2(t - t0, h) - th_a) / dth), 0, self.n_theta - 1)
        pick = mi.Float(g[0])
        for jj in range(1, self.n_theta):
            pick = dr.select(j == jj, g[jj], pick)
        return dr.select(t >= 0.0, pick / (total * dth) * h / (h * h + dr.square(t - t0)), 0.0)

    # ------------------------------------------------------------------ tabulated free flight
    @dr.syntax
    def _tabulated(self, o, d, t_stop, tau_stop, active):
        """Walk the piecewise-constant extinction σ̃ along o + t d until t = t_stop or τ̃ = tau_stop.

        σ̃ is the air's mean σ_t outside the cloud box and σ̄_air + κ ρ(bin midpoint) in bins of
        ``self.bin`` km from the box entry: a deterministic approximation of the medium, used only
        as a sampling density (the estimate itself uses the exact, tracked transmittance). Returns
        (t, τ̃(t), σ̃(t), reached): sampling passes t_stop = ∞ and tau_stop = τ* ~ Exp(1), so
        pdf(t) = σ̃(t) e^{−τ̃(t)}; evaluation passes the t and tau_stop = ∞. ``reached`` is False
        where the medium ends before τ* (no sample; only possible without air).
        """
        sa = self.rate_air
        te, tf = mi.Float(dr.inf), mi.Float(dr.inf)
        if dr.hint(self.has_cloud, mode="scalar"):
            tn, tfar = self._box(o, d)
            hit = tfar > dr.maximum(tn, 0.0)
            te = dr.select(hit, dr.maximum(tn, 0.0), dr.inf)
            tf = dr.select(hit, tfar, dr.inf)
        # the air in front of the box (or the whole ray)
        t = mi.Float(0.0)
        tau = mi.Float(0.0)
        sig = mi.Float(sa)
        done = mi.Bool(~active)
        seg_end = te
        stop_t = t_stop <= seg_end
        stop_tau = (tau_stop <= sa * seg_end) & (sa > 0.0)
        by_tau = stop_tau & (~stop_t | (tau_stop <= sa * t_stop))
        t[~done] = dr.select(by_tau, tau_stop / sa, dr.select(stop_t, t_stop, seg_end))
        tau[~done] = dr.select(by_tau, tau_stop, sa * t)
        done |= by_tau | stop_t
        # the cloud box, bin by bin
        if dr.hint(self.has_cloud, mode="scalar"):
            a = mi.Float(te)
            while ~done & (a < tf):
                b = dr.minimum(a + self.bin, tf)
                rho = self._rho(o + (0.5 * (a + b)) * d, ~done)
                sig[~done] = sa + self.kappa * rho
                stop_t = t_stop <= b
                stop_tau = tau_stop <= tau + sig * (b - a)
                by_tau = stop_tau & (~stop_t | (tau_stop <= tau + sig * (t_stop - a)))
                tn_ = dr.select(by_tau, a + (tau_stop - tau) / dr.maximum(sig, 1e-30), dr.select(stop_t, t_stop, b))
                tau[~done] = dr.select(by_tau, tau_stop, tau + sig * (tn_ - a))
                t[~done] = tn_
                done |= by_tau | stop_t
                a = b
        # the air behind the box
        rest = ~done
        sig[rest] = sa
        by_tau = rest & (sa > 0.0) & ((tau_stop - tau) <= sa * (t_stop - tf))
        t_end = dr.select(by_tau, tf + (tau_stop - tau) / dr.maximum(sa, 1e-30), t_stop)
        tau[rest] = dr.select(by_tau, tau_stop, tau + sa * (t_end - tf))
        t[rest] = t_end
        reached = active & dr.isfinite(t)
        return t, tau, sig, reached

    # ------------------------------------------------------------------ estimators
    def _single(self, o, d, sampler, active, tg=None, te=None, t_full=None, pure=None):
        """One-sample estimate of single scattering along o + t d, t ∈ [0, ∞), from the point lights.

        Two strategies over the pair (light k, distance t), combined by one-sample MIS (balance
        heuristic):
          A. k ∝ Ī_k ∫ dt / r_k² along the ray, then t equiangular toward k (cancels 1/r_k²);
          B. t from the tabulated free flight, pdf σ̃(t) e^{−τ̃(t)} (follows where the cloud's
             σ_s T is), then k ∝ Ī_k / r_k(t)² at that point.
        The estimate is f(k, t) / (p_A P_A(k) p_A(t | k) + p_B p_B(t) P_B(k | t)). The segment ends at the
        ground (t_g) or where it leaves a bounded air (t_e). The sun and the sky add their own estimate
        (:meth:`_sun_sky`), the ground its direct light (:meth:`_ground_direct`).

        The hybrid (``t_full``, ``pure`` given; :mod:`groundtruth.light_tracing`): the point lights' term
        takes the whole σ_s p where t < t_full and, beyond, the air's σ_s,air p_air alone on the lanes whose
        path is still all air (``pure``); the light tracer has the rest. The sun's and sky's terms are whole.
        """
        if dr.hint(not self.product_sampling, mode="scalar"):
            return self._single_v1(o, d, sampler, active)
        p_a = self.p_equiangular
        use_a = sampler.next_1d(active) < p_a
        u_light = sampler.next_1d(active)
        u_t = sampler.next_1d(active)
        if self.has_ground and tg is None:  # the segment ends at the ground
            tg = self._ground_t(o, d)
        if self.bounded and te is None:  # or where it leaves the air
            te = self._air_exit(o, d)
        t_ground = tg
        tg = None
        if self.has_ground or self.bounded:
            tg = dr.minimum(t_ground, te) if (self.has_ground and self.bounded) else (t_ground if self.has_ground else te)
        # strategy A: the light from the ray's weights, then θ from the light's angle table
        wa_tot = self._light_total(o, d, o, True, active, tg)
        ka = self._light_pick(o, d, o, True, wa_tot, u_light, active & use_a, tg)
        t_a, _ = self._theta_sample(self._theta_table(ka, o, d, active & use_a, tmax=tg), u_t)
        # strategy B: the tabulated distance (A's lanes evaluate its pdf at t_a in the same walk)
        tau_star = -dr.log(1.0 - u_t)
        t, tau_b, sig_b, reached = self._tabulated(o, d, dr.select(use_a, t_a, dr.inf),
                                                  dr.select(use_a, dr.inf, tau_star), active)
        ok = active & reached & (t >= 0.0)
        if tg is not None:
            ok &= t < tg  # B's flights past the segment's end: no contribution (the pdf stays that of the whole ray)
        x = o + t * d
        wb_tot = self._light_total(o, d, x, False, ok)
        kb = self._light_pick(o, d, x, False, wb_tot, u_light, ok & ~use_a)
        k = dr.select(use_a, ka, kb)
        # both strategies' densities of (k, t)
        xk = dr.gather(mi.Point3f, self.light_pos, k, ok)
        ik = dr.gather(mi.Color3f, self.light_power, k, ok)
        pdf_a = (self._light_prob(k, o, d, x, True, wa_tot, ok, tg)
                 * self._theta_pdf(self._theta_table(k, o, d, ok, tmax=tg), t))
        pdf_b = sig_b * dr.exp(-tau_b) * self._light_prob(k, o, d, x, False, wb_tot, ok)
        pdf = p_a * pdf_a + (1.0 - p_a) * pdf_b
        ok &= (pdf > 0.0) & dr.isfinite(t)
        to_l = xk - x
        r = dr.norm(to_l)
        wl = to_l / r
        val, _, _ = self._scattering(x, dr.dot(wl, d), ok)
        g_scale = mi.Float(1.0)
        if dr.hint(t_full is not None, mode="scalar"):
            val_air, _ = self._scattering_parts(x, dr.dot(wl, d), ok)
            val = dr.select(t < t_full, val, dr.select(pure, val_air, 0.0))
            ok &= dr.any(val > 0.0)
            g_scale = dr.select(pure | (t_ground < t_full), 1.0, 0.0)  # the ground is an air vertex
        tr = self._transmittance(o, d, t, sampler, ok) * self._transmittance(x, wl, r, sampler, ok)
        L = dr.select(ok, tr * val * ik / (r * r * pdf), 0.0)
        if self.has_ground:
            L += self._ground_direct(o, d, t_ground, u_light, sampler, active, g_scale)
        if self.has_sun or self.has_sky:
            L += self._sun_sky(o, d, tg, sampler, active)
        return L

    def _sun_sky(self, o, d, t_end, sampler, active):
        """One-sample estimate of the sun's and the sky's single scattering along o + t d, t ∈ [0, t_end).

        t is drawn from the tabulated free flight truncated to the segment, pdf σ̃ e^{−τ̃(t)} / (1 − e^{−τ̃(t_end)});
        at x = o + t d the sun adds σ_s p(ω_s · d) E_s,0 T(x → sky along ω_s) and the sky, with ω drawn from
        the phase function at x (weight σ_s p / pdf = σ_s), σ_s L_sky T(x → sky along ω); both times T(o, x).
        Radiance in W km⁻² sr⁻¹."""
        _, tau_end, _, _ = self._tabulated(o, d, t_end, mi.Float(dr.inf), active)
        mass = 1.0 - dr.exp(-tau_end)
        act = active & (mass > 1e-7) & dr.isfinite(t_end)
        u = sampler.next_1d(act)
        tau_star = -dr.log(1.0 - u * mass)
        t, tau, sig, reached = self._tabulated(o, d, mi.Float(dr.inf), tau_star, act)
        act &= reached & (t < t_end)
        pdf = sig * dr.exp(-tau) / dr.maximum(mass, 1e-30)
        act &= pdf > 0.0
        x = o + t * d
        tr_eye = self._transmittance(o, d, t, sampler, act)
        L = mi.Color3f(0.0)
        if self.has_sun:
            wsun = mi.Vector3f(self.sun_dir)
            val, _, _ = self._scattering(x, dr.dot(wsun, d), act)
            L += val * mi.Color3f(self.sun_E) * self._transmittance(x, wsun, mi.Float(dr.inf), sampler, act)
        if self.has_sky:
            _, sig_s, sc = self._scattering(x, 0.0, act)
            # the direction is drawn from the channel-mean mixture phase (never toward the point lights: this
            # is the sky's estimate): weight (σ_s p)(λ) / pdf
            w, cos, pdf_w = self._sample_direction(x, d, sig_s, sc, sampler, act, directed=False)
            val, _, _ = self._scattering(x, cos, act)
            L += val / dr.maximum(pdf_w, 1e-30) * mi.Color3f(self.sky) * self._transmittance(
                x, w, mi.Float(dr.inf), sampler, act)
        return dr.select(act, tr_eye * L / pdf, 0.0)

    def _ground_direct(self, o, d, tg, u, sampler, active, point_scale=1.0):
        """T(o, x_g) (ρ_g / π) cos θ_k I_k T(x_g, x_k) / r_k² at the ground point x_g = o + t_g d, the light k
        drawn ∝ Ī_k / r_k² (defensive mixture): the ground's direct term in W km⁻² sr⁻¹ (the point lights'
        part times ``point_scale``, 0 where the hybrid's light tracer has it)."""
        hit = active & dr.isfinite(tg) & (point_scale > 0.0)
        xg = o + tg * d
        xg.z = self.g_height + 1e-6  # just above the plane: the shadow ray must not meet it
        tot = self._light_total(o, d, xg, False, hit)
        k = self._light_pick(o, d, xg, False, tot, u, hit)
        pk = self._light_prob(k, o, d, xg, False, tot, hit)
        xk = dr.gather(mi.Point3f, self.light_pos, k, hit)
        ik = dr.gather(mi.Color3f, self.light_power, k, hit)
        to_l = xk - xg
        r = dr.norm(to_l)
        wl = to_l / r
        cos = wl.z
        hit &= (cos > 0.0) & (pk > 0.0)
        tr = self._transmittance(o, d, tg, sampler, hit) * self._transmittance(xg, wl, r, sampler, hit)
        L = dr.select(hit, tr * mi.Color3f(self.g_albedo) * (INV_PI * cos) * ik / (r * r * pk), 0.0)
        if self.has_sun or self.has_sky:
            # the sun's (ρ_g / π) cos θ_s E_s,0 T and the sky's ρ_g L_sky T with ω cosine-distributed
            seen = active & dr.isfinite(tg)
            lg = mi.Color3f(0.0)
            if self.has_sun:
                wsun = mi.Vector3f(self.sun_dir)
                lg += (INV_PI * wsun.z) * mi.Color3f(self.sun_E) * self._transmittance(
                    xg, wsun, mi.Float(dr.inf), sampler, seen)
            if self.has_sky:
                w = mi.warp.square_to_cosine_hemisphere(sampler.next_2d(seen))
                lg += mi.Color3f(self.sky) * self._transmittance(xg, w, mi.Float(dr.inf), sampler, seen)
            L += dr.select(seen, self._transmittance(o, d, tg, sampler, seen) * mi.Color3f(self.g_albedo) * lg, 0.0)
        return L

    def _single_v1(self, o, d, sampler, active):
        """The first estimator (``sampling = "kulla"``): the light ∝ intensity, equiangular MIS exponential at
        the air's mean extinction. Kept to measure what the product sampling gains, in one run."""
        idx, pmf = self.light_dist.sample_pmf(sampler.next_1d(active), active)
        xk = dr.gather(mi.Point3f, self.light_pos, idx, active)
        ik = dr.gather(mi.Color3f, self.light_power, idx, active)
        rel = xk - o
        t0 = dr.dot(rel, d)
        h = dr.maximum(dr.norm(rel - t0 * d), 1e-7)
        th_a = dr.atan2(-t0, h)
        th_b = 0.5 * math.pi - 1e-7
        p_eq = 0.5
        use_eq = sampler.next_1d(active) < p_eq
        u = sampler.next_1d(active)
        t_eq = t0 + h * dr.tan(th_a + u * (th_b - th_a))
        t_ex = -dr.log(1.0 - u) / self.rate
        t = dr.select(use_eq, t_eq, t_ex)
        pdf = (p_eq * h / ((th_b - th_a) * (h * h + dr.square(t - t0)))
               + (1.0 - p_eq) * self.rate * dr.exp(-self.rate * t))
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
    def _collide(self, o, d, sampler, active, tmax):
        """Delta tracking to the next real collision before tmax (the ground): (t, null-collision weight, found);
        not found with t = tmax finite means the path reached the ground."""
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
            boundary = dr.minimum(dr.select(has_box & (t < tn), tn, dr.select(in_box, tf, dr.inf)), tmax)
            if dr.hint(self.vacuum_air, mode="scalar"):
                act &= in_box | (boundary < dr.inf)  # outside the box, with nothing ahead: escaped
            step = -dr.log(1.0 - sampler.next_1d(act)) / maj
            cross = t + step >= boundary
            t[act] = dr.select(cross, boundary, t + step)
            act &= ~(cross & (boundary >= tmax))  # reached the ground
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

    def _sample_direction(self, x, d, sig_s, sc, sampler, active, directed: bool | None = None):
        """A direction at x: (ω, cos θ, pdf). ``product``: from the per-channel mixture phase.

        ``directed`` (one-sample MIS, balance heuristic): with probability p_l(x) = ``p_directed`` ·
        σ̄_s,air / σ̄_s(x) a light k from :meth:`_light_prob` at x, then the angle α between ω and the
        direction to k uniform in [0, π) and the azimuth uniform, pdf 1 / (2π² sin α); otherwise the phase.
        Why: the next segment's equiangular estimate of light k is ∝ 1/h, h the segment's closest
        approach, and phase sampling puts ω within α of k with probability ∝ α², so that estimate's
        second moment ∝ ∫ α⁻² α dα diverges (logarithmically: the multiple-scattering references' heavy
        tail). The 1/sin α density cancels the 1/α. p_l falls to 0 in the cloud, whose random walk of
        hundreds of vertices would otherwise compound the weights' spread.
        """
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
        phi = 2.0 * math.pi * sampler.next_1d(active)  # (the product sampler's order of draws, unchanged)
        w = mi.Frame3f(d).to_world(mi.Vector3f(sin * dr.cos(phi), sin * dr.sin(phi), cos))
        directed = self.directed if directed is None else directed
        if dr.hint(directed, mode="scalar"):
            p_l = self.p_directed * dr.mean(sig_s - sc) * dr.select(dr.mean(sig_s) > 0, dr.rcp(dr.mean(sig_s)), 0.0)
            use_l = active & (sampler.next_1d(active) < p_l)
            total = self._light_total(x, d, x, False, active)
            k = self._light_pick(x, d, x, False, total, u, use_l)  # u is free again on these lanes
            to_k = dr.normalize(dr.gather(mi.Point3f, self.light_pos, k, use_l) - x)
            alpha = math.pi * v
            wl = mi.Frame3f(to_k).to_world(mi.Vector3f(dr.sin(alpha) * dr.cos(phi), dr.sin(alpha) * dr.sin(phi),
                                                       dr.cos(alpha)))
            w[use_l] = wl
            cos[use_l] = dr.clip(dr.dot(wl, d), -1.0, 1.0)
        pdf = p_r * _rayleigh(cos) + (1.0 - p_c - p_r) * _hg(self.g_m, cos)
        if self.has_cloud:
            pdf += p_c * _hg(self.g_c, cos)
        if dr.hint(directed, mode="scalar"):
            pdf = (1.0 - p_l) * pdf + p_l * self._directed_pdf(x, w, total, active)
        return w, cos, pdf

    def _scattering_parts(self, x, cos, active):
        """(σ_s,air p_air(cos θ), σ_s,c p_c(cos θ)) at x per channel, km⁻¹ sr⁻¹: the two components."""
        val_air = mi.Color3f(self.sig_s_r) * _rayleigh(cos) + mi.Color3f(self.sig_s_m) * _hg(self.g_m, cos)
        val_cloud = mi.Color3f(0.0)
        if self.has_cloud:
            val_cloud = mi.Color3f(self.albedo_c) * (self.kappa * self._rho(x, active)) * _hg(self.g_c, cos)
        return val_air, val_cloud

    def _sample_component(self, x, d, sig_s, sc, sampler, active, directed: bool):
        """A scattering component and a direction from it (the hybrid's labelled vertices): (ω, cos θ,
        weight σ_s,comp p_comp / pdf per channel, cloud?).

        The cloud's lobe with probability p_c = σ̄_s,c / σ̄_s (weight σ_s,c / p_c: its phase cancels), else
        the air's: its mixture phase, mixed with the light-directed density (:meth:`_sample_direction`)
        when ``directed``, weight σ_s,air p_air / ((1 − p_c) pdf). Both weights are bounded."""
        inv = dr.select(sig_s > 0, dr.rcp(sig_s), 0.0)
        p_c = dr.mean(sc * inv)
        cloud = active & (sampler.next_1d(active) < p_c)
        air = active & ~cloud
        sig_air = sig_s - sc
        w, cos, pdf = self._sample_direction(x, d, sig_air, mi.Color3f(0.0), sampler, air, directed=directed)
        if self.has_cloud:
            v = sampler.next_1d(cloud)
            phi = 2.0 * math.pi * sampler.next_1d(cloud)
            cos_c = _sample_hg(self.g_c, v)
            sin_c = dr.safe_sqrt(1.0 - cos_c * cos_c)
            w[cloud] = mi.Frame3f(d).to_world(mi.Vector3f(sin_c * dr.cos(phi), sin_c * dr.sin(phi), cos_c))
            cos[cloud] = cos_c
        val_air, _ = self._scattering_parts(x, cos, air)
        weight = dr.select(cloud, sc / dr.maximum(p_c, 1e-30), val_air / dr.maximum((1.0 - p_c) * pdf, 1e-30))
        return w, cos, dr.select(active, weight, 0.0), cloud

    @dr.syntax
    def _directed_pdf(self, x, w, total, active):
        """The light-directed density of ω at x: Σ_k P(k) / (2π² sin α_k), α_k the angle to light k."""
        pdf = mi.Float(0.0)
        i = mi.UInt32(0)
        while active & (i < self.n_lights):
            to_k = dr.normalize(dr.gather(mi.Point3f, self.light_pos, i, active) - x)
            sin_a = dr.norm(dr.cross(to_k, w))
            pdf += (self._light_prob(i, x, w, x, False, total, active)
                    * dr.rcp(2.0 * math.pi * math.pi * dr.maximum(sin_a, 1e-12)))
            i += 1
        return pdf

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
        if dr.hint(self.has_sky, mode="scalar"):
            # the sky seen through the air (order 0); at later vertices the sky is a next event of _sun_sky
            L += mi.Color3f(self.sky) * self._transmittance(o, d, mi.Float(dr.inf), sampler, act)
        # the hybrid: the point lights' paths this tracer counts (see _single); t_full is D on the eye's
        # segment, then ∞ if the first vertex lies within D of the eye, else 0
        pure = mi.Bool(True)
        t_full = mi.Float(self.near)
        while act:
            tg = self._ground_t(o, d)  # once per segment: the estimate and the tracking both end there
            te = self._air_exit(o, d)
            if dr.hint(self.hybrid, mode="scalar"):
                L[act] += beta * self._single(o, d, sampler, act, tg, te, t_full, pure)
            else:
                L[act] += beta * self._single(o, d, sampler, act, tg, te)
            act &= depth + 3 <= limit
            t, w_null, found = self._collide(o, d, sampler, act, dr.minimum(tg, te))
            surf = mi.Bool(False)
            if dr.hint(self.has_ground, mode="scalar"):
                surf = act & ~found & dr.isfinite(tg) & (t >= tg) & (tg <= te)
            act &= found | surf  # neither: the path left the air (or, unbounded, went on forever)
            x = o + t * d
            sig_t = mi.Color3f(self.sig_t_air)
            if dr.hint(self.has_cloud, mode="scalar"):
                tn, tf = self._box(o, d)
                inside = (t >= tn) & (t < tf)
                sig_t += self.kappa * self._rho(x, act & inside) * dr.select(inside, 1.0, 0.0)
            _, sig_s, sc = self._scattering(x, 0.0, act)
            if dr.hint(self.hybrid, mode="scalar"):
                wn, cos, weight, cloud = self._sample_component(x, d, sig_s, sc, sampler, act & ~surf, directed=True)
                beta[act & ~surf] *= w_null * weight / dr.mean(sig_t)
                pure &= ~cloud
                t_full[act & (depth == 0)] = dr.select(t < self.near, dr.inf, 0.0)
                if dr.hint(not (self.has_sun or self.has_sky), mode="scalar"):
                    act &= pure | (t_full > 0.0)  # nothing of this path is left for this tracer
            else:
                wn, cos, pdf = self._sample_direction(x, d, sig_s, sc, sampler, act)
                val, _, _ = self._scattering(x, cos, act)
                beta[act & ~surf] *= w_null * val / (dr.mean(sig_t) * pdf)
            if dr.hint(self.has_ground, mode="scalar"):
                # the Lambertian ground: a cosine-distributed direction, weight f cos / pdf = albedo
                wg = mi.warp.square_to_cosine_hemisphere(sampler.next_2d(surf))
                beta[surf] *= w_null * mi.Color3f(self.g_albedo)
                x[surf] = mi.Point3f(x.x, x.y, self.g_height + 1e-6)
                wn[surf] = wg
            o[act] = x
            d[act] = wn
            depth[act] += 1
            beta, act = self._roulette(beta, depth, act, sampler)
        return mi.Spectrum(L), mi.Bool(True), []

    def _roulette(self, beta, depth, active, sampler):
        """Russian roulette after ``rr_depth`` vertices, survival min(max β, 0.95): (β, still active)."""
        rr = active & (depth >= self.rr_depth)
        q = dr.minimum(dr.max(beta), 0.95)
        survive = sampler.next_1d(rr) < q
        beta = dr.select(rr & survive, beta * dr.rcp(q), beta)
        return beta, active & (~rr | survive) & dr.any(beta > 0)

    def aov_names(self):
        return []

    def to_string(self):
        return f"EquiangularIntegrator[max_depth={self.max_depth}, lights={getattr(self, 'n_lights', 0)}]"


def equiangular_scene(storm: Storm, volume: CloudVolume | None, *, scattering: str = "single", width: int,
                      height: int, spp: int, seed: int = 0, max_depth: int | None = None,
                      lights_pos=None, lights_power=None, camera=None,
                      sampling: str = "product", options: dict | None = None) -> tuple["mi.Scene", tuple]:
    """A Mitsuba scene holding only the sensor, rendered by the equiangular integrator (with channel moments).

    Returns (scene, keep-alive): the second item holds the Python integrator objects, which must outlive
    every render of the scene.
    """
    from .mitsuba_scene import SCATTERING, scene_dict
    from .moments import ChannelMoments

    depth = SCATTERING[scattering] if max_depth is None else max_depth
    props = mi.Properties()
    props["max_depth"] = depth
    props["sampling"] = sampling
    for k, v in (options or {}).items():
        props[k] = v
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
