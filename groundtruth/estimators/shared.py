"""What every estimator of the equiangular reference shares: the medium, the point lights, the sun and the sky.

The physical model is :mod:`scene` (:mod:`scene.optics`, :mod:`scene.atmosphere`); this module evaluates it
in Dr.Jit for one Mitsuba variant. Units: km, km⁻¹, sr; intensities W sr⁻¹, radiance W km⁻² sr⁻¹.

* :class:`Medium`: the uniform air (σ_t,air per channel; Rayleigh and Henyey–Greenstein haze), the cloud
  (grey σ_t,c = κ_c ρ_c with ρ_c read trilinearly from the same grid stock ``volpath`` uses,
  :func:`groundtruth.volume.converged_cloud`; albedo ω_c, HG g_c), the ground square, the bounded air's
  box, the sun and the sky. Transmittance is analytic in the air and ratio-tracked in the cloud (Cramer
  1978; Novák et al., "Residual Ratio Tracking", 2014); real collisions come from delta tracking
  (Woodcock et al. 1965) with a majorant per region and spectral null-collision weights; a tabulated free
  flight is the density the point lights' and the sun's distance samplers use.
* :class:`PointLights`: the lights' positions and intensities, their selection weights for a ray or a point
  (with a defensive mixture), and the equiangular angle tables (Kulla & Fajardo, "Importance Sampling
  Techniques for Path Tracing in Participating Media", EGSR 2012).
* :func:`sun_and_sky`, :func:`ground_direct`: the sun's, the sky's and the ground's next events on a path
  segment (paper Fig. 6e,f and Fig. 7).
* :func:`roulette`: Russian roulette, as the path tracer and the light tracer apply it.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np

from scene import Storm

from ..volume import CloudVolume

INV_4PI = 1.0 / (4.0 * math.pi)
INV_PI = 1.0 / math.pi


# ---------------------------------------------------------------------- phase functions
def hg(g: float, c):
    """The Henyey–Greenstein phase function at cos θ = c, sr⁻¹ (g > 0 scatters forward)."""
    denom = 1.0 + g * g - 2.0 * g * c
    return INV_4PI * (1.0 - g * g) / (denom * dr.sqrt(denom))


def rayleigh(c):
    """The Rayleigh phase function (3 / 16π)(1 + cos²θ) at cos θ = c, sr⁻¹."""
    return 3.0 / (16.0 * math.pi) * (1.0 + c * c)


def sample_hg(g: float, u):
    """cos θ of a Henyey–Greenstein sample (the inverse CDF at u; g > 0 forward)."""
    if abs(g) < 1e-4:
        return 1.0 - 2.0 * u
    s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u)
    return dr.clip((1.0 + g * g - s * s) / (2.0 * g), -1.0, 1.0)


def sample_rayleigh(u):
    """cos θ with pdf ∝ 1 + cos²θ: the real root of μ³ + 3μ + 4 − 8u = 0 (Cardano)."""
    z = 2.0 * u - 1.0
    a = dr.cbrt(2.0 * z + dr.sqrt(4.0 * z * z + 1.0))
    return dr.clip(a - 1.0 / a, -1.0, 1.0)


def theta_end(t0, h, tmax):
    """θ_b, the equiangular angle of a segment's end tmax (t = t₀ + h tan θ); π/2 less a margin that keeps
    tan finite where the segment has no end (tmax None)."""
    end = 0.5 * math.pi - 1e-7
    return end if tmax is None else dr.minimum(dr.atan2(tmax - t0, h), end)


def _scalar_color(v) -> mi.ScalarColor3f:
    return mi.ScalarColor3f(*[float(x) for x in v])


TR_ROULETTE = 0.05
"""q₀ of the ratio tracker's Russian roulette (:meth:`Medium.cloud_tr`). Once it has acted, the estimate
stays at most q₀, so its second moment there is at most q₀ T (T the transmittance): a small q₀ costs
little variance where T matters. Without it, ratio tracking through an optically thick cloud takes steps
in proportion to the whole optical depth of the ray."""


class Medium:
    """The air, the cloud, the ground and the atmosphere of one storm, as Dr.Jit functions of a ray or a point.

    ``bin_cells``: the tabulated free flight's bin length in the cloud box, in grid cells; ``tr_roulette``:
    the ratio tracker's Russian roulette threshold (:data:`TR_ROULETTE`; 0: none)."""

    def __init__(self, storm: Storm, volume: CloudVolume | None, bin_cells: float = 1.0,
                 tr_roulette: float = TR_ROULETTE):
        self.tr_roulette = float(tr_roulette)
        if not 0.0 <= self.tr_roulette < 1.0:
            raise ValueError(f"tr_roulette = {self.tr_roulette}: must be in [0, 1)")
        self._air(storm.air)
        self._ground_and_sky(storm)
        self.has_cloud = volume is not None and float(volume.rho.max()) > 0 and storm.cloud.kappa > 0
        if self.has_cloud:
            self._cloud(storm, volume, bin_cells)

    def _air(self, air) -> None:
        self.sig_t_air = _scalar_color(air.sigma_t)
        self.sig_s_r = _scalar_color(air.sigma_s_rayleigh)
        self.sig_s_m = _scalar_color(air.sigma_s_haze)
        self.g_m = float(air.haze_g)
        self.maj_air = float(max(air.sigma_t.max(), 1e-6))
        self.vacuum_air = bool(air.sigma_t.max() < 1e-6)  # no air: a path that leaves the box escapes
        self.rate_air = float(air.sigma_t.mean())  # the tabulated free flight's σ̃ outside the cloud (grey)

    def _ground_and_sky(self, storm: Storm) -> None:
        g = storm.scene.ground
        self.has_ground = bool(g.enabled)
        self.g_height = float(g.height)
        self.g_extent = float(g.extent)
        self.g_albedo = _scalar_color(g.albedo)
        a = storm.scene.atmosphere
        self.bounded = bool(a.bounded)
        self.has_sky = self.bounded and max(a.sky_radiance) > 0.0
        self.has_sun = bool(storm.scene.sun.enabled)
        if self.bounded:
            lo, hi = a.box()
            self.air_lo = mi.ScalarPoint3f(*[float(x) for x in lo])
            self.air_hi = mi.ScalarPoint3f(*[float(x) for x in hi])
        self.sky = _scalar_color(a.sky_radiance)
        self.sun_dir = mi.ScalarVector3f(*[float(x) for x in storm.scene.sun.direction()])
        self.sun_E = _scalar_color(storm.scene.sun.irradiance)

    def _cloud(self, storm: Storm, volume: CloudVolume, bin_cells: float) -> None:
        rho = np.ascontiguousarray(np.transpose(volume.rho, (2, 1, 0))[..., None], dtype=np.float32)
        to_world = mi.ScalarTransform4f().translate(volume.lo.tolist()).scale((volume.hi - volume.lo).tolist())
        self.rho_vol = mi.load_dict({"type": "gridvolume", "grid": mi.VolumeGrid(rho), "to_world": to_world})
        self.kappa = float(storm.cloud.kappa)
        self.albedo_c = _scalar_color(storm.cloud.albedo)
        self.g_c = float(storm.cloud.g)
        self.lo = mi.ScalarPoint3f(*[float(x) for x in volume.lo])
        self.hi = mi.ScalarPoint3f(*[float(x) for x in volume.hi])
        self.maj_cloud = self.kappa * float(volume.rho.max()) * 1.0001
        self.maj_box = self.maj_air + self.maj_cloud
        self.bin = bin_cells * float(np.max(volume.cell))
        occ = occupancy(volume.rho, OCCUPANCY_BLOCK)
        self.occ_dims = tuple(int(n) for n in occ.shape)
        self.occ = mi.Bool(np.ascontiguousarray(np.transpose(occ, (2, 1, 0))).ravel())  # x fastest
        self.occ_cell = mi.ScalarVector3f(*[float(c) * OCCUPANCY_BLOCK for c in volume.cell])

    # ------------------------------------------------------------------ density and intersections
    def rho(self, p, active):
        """ρ_c at p: the grid inside the box, 0 outside (a gridvolume clamps to its border instead)."""
        inside = dr.all((p >= self.lo) & (p <= self.hi))
        it = dr.zeros(mi.Interaction3f)
        it.p = p
        return dr.select(inside, self.rho_vol.eval_1(it, active & inside), 0.0)

    def box(self, o, d):
        """(t_near, t_far) of the cloud box along o + t d (t_near > t_far: missed)."""
        dd = dr.select(dr.abs(d) < 1e-12, 1e-12, d)
        inv = dr.rcp(dd)
        ta = (self.lo - o) * inv
        tb = (self.hi - o) * inv
        return dr.max(dr.minimum(ta, tb)), dr.min(dr.maximum(ta, tb))

    def ground_t(self, o, d):
        """t where o + t d meets the ground square (∞ if it does not, or there is no ground)."""
        if not self.has_ground:
            return mi.Float(dr.inf)
        dz = dr.select(dr.abs(d.z) < 1e-12, -1e-12, d.z)
        t = (self.g_height - o.z) / dz
        p = o + t * d
        hit = (t > 0.0) & (dr.abs(p.x) <= self.g_extent) & (dr.abs(p.y) <= self.g_extent)
        return dr.select(hit, t, dr.inf)

    def air_exit(self, o, d):
        """t where o + t d (o inside) leaves the bounded air (∞ for unbounded air)."""
        if not self.bounded:
            return mi.Float(dr.inf)
        dd = dr.select(dr.abs(d) < 1e-12, 1e-12, d)
        inv = dr.rcp(dd)
        ta = (self.air_lo - o) * inv
        tb = (self.air_hi - o) * inv
        return dr.maximum(dr.min(dr.maximum(ta, tb)), 0.0)

    def first_occupied(self, o, d, active=True):
        """t ≥ 0 where o + t d (|d| = 1) enters the first cell of the cloud's occupancy grid that may hold
        cloud (:func:`occupancy`): 0 if o lies in one, ∞ if the ray meets none or there is no cloud. Before
        it the ray crosses air alone. A 3D digital differential analyser over the cells (Amanatides & Woo,
        "A Fast Voxel Traversal Algorithm for Ray Tracing", 1987)."""
        if not self.has_cloud:
            return mi.Float(dr.inf)
        return self._walk_cells(o, d, active, True, dr.inf)[0]

    def occupied(self, p, active=True):
        """Whether p lies in a cell of the cloud's occupancy grid that may hold cloud (:func:`occupancy`; False
        without a cloud): outside those cells ρ_c is 0 and the medium is the air alone."""
        if not self.has_cloud:
            return mi.Bool(False)
        nx, ny, nz = self.occ_dims
        rel = (p - mi.Vector3f(self.lo)) / mi.Vector3f(self.occ_cell)
        ix, iy, iz = (mi.Int32(dr.floor(c)) for c in (rel.x, rel.y, rel.z))
        inside = (mi.Bool(active) & dr.all((p >= self.lo) & (p <= self.hi)) & (ix >= 0) & (ix < nx) & (iy >= 0)
                  & (iy < ny) & (iz >= 0) & (iz < nz))
        idx = mi.UInt32((iz * ny + iy) * nx + ix)
        return inside & dr.gather(mi.Bool, self.occ, idx, inside)

    def first_free(self, o, d, tmax, active=True):
        """t ≥ 0 where o + t d (|d| = 1) first lies outside every occupied cell (:func:`occupancy`): 0 if o
        does (or there is no cloud), else the entry of the first cell along the ray that holds no cloud or the
        box's exit; a value ≥ tmax where the ray stays in occupied cells up to tmax. The counterpart of
        :meth:`first_occupied`, by the same walk."""
        if not self.has_cloud:
            return mi.Float(0.0)
        tn, tf = self.box(o, d)
        inside = (tn <= 0.0) & (tf > 0.0)  # o outside the box is free at once
        out, tf = self._walk_cells(o, d, mi.Bool(active) & inside, False, tmax)
        return dr.select(inside, dr.minimum(out, tf), 0.0)

    def clear_segment(self, y, w, r, active=True):
        """Whether the segment y → y + r w (|w| = 1, r km) meets neither a cell that may hold cloud
        (:meth:`first_occupied`) nor the ground square before its end: it crosses air alone."""
        ok = mi.Bool(active)
        if self.has_cloud:
            ok &= self.first_occupied(y, w, ok) >= r
        if self.has_ground:
            ok &= self.ground_t(y, w) >= r * (1.0 - 1e-5)
        return ok

    @dr.syntax
    def _walk_cells(self, o, d, active, want: bool, tmax):
        """The walk through the occupancy grid from the box's entry: the entry t of the first cell that is
        occupied (``want``) or not, ∞ where it meets none before the box's exit or tmax; and t at that exit."""
        nx, ny, nz = self.occ_dims
        t, act, (ix, iy, iz), (sx, sy, sz), (tx, ty, tz), (dx, dy, dz), tf = self._dda_start(o, d, active)
        out = mi.Float(dr.inf)
        while act:
            idx = mi.UInt32((iz * ny + iy) * nx + ix)
            hit = act & (dr.gather(mi.Bool, self.occ, idx, act) == want)
            out[hit] = t
            act &= ~hit
            t_next = dr.minimum(dr.minimum(tx, ty), tz)
            mx, my = act & (tx == t_next), act & (ty == t_next) & (tx != t_next)
            mz = act & ~mx & ~my
            ix[mx] += sx
            tx[mx] += dx
            iy[my] += sy
            ty[my] += dy
            iz[mz] += sz
            tz[mz] += dz
            t[act] = t_next
            act &= (t < tf) & (t < tmax) & (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny) & (iz >= 0) & (iz < nz)
        return out, tf

    def _dda_start(self, o, d, active):
        """The traversal's start: (t at the box's entry, active, the cell, its steps, the t of each axis's next
        boundary, the t across one cell per axis, t at the box's exit)."""
        nx, ny, nz = self.occ_dims
        cell = mi.Vector3f(self.occ_cell)
        tn, tf = self.box(o, d)
        t = dr.maximum(tn, 0.0)
        act = mi.Bool(active) & (tf > t)
        rel = o + t * d - mi.Vector3f(self.lo)
        orig = o - mi.Vector3f(self.lo)
        cells, steps, nexts, deltas = [], [], [], []
        for r, oc, c, w, n in ((rel.x, orig.x, d.x, cell.x, nx), (rel.y, orig.y, d.y, cell.y, ny),
                               (rel.z, orig.z, d.z, cell.z, nz)):
            i = dr.clip(mi.Int32(dr.floor(r / w)), 0, n - 1)
            step = dr.select(c >= 0.0, mi.Int32(1), mi.Int32(-1))
            cells.append(i)
            steps.append(step)
            nexts.append(_next_boundary(oc, c, i, step, w))
            deltas.append(dr.select(dr.abs(c) > 1e-12, w / dr.abs(c), dr.inf))
        return t, act, cells, steps, nexts, deltas, tf

    # ------------------------------------------------------------------ transmittance
    @dr.syntax
    def cloud_tr(self, o, d, tmax, sampler, active):
        """Ratio-tracking estimate of the cloud's transmittance on [0, tmax] of o + t d, against the majorant
        κ_c max ρ_c: unbiased (Novák et al. 2014). Once the estimate falls below ``tr_roulette`` (q₀) it
        survives with probability T / q₀ and becomes q₀, else it is 0 and tracking stops: E is unchanged
        (Russian roulette, Arvo & Kirk 1990, on the tracker's weight), and a ray deep in the cloud stops
        within a few mean free paths instead of tracking to the box's far side.

        Tracking runs in a parameter s from the box entry, not in t from o: for an origin far from the box (the
        equiangular tangent reaches distances far beyond the scene) the float32 t + step would round back to t
        and the loop would never end.
        """
        tn, tf = self.box(o, d)
        # before the first occupied cell ρ_c is 0: tracking starts there (none: T = 1)
        t0 = dr.maximum(dr.maximum(tn, 0.0), self.first_occupied(o, d, active & (dr.minimum(tf, tmax) > tn)))
        ob = o + dr.select(dr.isfinite(t0), t0, 0.0) * d
        s1 = dr.minimum(tf, tmax) - t0
        s = mi.Float(0.0)
        tr = mi.Float(1.0)
        act = mi.Bool(active & (s1 > 0.0))
        inv_maj = 1.0 / self.maj_cloud
        q0 = self.tr_roulette
        while act:
            s += -dr.log(1.0 - sampler.next_1d(act)) * inv_maj
            act &= s < s1
            rho = self.rho(ob + s * d, act)
            tr[act] *= 1.0 - self.kappa * rho * inv_maj
            if dr.hint(q0 > 0.0, mode="scalar"):
                low = act & (tr < q0)
                tr[low] = dr.select(sampler.next_1d(low) * q0 < tr, q0, 0.0)
                act &= tr > 0.0
        return tr

    def transmittance(self, o, d, dist, sampler, active):
        """T(o, o + dist d) per channel: the air (only inside its box, if bounded), the ground, the cloud;
        dist = ∞ gives the transmittance to the sky."""
        air_len = dr.minimum(dist, self.air_exit(o, d)) if self.bounded else dist
        tr = dr.exp(-mi.Color3f(self.sig_t_air) * air_len)
        if self.has_ground:  # the opaque ground between the ends (a shadow ray to a light)
            tr = dr.select(self.ground_t(o, d) < dist * (1.0 - 1e-5), 0.0, tr)
        if self.has_cloud:
            # where the air alone leaves nothing, the product is 0 whatever the cloud does: skip tracking
            tr *= self.cloud_tr(o, d, dist, sampler, active & (dr.max(tr) > 0.0))
        return tr

    # ------------------------------------------------------------------ scattering
    def scattering(self, x, cos, active):
        """(σ_s p(cos θ), σ_s, the cloud's σ_s) at x per channel, km⁻¹ sr⁻¹ and km⁻¹: the exact mixture
        σ_s p = σ_s,R p_R + σ_s,M p_HG(g_M) + ω_c κ_c ρ_c p_HG(g_c) of :mod:`scene.optics`."""
        sr = mi.Color3f(self.sig_s_r)
        sm = mi.Color3f(self.sig_s_m)
        val = sr * rayleigh(cos) + sm * hg(self.g_m, cos)
        sig_s = sr + sm
        sc = mi.Color3f(0.0)
        if self.has_cloud:
            sc = mi.Color3f(self.albedo_c) * (self.kappa * self.rho(x, active))
            val += sc * hg(self.g_c, cos)
            sig_s += sc
        return val, sig_s, sc

    def scattering_parts(self, x, cos, active):
        """(σ_s,air p_air(cos θ), σ_s,c p_c(cos θ)) at x per channel, km⁻¹ sr⁻¹: the two components."""
        val_air = mi.Color3f(self.sig_s_r) * rayleigh(cos) + mi.Color3f(self.sig_s_m) * hg(self.g_m, cos)
        val_cloud = mi.Color3f(0.0)
        if self.has_cloud:
            val_cloud = mi.Color3f(self.albedo_c) * (self.kappa * self.rho(x, active)) * hg(self.g_c, cos)
        return val_air, val_cloud

    def extinction(self, o, d, t, x, active):
        """σ_t per channel, km⁻¹, at x = o + t d: the air's, plus the cloud's where t lies in the box."""
        sig_t = mi.Color3f(self.sig_t_air)
        if self.has_cloud:
            tn, tf = self.box(o, d)
            inside = (t >= tn) & (t < tf)
            sig_t += self.kappa * self.rho(x, active & inside) * dr.select(inside, 1.0, 0.0)
        return sig_t

    def _lobe_probabilities(self, sig_s, sc):
        """(p_c, p_r): the channel means of the cloud's and Rayleigh's shares of σ_s, the lobe probabilities.
        σ_s may be one component's (σ_s,c alone: sc = σ_s), so Rayleigh's share is at most the air's, σ_s − sc."""
        inv = dr.select(sig_s > 0, dr.rcp(sig_s), 0.0)
        return dr.mean(sc * inv), dr.mean(dr.minimum(mi.Color3f(self.sig_s_r), sig_s - sc) * inv)

    def draw_phase(self, d, sig_s, sc, sampler, active):
        """A direction from the channel-mean mixture phase about d: (ω, cos θ, (u, v, φ)).

        u picks the lobe (cloud, Rayleigh, haze, with the probabilities of :meth:`_lobe_probabilities`), v its
        cos θ, φ the azimuth; the three draws come back for a sampler that mixes in another density."""
        p_c, p_r = self._lobe_probabilities(sig_s, sc)
        u = sampler.next_1d(active)
        v = sampler.next_1d(active)
        cos_m = sample_hg(self.g_m, v)
        cos = dr.select(u < p_c + p_r, sample_rayleigh(v), cos_m)
        if self.has_cloud:
            cos = dr.select(u < p_c, sample_hg(self.g_c, v), cos)
        sin = dr.safe_sqrt(1.0 - cos * cos)
        phi = 2.0 * math.pi * sampler.next_1d(active)
        w = mi.Frame3f(d).to_world(mi.Vector3f(sin * dr.cos(phi), sin * dr.sin(phi), cos))
        return w, cos, (u, v, phi)

    def phase_pdf(self, cos, sig_s, sc):
        """The density of cos θ's direction under :meth:`draw_phase`, sr⁻¹."""
        p_c, p_r = self._lobe_probabilities(sig_s, sc)
        pdf = p_r * rayleigh(cos) + (1.0 - p_c - p_r) * hg(self.g_m, cos)
        if self.has_cloud:
            pdf += p_c * hg(self.g_c, cos)
        return pdf

    def sample_phase(self, d, sig_s, sc, sampler, active):
        """(ω, cos θ, pdf) from the mixture phase about d (:meth:`draw_phase`)."""
        w, cos, _ = self.draw_phase(d, sig_s, sc, sampler, active)
        return w, cos, self.phase_pdf(cos, sig_s, sc)

    # ------------------------------------------------------------------ collisions
    @dr.syntax
    def collide(self, o, d, sampler, active, tmax):
        """Delta tracking to the next real collision before tmax: (t, null-collision weight, found).

        The majorant is the air's outside the cloud box and the air's plus the cloud's inside; a collision is
        real with probability σ̄_t / majorant (the channel mean), and the null ones weigh
        (majorant − σ_t) / (majorant (1 − p_real)) per channel. Not found with t = tmax finite: the path
        reached tmax (the ground or the air box)."""
        t = mi.Float(0.0)
        w = mi.Color3f(1.0)
        found = mi.Bool(False)
        act = mi.Bool(active)
        tn, tf = mi.Float(dr.inf), mi.Float(-dr.inf)
        if dr.hint(self.has_cloud, mode="scalar"):
            tn, tf = self.box(o, d)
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
            act &= ~(cross & (boundary >= tmax))  # reached tmax
            coll = act & ~cross
            sig_t = mi.Color3f(self.sig_t_air)
            if dr.hint(self.has_cloud, mode="scalar"):
                sig_t += self.kappa * self.rho(o + t * d, coll & in_box) * dr.select(in_box, 1.0, 0.0)
            p_real = dr.mean(sig_t) / maj
            real = coll & (sampler.next_1d(coll) < p_real)
            null = coll & ~real
            w[null] *= (maj - sig_t) / (maj * (1.0 - p_real))
            found |= real
            act &= ~real
        return t, w, found

    def next_vertex(self, o, d, sampler, active, tg, te):
        """The next vertex of a path along o + t d whose segment ends at the ground (tg) or leaves the air
        (te): (t, null-collision weight, at the ground?, a vertex at all?)."""
        t, w_null, found = self.collide(o, d, sampler, active, dr.minimum(tg, te))
        surf = mi.Bool(False)
        if self.has_ground:
            surf = active & ~found & dr.isfinite(tg) & (t >= tg) & (tg <= te)
        return t, w_null, surf, active & (found | surf)  # neither: the path left the air

    def onto_ground(self, x, surf):
        """x lifted just above the ground plane on the ``surf`` lanes (a shadow ray from it must not meet it)."""
        x[surf] = mi.Point3f(x.x, x.y, self.g_height + 1e-6)
        return x

    def bounce(self, wn, beta, w_null, surf, sampler):
        """The Lambertian ground on the ``surf`` lanes: (a cosine-distributed ω, β times w_null ρ_g: the BRDF's
        f cos / pdf is ρ_g)."""
        wg = mi.warp.square_to_cosine_hemisphere(sampler.next_2d(surf))
        beta[surf] *= w_null * mi.Color3f(self.g_albedo)
        wn[surf] = wg
        return wn, beta

    # ------------------------------------------------------------------ tabulated free flight
    def tabulated(self, o, d, t_stop, tau_stop, active):
        """Walk the piecewise-constant extinction σ̃ along o + t d until t = t_stop or τ̃ = tau_stop.

        σ̃ is the air's mean σ_t outside the cloud box and σ̄_air + κ ρ(bin midpoint) in bins of ``self.bin``
        km from the box entry: a deterministic approximation of the medium, used only as a sampling density
        (an estimate itself uses the exact, tracked transmittance). Returns (t, τ̃(t), σ̃(t), reached):
        sampling passes t_stop = ∞ and tau_stop = τ* ~ Exp(1), so pdf(t) = σ̃(t) e^{−τ̃(t)}; evaluation passes
        the t and tau_stop = ∞. ``reached`` is False where the medium ends before τ* (no sample; only possible
        without air).
        """
        te, tf = mi.Float(dr.inf), mi.Float(dr.inf)  # the cloud box's entry and exit along the ray
        if self.has_cloud:
            tn, tfar = self.box(o, d)
            hit = tfar > dr.maximum(tn, 0.0)
            te = dr.select(hit, dr.maximum(tn, 0.0), dr.inf)
            tf = dr.select(hit, tfar, dr.inf)
        flight = self._flight_front(te, t_stop, tau_stop, active)
        if self.has_cloud:
            flight = self._flight_bins(o, d, te, tf, t_stop, tau_stop, flight)
        t, tau, sig = self._flight_behind(tf, t_stop, tau_stop, flight)
        return t, tau, sig, active & dr.isfinite(t)

    def _flight_front(self, te, t_stop, tau_stop, active):
        """The tabulated flight through the air in front of the cloud box (or the whole ray, te = ∞):
        (t, τ̃, σ̃, stopped) where it stopped, or at the box's entry te."""
        sa = self.rate_air
        t = mi.Float(0.0)
        tau = mi.Float(0.0)
        sig = mi.Float(sa)
        done = mi.Bool(~active)
        stop_t = t_stop <= te
        stop_tau = (tau_stop <= sa * te) & (sa > 0.0)
        by_tau = stop_tau & (~stop_t | (tau_stop <= sa * t_stop))
        t[~done] = dr.select(by_tau, tau_stop / sa, dr.select(stop_t, t_stop, te))
        tau[~done] = dr.select(by_tau, tau_stop, sa * t)
        done |= by_tau | stop_t
        return t, tau, sig, done

    @dr.syntax
    def _flight_bins(self, o, d, te, tf, t_stop, tau_stop, flight):
        """The tabulated flight on through the cloud box [te, tf), bin by bin: σ̃ = σ̄_air + κ ρ(bin midpoint)."""
        t, tau, sig, done = flight
        sa = self.rate_air
        a = mi.Float(te)
        while ~done & (a < tf):
            b = dr.minimum(a + self.bin, tf)
            rho = self.rho(o + (0.5 * (a + b)) * d, ~done)
            sig[~done] = sa + self.kappa * rho
            stop_t = t_stop <= b
            stop_tau = tau_stop <= tau + sig * (b - a)
            by_tau = stop_tau & (~stop_t | (tau_stop <= tau + sig * (t_stop - a)))
            tn_ = dr.select(by_tau, a + (tau_stop - tau) / dr.maximum(sig, 1e-30), dr.select(stop_t, t_stop, b))
            tau[~done] = dr.select(by_tau, tau_stop, tau + sig * (tn_ - a))
            t[~done] = tn_
            done |= by_tau | stop_t
            a = b
        return t, tau, sig, done

    def _flight_behind(self, tf, t_stop, tau_stop, flight):
        """The tabulated flight's end in the air behind the cloud box (exit tf): (t, τ̃, σ̃); t = ∞ where the
        medium ends first."""
        t, tau, sig, done = flight
        sa = self.rate_air
        rest = ~done
        sig[rest] = sa
        by_tau = rest & (sa > 0.0) & ((tau_stop - tau) <= sa * (t_stop - tf))
        t_end = dr.select(by_tau, tf + (tau_stop - tau) / dr.maximum(sa, 1e-30), t_stop)
        tau[rest] = dr.select(by_tau, tau_stop, tau + sa * (t_end - tf))
        t[rest] = t_end
        return t, tau, sig


