"""``sampling = "vpl"``: the hybrid, with every path whose first two segments cross clear air gathered from
virtual point lights.

Why: on a storm seen through haze most of the multiple-scattering noise is light that reaches the air in
front of the cloud (the sources' halo, and the glow the cloud gives off, scattered once more toward the
eye), which is smooth on the image. A camera path finds it one random bounce at a time, a photon splatted
to the eye lands in one pixel; photons from the sources find it where it is, and each photon vertex serves
every pixel. Each photon vertex z outside the cloud is a virtual point light (Keller 1997, "Instant
radiosity"; in media Raab, Seibert & Keller 2008), and its single scattering along every camera ray is
gathered with equiangular sampling (Kulla & Fajardo 2012), which cancels the 1/r² toward z. Nothing is
clamped: the estimate is unbiased.

The partition (extending the hybrid's, :mod:`.hybrid`; the sum is unbiased for any D ≥ 0). A path eye → x₁
→ x₂ → … → light is this estimator's when it has at least two vertices, x₁ is a volume vertex, x₂ lies at
distance D or more from the eye, and neither the segment eye–x₁ nor x₁–x₂ meets a cell of the cloud's
occupancy grid (:meth:`~.shared.Medium.first_occupied`: the cells where ρ_c may be above 0), whatever the
labels of its later vertices. Those two segments then cross air alone, so the gather's transmittance is
analytic. The path tracer (:class:`VplIntegrator`) gives those paths away: along the segment from such an
x₁ it does not count the point lights' share before the segment meets an occupied cell (at D or farther
from the eye), and it ends a path whose x₂ is this estimator's (:meth:`VplIntegrator._given_away`). The
light tracer (:mod:`.light_tracing`) does not connect such an x₁ to the eye. D keeps the lights near the
eye out: each one's 1/h covers much of the image there, a heavy tail that the batches' spread understates.

The virtual lights: photons leave the lights as the light tracer's do and walk with the same labels; every
real collision or ground hit outside the occupied cells is a light of intensity W σ_s,air p_air(ω · ω_in) /
σ̄_t at a volume vertex (W the photon's weight, W per channel) or W (ρ_g / π) cos θ_o on the ground,
W sr⁻¹. Along a camera ray o + t d, t ∈ [0, t_c) (t_c: the first occupied cell, the ground or the air box's
end), light z adds

    T_air(t + r) σ_s,air p_air(cos) I_z(ω) / r²,   with pdf(t) = h / ((θ_b − θ_a) r²) from θ ~ U[θ_a, θ_b),

so each pair weighs T σ_s p I (θ_b − θ_a) / h: h is the ray's closest approach to z. Its second moment
over the lights near a ray diverges logarithmically in h, as the directed sampler's does (:mod:`.directed`).

Variance: one photon set is shared by every pixel of a batch, so the per-pixel moments of the path tracer do
not see it; :data:`~.light_tracing.LT_BATCHES` independent batches (photons and camera rays) give its
variance by their spread, as the light tracer's.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np

from scene.camera import CameraSpec

from .hybrid import HybridIntegrator
from .light_tracing import LT_BATCHES, PinholeSplat, _collide, _emit, _sampler
from .records import Records
from .shared import INV_PI, roulette


class VplIntegrator(HybridIntegrator):
    """The hybrid's path tracer less the virtual point lights' paths (property ``near``: D, km)."""

    sampling = "vpl"
    gathers = True

    def photon_parts(self, camera, width, height, spp, seed, *, photons_per_sample, vpl_photons):
        """The light tracer's half (``photons_per_sample``), then the virtual lights' gather (``vpl_photons``
        photons, :func:`gathered_batches`)."""
        yield from super().photon_parts(camera, width, height, spp, seed, photons_per_sample=photons_per_sample,
                                        vpl_photons=vpl_photons)
        yield "gather", gathered_batches(self, camera, width, height, vpl_photons, seed, max_depth=self.max_depth)

    def _given_away(self, depth, eye, o, d, t, x, ws, surf, t_given, active):
        """``t_given`` of each segment from x = o + t d along a direction of ``ws``: at x₁ (depth 0) the
        distance to the first occupied cell along it where x₁ is a volume vertex reached through air alone,
        else 0; at x₂ (depth 1) −1 where x₂ lies before that distance and at D or farther from the eye (the
        gather has the rest of the path), else 0; later, unchanged."""
        med = self.medium
        first = active & ~surf & (t < med.first_occupied(o, d, active & (depth == 0)))
        second = active & (t_given > 0.0) & (t < t_given) & (dr.norm(x - eye) >= self.near)
        later = dr.select(depth == 1, dr.select(second, -1.0, 0.0), t_given)
        return tuple(dr.select(depth == 0, dr.select(first, med.first_occupied(x, w, first), 0.0), later)
                     for w in ws)


class VirtualLights:
    """Virtual point lights as NumPy arrays: position (N, 3) km, the photon's direction of arrival (N, 3),
    weight (N, 3) (W per channel, divided by σ̄_t at a volume vertex: W km), on the ground (N,)."""

    def __init__(self, pos, d_in, weight, ground):
        self.pos, self.d_in, self.weight, self.ground = pos, d_in, weight, ground

    def __len__(self) -> int:
        return len(self.pos)


def trace_lights(integ, n_photons: int, seed: int, max_depth: int = -1) -> VirtualLights:
    """The virtual lights of ``n_photons`` photon walks (:func:`_walk`), in a fixed order (photon, then
    vertex) whatever order the lanes stored them in. ``max_depth`` as the path tracer's: vertex m of a walk
    makes paths of order m + 1, kept while m + 2 ≤ max_depth."""
    cap = 4 * n_photons + 64
    while True:
        store = Records(LIGHT_FIELDS, cap)
        _walk(integ, store, int(n_photons), int(seed), int(max_depth))
        if not store.overflowed():
            break
        cap = store.needed() + store.needed() // 4  # the same seed walks the same way: again, with room for all
    rec = store.read(11, 10)
    return VirtualLights(rec[:, 0:3], rec[:, 3:6], rec[:, 6:9], rec[:, 9] > 0.5)


LIGHT_FIELDS = 12
"""A light's record: position, direction of arrival, weight, on the ground, photon, vertex."""


