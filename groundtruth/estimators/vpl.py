"""``sampling = "vpl"``: the hybrid, with the air's higher orders in clear air gathered from virtual point lights.

Why: on a storm seen through haze most of the multiple-scattering noise is the air's halo around the
sources (orders ≥ 2 whose vertices are all air), which is smooth on the image. A camera path finds it one
random bounce at a time; photons from the sources find it where it is, and one photon's vertices serve
every pixel. Each photon vertex z in the air is a virtual point light (Keller 1997, "Instant radiosity";
in media Raab, Seibert & Keller 2008), and its single scattering along every camera ray is gathered with
equiangular sampling (Kulla & Fajardo 2012), which cancels the 1/r² toward z. Nothing is clamped: the
estimate is unbiased.

The partition (extending the hybrid's, :mod:`.hybrid`; the sum is unbiased for any D ≥ 0). A path eye → x₁
→ x₂ → … → light is this estimator's when every vertex is air-labelled, it has at least two vertices, x₁
is a volume vertex at distance D or more from the eye, and neither the segment eye–x₁ nor x₁–x₂ meets a
cell of the cloud's occupancy grid (:meth:`~.shared.Medium.first_occupied`: the cells where ρ_c may be
above 0). Those two segments then cross air alone, so the gather's transmittance is analytic. The path
tracer (:class:`VplIntegrator`) gives those paths away: along the segment from such an x₁ it does not
count the point lights' air share before the segment meets an occupied cell, and it ends a path whose x₂ is
this estimator's (:meth:`VplIntegrator._given_away`). The light tracer (:mod:`.light_tracing`) keeps every
path with a cloud vertex and x₁ at D or farther, unchanged.

The virtual lights: photons leave the lights as the light tracer's do and walk with the same labels; every
real collision or ground hit outside the occupied cells, reached while all labels so far are air, is a light
of intensity W σ_s,air p_air(ω · ω_in) / σ̄_t at a volume vertex (W the photon's weight, W per channel) or
W (ρ_g / π) cos θ_o on the ground, W sr⁻¹. A walk ends at its first cloud label (its rest is the light
tracer's). Along a camera ray o + t d, t ∈ [D, t_c) (t_c: the first occupied cell, the ground or the air
box's end), light z adds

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
from .light_tracing import LT_BATCHES, PinholeSplat, _emit, add_batches
from .shared import INV_PI, roulette


class VplIntegrator(HybridIntegrator):
    """The hybrid's path tracer less the virtual point lights' paths (property ``near``: D, km)."""

    sampling = "vpl"

    def add_photons(self, camera, width, height, spp, seed, m1, m2, *, photons_per_sample, vpl_photons):
        """The light tracer's half (``photons_per_sample``), then the virtual lights' (``vpl_photons``
        photons, :func:`add_gathered`)."""
        m1, m2 = super().add_photons(camera, width, height, spp, seed, m1, m2,
                                     photons_per_sample=photons_per_sample, vpl_photons=vpl_photons)
        return add_gathered(self, camera, width, height, vpl_photons, seed, m1, m2, spp,
                            max_depth=self.max_depth)

    def _given_away(self, depth, o, d, t, x, wn, surf, pure, t_given, active):
        """``t_given`` of the segment from x = o + t d along wn: at x₁ (depth 0) the distance to the first
        occupied cell along wn where x₁ starts a gathered path (a volume vertex at D or farther, reached
        through air alone, all air so far), else 0; at x₂ (depth 1) ∞ where x₂ lies before that distance and
        the path is still all air (the gather has the rest), else 0; later, unchanged."""
        med = self.medium
        first = active & ~surf & (t >= self.near) & pure & (t < med.first_occupied(o, d, active & (depth == 0)))
        second = active & pure & (t_given > 0.0) & (t < t_given)
        return dr.select(depth == 0, dr.select(first, med.first_occupied(x, wn, first), 0.0),
                         dr.select(depth == 1, dr.select(second, dr.inf, 0.0), t_given))


class VirtualLights:
    """Virtual point lights as NumPy arrays: position (N, 3) km, the photon's direction of arrival (N, 3),
    weight (N, 3) (W per channel, divided by σ̄_t at a volume vertex: W km), on the ground (N,)."""

    def __init__(self, pos, d_in, weight, ground):
        self.pos, self.d_in, self.weight, self.ground = pos, d_in, weight, ground

    def __len__(self) -> int:
        return len(self.pos)


def trace_lights(integ, n_photons: int, seed: int, max_depth: int = -1) -> VirtualLights:
    """The virtual lights of ``n_photons`` photon walks (:func:`_walk_step`, one step per wavefront).
    ``max_depth`` as the path tracer's: vertex m of a walk makes paths of order m + 1, kept while
    m + 2 ≤ max_depth."""
    state = _emit_state(integ, n_photons, seed)
    parts = []
    m = 1
    while state is not None and (max_depth < 0 or m + 2 <= max_depth):
        lights, state = _walk_step(integ, state, _mix(seed, m), m)
        parts.append(lights)
        m += 1
    cat = [np.concatenate([p[i] for p in parts]) if parts else np.zeros((0, 3)) for i in range(3)]
    ground = np.concatenate([p[3] for p in parts]) if parts else np.zeros(0, dtype=bool)
    return VirtualLights(*cat, ground)


def thin(lights: VirtualLights, eye, reach: float, seed: int) -> VirtualLights:
    """Russian roulette on the lights by distance ρ from the eye: each survives with q = min(1, reach / ρ)
    and its weight is divided by q, so the estimate stays unbiased.

    Why: a light at distance ρ adds about W / ρ to the image (its 1/h over the pixels it lies near), so
    q ∝ 1/ρ keeps the survivors' shares about equal; the walks' many vertices tens of km away in thin air
    otherwise cost most of the gather and carry a small part of the image."""
    rho = np.linalg.norm(lights.pos - np.asarray(eye, dtype=np.float64), axis=1)
    q = np.minimum(1.0, reach / np.maximum(rho, 1e-12))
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


def _emit_state(integ, n, seed):
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(seed, n)
    o, d, power = _emit(integ.lights, sampler)
    return o, d, power, mi.Color3f(1.0), dr.full(mi.Bool, True, n)


def _walk_step(integ, state, seed, m):
    """Vertex m of the walks: the lights it makes (NumPy: pos, d_in, weight, ground) and the walks' state
    after it (None when none is left). The state keeps its width (ended walks are masked, not compacted), so
    that every step runs one compiled kernel."""
    med = integ.medium
    o, d, power, beta, act = state
    n = dr.width(act)
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(dr.opaque(mi.UInt32, seed), n)
    t, w_null, surf, act = med.next_vertex(o, d, sampler, act, med.ground_t(o, d), med.air_exit(o, d))
    x = o + t * d
    if med.has_ground:
        x = med.onto_ground(x, surf)
    vol = act & ~surf
    sig_t = mi.Color3f(med.sig_t_air)
    if med.has_cloud:
        sig_t += med.kappa * med.rho(x, vol)
    weight = power * beta * w_null * dr.select(surf, 1.0, dr.rcp(dr.mean(sig_t)))
    keep = act & (med.first_occupied(x, d, act) > 0.0)  # not in a cell that may hold cloud
    _, sig_s, sc = med.scattering(x, 0.0, vol)
    wn, _, wgt, cloud = integ.sample_component(x, d, sig_s, sc, sampler, vol, directed=False)
    beta[vol] *= w_null * wgt / dr.mean(sig_t)
    if med.has_ground:
        wn, beta = med.bounce(wn, beta, w_null, surf, sampler)
    act &= ~cloud  # a cloud label: the rest of the walk is the light tracer's
    beta, act = roulette(beta, dr.opaque(mi.UInt32, m), act, sampler, integ.rr_depth, integ.rr_max)
    x, wn = mi.Point3f(x), mi.Vector3f(wn)
    dr.eval(x, d, weight, keep, surf, wn, beta, act)
    k = np.asarray(keep, dtype=bool)
    lights = (_np3(x)[k], _np3(d)[k], _np3(weight)[k], np.broadcast_to(np.asarray(surf, dtype=bool), k.shape)[k])
    if not dr.any(act):
        return lights, None
    return lights, (x, wn, power, beta, act)


def _np3(v) -> np.ndarray:
    return np.stack([np.asarray(v.x, dtype=np.float64), np.asarray(v.y, dtype=np.float64),
                     np.asarray(v.z, dtype=np.float64)], axis=-1)


PAIRS_PER_KERNEL = 1 << 22
"""Ray–light pairs evaluated by one kernel of :func:`gather` (its memory: a few hundred bytes a pair)."""


def gather(integ, splat: PinholeSplat, lights: VirtualLights, n_photons: int, seed: int) -> np.ndarray:
    """The (H, W, 3) image (W km⁻² sr⁻¹) of the virtual lights' single scattering along one camera ray per
    pixel (a uniform position in it: the box filter), over ``n_photons`` photons. The pairs (ray, light) run
    as flat lanes, a chunk of lights at a time, each ray's sum by a block reduction."""
    h, w = splat.height, splat.width
    n_rays, n = w * h, len(lights)
    if n == 0:
        return np.zeros((h, w, 3))
    o, d, t_end = _camera_rays(integ.medium, splat, seed)
    vp = _to_drjit(lights)
    chunk = max(1, min(n, PAIRS_PER_KERNEL // n_rays))
    total = np.zeros((n_rays, 3))
    for c, start in enumerate(range(0, n, chunk)):
        size = min(chunk, n - start)
        lane = dr.arange(mi.UInt32, n_rays * size)
        ray, j = lane // size, start + lane % size
        sampler = mi.load_dict({"type": "independent"})
        sampler.seed(dr.opaque(mi.UInt32, _mix(seed, c + 1)), n_rays * size)
        L = _pair(integ, vp, j, o, dr.gather(mi.Vector3f, d, ray), dr.gather(mi.Float, t_end, ray), sampler)
        total += np.stack([np.asarray(dr.block_sum(v, size), dtype=np.float64) for v in (L.x, L.y, L.z)], axis=-1)
    return total.reshape(h, w, 3) / n_photons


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
    dr.eval(d, t_end)
    return o, d, t_end


def _to_drjit(lights: VirtualLights):
    def p3(a, cls):
        a = np.asarray(a, dtype=np.float32)
        return cls(a[:, 0], a[:, 1], a[:, 2])
    return (p3(lights.pos, mi.Point3f), p3(lights.d_in, mi.Vector3f), p3(lights.weight, mi.Color3f),
            mi.Bool(np.asarray(lights.ground, dtype=bool)))


def _pair(integ, vp, j, o, d, t_hi, sampler):
    """Light j's single scattering along o + t d, t ∈ [D, t_hi), from one equiangular sample (the module's
    docstring), W km⁻² sr⁻¹ per photon."""
    med = integ.medium
    pos, d_in, weight, ground = vp
    t_lo = integ.near
    z = dr.gather(mi.Point3f, pos, j)
    rel = z - o
    t0 = dr.dot(rel, d)
    h = dr.maximum(dr.norm(rel - t0 * d), 1e-7)
    th_a = dr.atan2(t_lo - t0, h)
    th_b = dr.minimum(dr.atan2(t_hi - t0, h), 0.5 * math.pi - 1e-7)
    t = t0 + h * dr.tan(th_a + sampler.next_1d() * (th_b - th_a))
    y = o + t * d
    to_z = z - y
    r = dr.maximum(dr.norm(to_z), 1e-7)
    wz = to_z / r
    ok = (th_b > th_a) & (t >= t_lo) & (t < t_hi) & _clear(med, y, wz, r)
    val_y, _ = med.scattering_parts(y, dr.dot(wz, d), ok)
    on_ground = dr.gather(mi.Bool, ground, j)
    val_z, _ = med.scattering_parts(z, -dr.dot(dr.gather(mi.Vector3f, d_in, j), wz), ok & ~on_ground)
    f_z = dr.select(on_ground, mi.Color3f(med.g_albedo) * (INV_PI * dr.maximum(-wz.z, 0.0)), val_z)
    tr = dr.exp(-mi.Color3f(med.sig_t_air) * (t + r))
    # paper Eq. (2)'s integrand with z for the source, over the equiangular density
    return dr.select(ok, tr * val_y * f_z * dr.gather(mi.Color3f, weight, j) * ((th_b - th_a) / h), 0.0)


def _clear(med, y, w, r):
    """Whether the segment y → y + r w meets neither a cell that may hold cloud nor the ground square."""
    ok = mi.Bool(True)
    if med.has_cloud:
        ok &= med.first_occupied(y, w) >= r
    if med.has_ground:
        ok &= med.ground_t(y, w) >= r * (1.0 - 1e-5)
    return ok


def add_gathered(integ, camera: CameraSpec, width: int, height: int, photons: int, seed: int, m1: np.ndarray,
                 m2: np.ndarray, spp: int, *, max_depth: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """The path tracer's per-sample moments (m1, m2 of ``spp`` samples; (H, W, 3)) plus the virtual lights'
    image from ``photons`` photons in :data:`~.light_tracing.LT_BATCHES` batches, each with its own camera
    rays. Returns moments as :func:`~.light_tracing.add_light_traced` does: the mean is the sum, and
    m2 = m1² + spp (Var_PT / spp + Var_VPL)."""
    splat = PinholeSplat(camera, width, height)
    n = max(1, int(photons) // LT_BATCHES)
    reach = reach_of(camera, integ.medium, _np3(integ.lights.pos))
    imgs = []
    for b in range(LT_BATCHES):
        s = _mix(seed, LT_BATCHES + b)
        lights = thin(trace_lights(integ, n, s, max_depth), camera.position, reach, _mix(s, 1))
        imgs.append(gather(integ, splat, lights, n, _mix(s, 0)))
    return add_batches(m1, m2, spp, imgs)