OCCUPANCY_BLOCK = 8
"""Voxels of the cloud's grid per side of a cell of its occupancy grid (:func:`occupancy`)."""


def occupancy(rho: np.ndarray, block: int) -> np.ndarray:
    """The cells of ``block``³ voxels of the (nx, ny, nz) grid ``rho`` that may hold cloud, (⌈nx/b⌉, …) bool:
    any voxel of the cell or of its one-voxel border above 0 (trilinear interpolation reaches one voxel
    beyond a cell). Elsewhere ρ_c is exactly 0."""
    from scipy import ndimage
    grown = ndimage.binary_dilation(rho > 0, structure=np.ones((3, 3, 3), dtype=bool))
    dims = [int(math.ceil(n / block)) for n in rho.shape]
    full = np.zeros([d * block for d in dims], dtype=bool)
    full[:rho.shape[0], :rho.shape[1], :rho.shape[2]] = grown
    return full.reshape(dims[0], block, dims[1], block, dims[2], block).any(axis=(1, 3, 5))


def _next_boundary(o_rel, d, i, step, cell):
    """t of the ray's next crossing of a cell boundary along one axis (∞ where it is parallel to them)."""
    edge = mi.Float(i + dr.select(step > 0, 1, 0)) * cell
    return dr.select(dr.abs(d) > 1e-12, (edge - o_rel) / d, dr.inf)