@dr.syntax
def _walk(integ, store: Records, n_photons: int, seed: int, max_depth: int):
    """The photons' walks (one per lane), labelled as the light tracer's (:func:`.light_tracing._walk_on`):
    every real collision or ground hit outside the occupied cells is a light (the module's docstring)."""
    med = integ.medium
    sampler = _sampler(seed, n_photons)
    o, d, power = _emit(integ.lights, sampler)
    beta = mi.Color3f(1.0)
    photon = dr.arange(mi.UInt32, n_photons)
    limit = mi.UInt32(2**31 if max_depth < 0 else max_depth)
    m = mi.UInt32(1)
    act = mi.Bool(True)
    while act:
        act &= m + 2 <= limit
        t, w_null, surf, act, x, vol, sig_t = _collide(med, o, d, sampler, act)
        weight = power * beta * w_null * dr.select(surf, 1.0, dr.rcp(dr.mean(sig_t)))
        store.add((x.x, x.y, x.z, d.x, d.y, d.z, weight.x, weight.y, weight.z, dr.select(surf, 1.0, 0.0),
                   photon, m), act & (med.first_occupied(x, d, act) > 0.0))
        _, sig_s, sc = med.scattering(x, 0.0, vol)
        wn, _, wgt, _ = integ.sample_component(x, d, sig_s, sc, sampler, vol, directed=False)
        beta[vol] *= w_null * wgt / dr.mean(sig_t)
        if dr.hint(med.has_ground, mode="scalar"):
            wn, beta = med.bounce(wn, beta, w_null, surf, sampler)
        beta, act = roulette(beta, m, act, sampler, integ.rr_depth, integ.rr_max)
        o[act] = x
        d[act] = wn
        m[act] += 1


def thin(lights: VirtualLights, eye, near: float, reach: float, seed: int) -> VirtualLights:
    """The lights at ``near`` (D, km) or farther from the eye (nearer ones are the path tracer's), after
    Russian roulette by their distance ρ from the eye: each survives with q = min(1, reach / ρ) and its
    weight is divided by q, so the estimate stays unbiased.

    Why: a light at distance ρ adds about W / ρ to the image (its 1/h over the pixels it lies near). Near
    the eye that is a heavy tail that the batches' spread understates; far away, q ∝ 1/ρ keeps the
    survivors' shares about equal, and the walks' many vertices tens of km away in thin air otherwise cost
    most of the gather and carry a small part of the image."""
    rho = np.linalg.norm(lights.pos - np.asarray(eye, dtype=np.float64), axis=1)
    q = np.where(rho >= near, np.minimum(1.0, reach / np.maximum(rho, 1e-12)), 0.0)
    keep = np.random.default_rng(seed).random(len(q)) < q
    return VirtualLights(lights.pos[keep], lights.d_in[keep], lights.weight[keep] / q[keep, None],
                         lights.ground[keep])