class PointLights:
    """The storm's point sources (positions km, intensities I_k W sr⁻¹ per channel) and how a sampler picks one.

    Selection weights (:meth:`weight`): for a ray, w_A = Ī_k ∫ dt / r_k(t)², the light's share of the ray's
    inverse-square integral; at a point, w_B = Ī_k / r_k². Either is mixed defensively with Ī_k / Σ Ī
    (``defensive``, :meth:`prob`). ``table`` > 0 takes w_A from a ``table``-bin angle table instead. The
    angle table of a light (:meth:`theta_table`; ``n_theta`` bins, ``theta_floor``) is the density of the
    equiangular variable (Kulla & Fajardo 2012) shaped by the air's phase function and transmittance."""

    def __init__(self, pos, power, medium: Medium, *, defensive: float = 0.5, n_theta: int = 16, table: int = 0,
                 theta_floor: float = 0.01):
        pos = np.asarray(pos, dtype=np.float32)
        power = np.asarray(power, dtype=np.float32)
        self.n = len(pos)
        self.pos = mi.Point3f(pos[:, 0], pos[:, 1], pos[:, 2])
        self.power = mi.Color3f(power[:, 0], power[:, 1], power[:, 2])
        self.dist = mi.DiscreteDistribution(mi.Float(power.mean(axis=1).astype(np.float32)))  # P(k) ∝ Ī_k
        self.mean = mi.Float(power.mean(axis=1).astype(np.float32))
        self.mean_sum = float(max(power.mean(axis=1).sum(), 1e-30))
        self.medium = medium
        self.defensive = defensive
        self.n_theta = n_theta
        self.table = table
        self.theta_floor = theta_floor

    # ------------------------------------------------------------------ selection
    def weight(self, i, o, d, x, ray: bool, active, tmax=None):
        """The unnormalised selection weight of light i: w_A = Ī_i ∫₀^tmax dt / r_i(t)² = Ī_i (θ_b − θ_a) / h
        for the ray o + t d (ray=True; tmax the segment's end or None), or w_B = Ī_i / |x − x_i|² at x."""
        xk = dr.gather(mi.Point3f, self.pos, i, active)
        mean = dr.gather(mi.Float, self.mean, i, active)
        if dr.hint(ray and self.table > 0, mode="scalar"):
            t0, h, th_a, dth, g, total = self.theta_table(i, o, d, active, self.table, floor=False, tmax=tmax)
            return mean * total * dth / h
        if dr.hint(ray, mode="scalar"):
            rel = xk - o
            t0 = dr.dot(rel, d)
            h = dr.maximum(dr.norm(rel - t0 * d), 1e-7)
            return mean * (theta_end(t0, h, tmax) - dr.atan2(-t0, h)) / h
        return mean * dr.rcp(dr.maximum(dr.squared_norm(xk - x), 1e-12))

    def prob(self, i, o, d, x, ray: bool, total, active, tmax=None):
        """P(i): the defensive mixture (1 − a) w_i / Σ w + a Ī_i / Σ Ī, a = ``defensive``.

        The geometric weight ignores the cloud: a light deep inside it has a large w and no contribution; the
        intensity term bounds the loss there to a factor 1 / a."""
        a = self.defensive
        mean = dr.gather(mi.Float, self.mean, i, active)
        return (1.0 - a) * self.weight(i, o, d, x, ray, active, tmax) / total + a * mean / self.mean_sum

    @dr.syntax
    def total(self, o, d, x, ray: bool, active, tmax=None):
        """Σ_i w_i (see :meth:`weight`)."""
        total = mi.Float(0.0)
        i = mi.UInt32(0)
        while active & (i < self.n):
            total += self.weight(i, o, d, x, ray, active, tmax)
            i += 1
        return dr.maximum(total, 1e-30)

    @dr.syntax
    def pick(self, o, d, x, ray: bool, total, u, active, tmax=None):
        """A light drawn from :meth:`prob` by inverting its CDF at u."""
        cum = mi.Float(0.0)
        idx = mi.UInt32(self.n - 1)
        found = mi.Bool(False)
        i = mi.UInt32(0)
        while active & (i < self.n):
            cum += self.prob(i, o, d, x, ray, total, active, tmax)
            hit = ~found & (cum > u)
            idx[hit] = i
            found |= hit
            i += 1
        return idx

    # ------------------------------------------------------------------ the angle table
    def theta_table(self, k, o, d, active, n=None, floor=True, tmax=None):
        """The equiangular variable θ of light k (t = t₀ + h tan θ, θ ∈ [θ_a, θ_b), θ_b that of tmax), in bins.

        With t₀ the ray's closest approach to the light and h its distance, dt / r² = dθ / h: the 1/r² of the
        integrand cancels (Kulla & Fajardo 2012). Bin j weighs the air's single-scattering integrand in θ at
        its centre, the channel mean of (σ_s,R p_R + σ_s,M p_HG)(cos = −sin θ) e^{−σ̄ (t + r)}, plus
        ``theta_floor`` times the mean so that every θ keeps a density (the cloud is not in the table; the
        free-flight strategy follows it). Returns (t₀, h, θ_a, Δθ, weights, their sum).
        """
        med = self.medium
        xk = dr.gather(mi.Point3f, self.pos, k, active)
        rel = xk - o
        t0 = dr.dot(rel, d)
        h = dr.maximum(dr.norm(rel - t0 * d), 1e-7)
        th_a = dr.atan2(-t0, h)
        n = self.n_theta if n is None else n
        dth = (theta_end(t0, h, tmax) - th_a) / n
        sr = dr.mean(mi.Color3f(med.sig_s_r))
        sm = dr.mean(mi.Color3f(med.sig_s_m))
        g = []
        for j in range(n):
            th = th_a + (j + 0.5) * dth
            c = -dr.sin(th)
            tj = t0 + h * dr.tan(th)
            rj = h / dr.maximum(dr.cos(th), 1e-12)
            g.append((sr * rayleigh(c) + sm * hg(med.g_m, c)) * dr.exp(-med.rate_air * (tj + rj)))
        if not floor:
            return t0, h, th_a, dth, g, sum(g)
        mean = sum(g) / n
        g = [gj + self.theta_floor * mean + 1e-30 for gj in g]
        return t0, h, th_a, dth, g, sum(g)

    def theta_sample(self, table, u):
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

    def theta_pdf(self, table, t):
        """The density of t under :meth:`theta_sample` (0 for t < 0), km⁻¹: g_j / (Σ g Δθ) · dθ/dt."""
        t0, h, th_a, dth, g, total = table
        j = dr.clip(dr.floor((dr.atan2(t - t0, h) - th_a) / dth), 0, self.n_theta - 1)
        pick = mi.Float(g[0])
        for jj in range(1, self.n_theta):
            pick = dr.select(j == jj, g[jj], pick)
        return dr.select(t >= 0.0, pick / (total * dth) * h / (h * h + dr.square(t - t0)), 0.0)


# ---------------------------------------------------------------------- the sun, the sky and the ground
def sun_and_sky(med: Medium, o, d, t_end, sampler, active):
    """One-sample estimate of the sun's and the sky's single scattering along o + t d, t ∈ [0, t_end).

    t is drawn from the tabulated free flight truncated to the segment, pdf σ̃ e^{−τ̃(t)} / (1 − e^{−τ̃(t_end)});
    at x = o + t d the sun adds σ_s p(ω_s · d) E_s,0 T(x → sky along ω_s) and the sky, with ω drawn from the
    phase function at x, σ_s p / pdf L_sky T(x → sky along ω); both times T(o, x). Radiance in W km⁻² sr⁻¹."""
    _, tau_end, _, _ = med.tabulated(o, d, t_end, mi.Float(dr.inf), active)
    mass = 1.0 - dr.exp(-tau_end)
    act = active & (mass > 1e-7) & dr.isfinite(t_end)
    u = sampler.next_1d(act)
    tau_star = -dr.log(1.0 - u * mass)
    t, tau, sig, reached = med.tabulated(o, d, mi.Float(dr.inf), tau_star, act)
    act &= reached & (t < t_end)
    pdf = sig * dr.exp(-tau) / dr.maximum(mass, 1e-30)
    act &= pdf > 0.0
    x = o + t * d
    tr_eye = med.transmittance(o, d, t, sampler, act)
    L = mi.Color3f(0.0)
    if med.has_sun:
        wsun = mi.Vector3f(med.sun_dir)
        val, _, _ = med.scattering(x, dr.dot(wsun, d), act)
        L += val * mi.Color3f(med.sun_E) * med.transmittance(x, wsun, mi.Float(dr.inf), sampler, act)
    if med.has_sky:
        _, sig_s, sc = med.scattering(x, 0.0, act)
        # the direction from the channel-mean mixture phase (never toward the point lights: this is the
        # sky's estimate): weight (σ_s p)(λ) / pdf
        w, cos, pdf_w = med.sample_phase(d, sig_s, sc, sampler, act)
        val, _, _ = med.scattering(x, cos, act)
        L += val / dr.maximum(pdf_w, 1e-30) * mi.Color3f(med.sky) * med.transmittance(
            x, w, mi.Float(dr.inf), sampler, act)
    return dr.select(act, tr_eye * L / pdf, 0.0)