def reach_of(camera: CameraSpec, medium, lights_pos) -> float:
    """The distance, km, beyond which :func:`thin` thins the lights: the farthest of the point lights and
    the cloud box's corners from the eye."""
    eye = np.asarray(camera.position, dtype=np.float64)
    pts = [np.asarray(lights_pos, dtype=np.float64).reshape(-1, 3)]
    if medium.has_cloud:
        lo, hi = np.array(list(medium.lo)), np.array(list(medium.hi))
        pts.append(np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]))
    return float(max(np.linalg.norm(np.concatenate(pts) - eye, axis=1).max(), 1e-3))


def _mix(a: int, b: int) -> int:
    """A 32-bit seed from two integers (SplitMix64's finaliser): distinct streams for walks and batches."""
    z = (int(a) * 0x9E3779B97F4A7C15 + int(b) + 1) & 0xFFFFFFFFFFFFFFFF
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & 0xFFFFFFFFFFFFFFFF
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & 0xFFFFFFFFFFFFFFFF
    return (z ^ (z >> 31)) & 0x7FFFFFFF


def _np3(v) -> np.ndarray:
    return np.stack([np.asarray(v.x, dtype=np.float64), np.asarray(v.y, dtype=np.float64),
                     np.asarray(v.z, dtype=np.float64)], axis=-1)


PAIRS_PER_KERNEL = 1 << 22
"""Ray–light pairs evaluated by one kernel of :func:`gather` (its memory: a few hundred bytes a pair)."""


LIGHTS_PER_RAY = 64
"""Lights each camera ray draws (:func:`gather`) where a batch has more."""