def ground_direct(med: Medium, lights: PointLights, o, d, tg, u, sampler, active, point_scale=1.0):
    """The ground's direct light at x_g = o + t_g d, seen through T(o, x_g), W km⁻² sr⁻¹: a point light
    (:func:`_ground_point_light`, times ``point_scale``: 0 where the hybrid's light tracer has it), and the
    sun and the sky (:func:`_ground_sun_sky`)."""
    xg = o + tg * d
    xg.z = med.g_height + 1e-6  # just above the plane: the shadow ray must not meet it
    L = _ground_point_light(med, lights, o, d, tg, xg, u, sampler, active & dr.isfinite(tg) & (point_scale > 0.0))
    if med.has_sun or med.has_sky:
        L += _ground_sun_sky(med, o, d, tg, xg, sampler, active & dr.isfinite(tg))
    return L


def _ground_point_light(med: Medium, lights: PointLights, o, d, tg, xg, u, sampler, hit):
    """T(o, x_g) (ρ_g / π) cos θ_k I_k T(x_g, x_k) / r_k² over P(k), the light k drawn ∝ Ī_k / r_k² at x_g
    (the defensive mixture of :meth:`PointLights.prob`)."""
    tot = lights.total(o, d, xg, False, hit)
    k = lights.pick(o, d, xg, False, tot, u, hit)
    pk = lights.prob(k, o, d, xg, False, tot, hit)
    xk = dr.gather(mi.Point3f, lights.pos, k, hit)
    ik = dr.gather(mi.Color3f, lights.power, k, hit)
    to_l = xk - xg
    r = dr.norm(to_l)
    wl = to_l / r
    cos = wl.z
    hit &= (cos > 0.0) & (pk > 0.0)
    tr = med.transmittance(o, d, tg, sampler, hit) * med.transmittance(xg, wl, r, sampler, hit)
    return dr.select(hit, tr * mi.Color3f(med.g_albedo) * (INV_PI * cos) * ik / (r * r * pk), 0.0)


def _ground_sun_sky(med: Medium, o, d, tg, xg, sampler, seen):
    """T(o, x_g) ρ_g [(cos θ_s / π) E_s,0 T(x_g → sun) + L_sky T(x_g → sky along ω)], ω cosine-distributed
    (weight ρ_g: the cosine and 1/π cancel)."""
    lg = mi.Color3f(0.0)
    if med.has_sun:
        wsun = mi.Vector3f(med.sun_dir)
        lg += (INV_PI * wsun.z) * mi.Color3f(med.sun_E) * med.transmittance(xg, wsun, mi.Float(dr.inf), sampler, seen)
    if med.has_sky:
        w = mi.warp.square_to_cosine_hemisphere(sampler.next_2d(seen))
        lg += mi.Color3f(med.sky) * med.transmittance(xg, w, mi.Float(dr.inf), sampler, seen)
    return dr.select(seen, med.transmittance(o, d, tg, sampler, seen) * mi.Color3f(med.g_albedo) * lg, 0.0)


RR_MAX_SURVIVAL = 0.999
"""q_max, the cap on Russian roulette's survival probability. A path that survives k capped vertices in a
medium of albedo c carries the weight (c/q_max)^k with probability q_max^k, so its second moment sums
(c²/q_max)^k: the variance is finite only while c² < q_max. Mitsuba's 0.95 gives an infinite variance for
c > 0.975 (the cloud's 0.99), whose sample means read low at every finite spp; 0.999 keeps it finite up to
c = 0.9995 and still ends every walk in a conservative medium (docs/multiple-scattering.md)."""


def roulette(beta, depth, active, sampler, rr_depth: int, rr_max: float = RR_MAX_SURVIVAL):
    """Russian roulette after ``rr_depth`` vertices, survival min(max β, ``rr_max``): (β, still active)."""
    rr = active & (depth >= rr_depth)
    q = dr.minimum(dr.max(beta), rr_max)
    survive = sampler.next_1d(rr) < q
    beta = dr.select(rr & survive, beta * dr.rcp(q), beta)
    return beta, active & (~rr | survive) & dr.any(beta > 0)