def gather(integ, splat: PinholeSplat, lights: VirtualLights, n_photons: int, seed: int,
           per_ray: int = LIGHTS_PER_RAY) -> np.ndarray:
    """The (H, W, 3) image (W km⁻² sr⁻¹) of the virtual lights' single scattering along one camera ray per
    pixel (a uniform position in it: the box filter), over ``n_photons`` photons: every light, or where
    there are more than ``per_ray``, ``per_ray`` lights drawn per ray (:func:`_draw_lights`). The pairs
    (ray, light) run as flat lanes, a chunk of rays at a time, each ray's sum by a block reduction. Every
    random number is keyed by the ray's (or the pair's) global index, so the image does not depend on the
    chunks."""
    h, w = splat.height, splat.width
    n_rays, n = w * h, len(lights)
    if n == 0:
        return np.zeros((h, w, 3))
    o, d, t_end = _camera_rays(integ.medium, splat, seed)
    k = min(n, per_ray)
    vp = _to_drjit(lights)
    draw = k < n
    if draw:
        sig_t = float(np.mean(np.asarray(integ.medium.sig_t_air, dtype=np.float64)))
        wbar = mi.Float(_bound_weights(lights, splat.eye, sig_t))
    rays_per_chunk = max(1, PAIRS_PER_KERNEL // k)
    total = np.zeros((n_rays, 3))
    for r0 in range(0, n_rays, rays_per_chunk):
        r1 = min(n_rays, r0 + rays_per_chunk)
        ray = r0 + dr.arange(mi.UInt32, (r1 - r0) * k) // k
        if draw:
            rays = dr.arange(mi.UInt32, r0, r1)
            j, wgt = _draw_lights(vp[0], wbar, o, dr.gather(mi.Vector3f, d, rays),
                                  dr.gather(mi.Float, t_end, rays), k, _rng(seed, 7, r0, r1 - r0))
        else:
            j, wgt = dr.arange(mi.UInt32, (r1 - r0) * k) % k, mi.Float(1.0)
        xi = _rng(seed, 1, r0 * k, (r1 - r0) * k).next_float32()
        L = _pair(integ, vp, j, o, dr.gather(mi.Vector3f, d, ray), dr.gather(mi.Float, t_end, ray), xi) * wgt
        total[r0:r1] = np.stack([np.asarray(dr.block_sum(v, k), dtype=np.float64) for v in (L.x, L.y, L.z)], axis=-1)
    return total.reshape(h, w, 3) / n_photons


def _rng(seed: int, stream: int, first: int, size: int):
    """PCG32 streams for lanes ``first`` … ``first + size − 1`` of a global numbering (the constructor adds
    each lane's offset to both state and sequence), so a lane's numbers do not depend on the chunk."""
    return mi.PCG32(size, mi.UInt64(_mix(seed, stream) + first), mi.UInt64(first))


def _bound_weights(lights: VirtualLights, eye, sig_t: float) -> np.ndarray:
    """W̄_j exp(−σ̄_t ρ_j) of :func:`_draw_lights` over its maximum (float32-safe: only ratios matter), and
    at least 1e-30 where it is above 0, so that float32 rounding does not take a light out of the draw."""
    rel = lights.pos - np.asarray(list(eye), dtype=np.float64)
    wbar = np.abs(lights.weight).mean(axis=1) * np.exp(-sig_t * np.linalg.norm(rel, axis=1))
    wbar = wbar / max(float(wbar.max()), 1e-300)
    return np.where(wbar > 0, np.maximum(wbar, 1e-30), 0.0).astype(np.float32)


def _bound(pos, wbar, eye, d, t_end, j):
    """b_j of :func:`_draw_lights` for rays (eye, d) over [0, t_end): W̄_j (θ_b − θ_a) / h, with
    θ_b − θ_a = atan((t_end − t₀)/h) − atan(−t₀/h) as one atan2 of |z − eye|² = h² + t₀² (no cancellation
    between two angles near ±π/2)."""
    rel = dr.gather(mi.Point3f, pos, j) - eye
    t0 = dr.dot(rel, d)
    h = dr.maximum(dr.norm(rel - t0 * d), 1e-7)
    te = dr.minimum(t_end, 1e30)
    return dr.gather(mi.Float, wbar, j) * dr.atan2(te * h, dr.squared_norm(rel) - t0 * te) / h


@dr.syntax
def _draw_lights(pos, wbar, eye, d, t_end, k: int, rng):
    """``k`` lights per ray (rays d, (R,); gathered segment [0, t_end)), drawn in proportion to the bound
    b_j = W̄_j exp(−σ̄_t ρ_j) ∫ dt / r² = W̄_j exp(−σ̄_t ρ_j) (θ_b − θ_a) / h (:func:`_bound`): the pair's value
    without its phase functions and shadowing, its transmittance exp(−σ_t (t + r)) bounded by the light's
    distance ρ_j from the eye (t + r ≥ ρ_j). The k draws are stratified in the bounds' CDF, which is summed in
    double precision and walked once per ray (both walks compute the same b_j, so the second ends at the
    first's sum). Returns the lights (R k,) and each draw's weight 1 / (k P(j)), P(j) = b_j / Σ b (the width
    of j's interval of the CDF as walked): the sum stays unbiased. A ray whose bounds are all 0 gets weight 0."""
    n = dr.width(wbar)
    lanes = dr.width(d)
    f64 = dr.float64_array_t(mi.Float)
    tot = dr.zeros(f64, lanes)
    j = dr.zeros(mi.UInt32, lanes)
    while j < n:
        tot += f64(_bound(pos, wbar, eye, d, t_end, j))
        j += 1
    out_j = dr.zeros(mi.UInt32, lanes * k)
    out_w = dr.zeros(mi.Float, lanes * k)
    base = dr.arange(mi.UInt32, lanes) * k
    cum = dr.zeros(f64, lanes)
    i = dr.zeros(mi.UInt32, lanes)
    u = rng.next_float64() * tot / k
    j = dr.zeros(mi.UInt32, lanes)
    while j < n:
        b = f64(_bound(pos, wbar, eye, d, t_end, j))
        nxt = cum + b
        while (i < k) & (u < nxt):
            dr.scatter(out_j, j, base + i)
            dr.scatter(out_w, mi.Float(tot / (k * (nxt - cum))), base + i)  # the interval walked: P(j) exactly
            i += 1
            u = (f64(i) + rng.next_float64()) * tot / k
        cum = nxt
        j += 1
    return out_j, out_w


def _camera_rays(med, splat: PinholeSplat, seed: int):
    """One ray per pixel, at a uniform position in it: (eye, directions, where each ray's gathered segment
    ends: the first occupied cell, the ground or the air box)."""
    h, w = splat.height, splat.width
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(dr.opaque(mi.UInt32, seed), w * h)
    idx = dr.arange(mi.UInt32, w * h)
    jit = sampler.next_2d()
    sx = (2.0 * (mi.Float(idx % w) + jit.x) / w - 1.0) * splat.tx
    sy = (1.0 - 2.0 * (mi.Float(idx // w) + jit.y) / h) * splat.ty
    d = dr.normalize(mi.Vector3f(splat.f) + sx * mi.Vector3f(splat.r) + sy * mi.Vector3f(splat.u))
    o = mi.Point3f(splat.eye)
    t_end = dr.minimum(dr.minimum(med.first_occupied(o, d), med.ground_t(o, d)), med.air_exit(o, d))
    t_end = dr.minimum(t_end, dr.full(mi.Float, dr.inf, w * h))  # one per ray, also where no bound depends on it
    dr.eval(d, t_end)
    return o, d, t_end


def _to_drjit(lights: VirtualLights):
    def p3(a, cls):
        a = np.asarray(a, dtype=np.float32)
        return cls(a[:, 0], a[:, 1], a[:, 2])
    return (p3(lights.pos, mi.Point3f), p3(lights.d_in, mi.Vector3f), p3(lights.weight, mi.Color3f),
            mi.Bool(np.asarray(lights.ground, dtype=bool)))


def _pair(integ, vp, j, o, d, t_hi, xi):
    """Light j's single scattering along o + t d, t ∈ [0, t_hi), from one equiangular sample (uniform ``xi``;
    the module's docstring), W km⁻² sr⁻¹ per photon."""
    med = integ.medium
    pos, d_in, weight, ground = vp
    z = dr.gather(mi.Point3f, pos, j)
    rel = z - o
    t0 = dr.dot(rel, d)
    h = dr.maximum(dr.norm(rel - t0 * d), 1e-7)
    th_a = dr.atan2(-t0, h)
    th_b = dr.minimum(dr.atan2(t_hi - t0, h), 0.5 * math.pi - 1e-7)
    t = t0 + h * dr.tan(th_a + xi * (th_b - th_a))
    y = o + t * d
    to_z = z - y
    r = dr.maximum(dr.norm(to_z), 1e-7)
    wz = to_z / r
    ok = (th_b > th_a) & (t >= 0.0) & (t < t_hi) & med.clear_segment(y, wz, r)
    val_y, _ = med.scattering_parts(y, dr.dot(wz, d), ok)
    on_ground = dr.gather(mi.Bool, ground, j)
    val_z, _ = med.scattering_parts(z, -dr.dot(dr.gather(mi.Vector3f, d_in, j), wz), ok & ~on_ground)
    f_z = dr.select(on_ground, mi.Color3f(med.g_albedo) * (INV_PI * dr.maximum(-wz.z, 0.0)), val_z)
    tr = dr.exp(-mi.Color3f(med.sig_t_air) * (t + r))
    # paper Eq. (2)'s integrand with z for the source, over the equiangular density
    return dr.select(ok, tr * val_y * f_z * dr.gather(mi.Color3f, weight, j) * ((th_b - th_a) / h), 0.0)


def gathered_batches(integ, camera: CameraSpec, width: int, height: int, photons: int, seed: int, *,
                     max_depth: int = -1) -> list[np.ndarray]:
    """The virtual lights' images (H, W, 3; W km⁻² sr⁻¹) of :data:`~.light_tracing.LT_BATCHES` independent
    batches of ``photons`` / LT_BATCHES photons, each with its own camera rays."""
    splat = PinholeSplat(camera, width, height)
    n = max(1, int(photons) // LT_BATCHES)
    reach = reach_of(camera, integ.medium, _np3(integ.lights.pos))
    imgs = []
    for b in range(LT_BATCHES):
        s = _mix(seed, LT_BATCHES + b)
        lights = thin(trace_lights(integ, n, s, max_depth), camera.position, integ.near, reach, _mix(s, 1))
        imgs.append(gather(integ, splat, lights, n, _mix(s, 0)))
    return imgs
