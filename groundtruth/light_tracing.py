"""Light tracing of the point lights' paths that scatter in the cloud: the hybrid reference's second half.

Why: a thundercloud is optically thick (τ in the hundreds, albedo ≈ 1) and is lit by sources next to
it. A camera path must random-walk through the cloud until one of its next-event estimates finds the
lit side, so the equiangular path tracer's multiple-scattering estimate has a heavy tail: its per-sample
relative variance was 81 (median pixel) and 10⁴ (99th percentile) on tiny at 16 384 spp, against ≈ 1 for
single scattering. Photons started at the sources enter the cloud where it is lit, and every vertex of
their walk connects to the pinhole: the walk is where the light is.

The estimator (Veach 1997, §10.2, light tracing; for media Pauly et al. 2000). A photon leaves light k,
chosen with probability P(k) ∝ Ī_k, in a uniform direction with power β = 4π I_k / P(k) (W, per
channel). Delta tracking (the integrator's :meth:`_collide`) finds its real collisions; at each collision
x, the intensity it scatters toward the eye, β w σ_s p(ω·ω_eye) / σ̄_t (W sr⁻¹; w the spectral
null-collision weight, σ̄_t the channel mean of σ_t), reaches the pinhole through T(x, eye), and lands
in the pixel containing x's projection with the box filter's density: the pixel's value is the mean
radiance over its area on the image plane at focal distance 1, so an intensity I at distance r seen at
angle θ from the optical axis adds I T / (r² A_pix cos³ θ) (W km⁻² sr⁻¹, A_pix the pixel's area on
that plane). The Lambertian ground adds β (ρ/π) cos θ_o at its hits. A ground hit or a real collision
continues the walk as the path tracer's does (cosine or phase sampling, the same Russian roulette).

The partition (what makes the hybrid unbiased). The point lights' image is an integral over paths
eye → x₁ → … → x_n → light, and the scattering coefficient at each vertex is a sum of two components,
the air's and the cloud's; expanding the product of those sums labels every vertex *air* or *cloud*.
Each labelled path is counted by exactly one technique:

* the path tracer (``sampling = "hybrid"`` of :class:`~groundtruth.equiangular.EquiangularIntegrator`)
  counts those whose first vertex x₁ lies within D of the eye (every label), and beyond D those whose
  vertices are all air. Its walk draws each vertex's label (the cloud's lobe with probability
  p_c = σ̄_s,c / σ̄_s, weight σ_s,c / p_c; else the air's phase mixed with the light-directed density,
  weight σ_s,air p_air / ((1 − p_c) pdf)) and so knows which paths are its own; the sun's and sky's
  paths are all its own;
* this tracer counts the rest: x₁ (the vertex it connects to the eye) at D or farther, and at least one
  cloud vertex. Its walk draws labels the same way, without the light-directed part; a connection takes
  the whole σ_s p once the photon has a cloud vertex, and the cloud's σ_s,c p_c alone before.

D (:func:`near_distance`) keeps the eye's neighbourhood on the camera's side, where light tracing's
1/r² has an infinite variance; any D ≥ 0 is unbiased. A pass traces one photon per camera sample, in
:data:`LT_BATCHES` batches whose spread gives its variance.

Checked against the path tracer, per pixel and on the image sum (tests/groundtruth/test_light_tracing.py):
the photons' single scattering of the cloud; the hybrid at orders ≤ 2 and at every order on a cloud thin
enough for the path tracer to converge (a path counted twice gave a global z of 33, the eye's paths
counted by both 4.5; the test asks ≤ 4). Measured (scratch runs, 2 cores): tiny at 32×24, every order,
the hybrid at 1024 spp (132 s) 495 ± 0.5 % against the product path tracer at 4096 spp (124 s)
505 ± 3.2 %; fig6e (ground, bounded air, sun, sky) at 45×30, orders ≤ 3, 210.7 ± 0.15 % against
206.9 ± 0.95 %, per-pixel z mean 0.09, std 1.02.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np

from scene.camera import CameraSpec, camera_frame

INV_PI = 1.0 / math.pi


class PinholeSplat:
    """The pinhole's projection and importance for a width × height image of ``camera``."""

    def __init__(self, camera: CameraSpec, width: int, height: int):
        fr = camera_frame(camera)
        self.eye = mi.ScalarPoint3f(*[float(v) for v in fr.origin])
        self.f = mi.ScalarVector3f(*[float(v) for v in fr.forward])
        self.r = mi.ScalarVector3f(*[float(v) for v in fr.right])
        self.u = mi.ScalarVector3f(*[float(v) for v in fr.up])
        self.width, self.height = int(width), int(height)
        # the vertical fov is the camera's; the horizontal extent is the film's aspect (as Mitsuba's sensor)
        self.ty = fr.tan_half_fov
        self.tx = fr.tan_half_fov * self.width / self.height
        # a pixel's area on the image plane at focal distance 1
        self.a_pix = (2.0 * self.tx / self.width) * (2.0 * self.ty / self.height)

    def project(self, x, active):
        """(pixel index, unit direction x → eye, distance, importance 1 / (r² A_pix cos³ θ), inside)."""
        v = x - self.eye
        z = dr.dot(v, self.f)
        r = dr.norm(v)
        safe_z = dr.maximum(z, 1e-12)
        sx = dr.dot(v, self.r) / safe_z
        sy = dr.dot(v, self.u) / safe_z
        px = (sx / self.tx + 1.0) * (0.5 * self.width)
        py = (1.0 - sy / self.ty) * (0.5 * self.height)
        inside = active & (z > 0.0) & (px >= 0.0) & (px < self.width) & (py >= 0.0) & (py < self.height)
        ix = dr.clip(mi.Int32(dr.floor(px)), 0, self.width - 1)
        iy = dr.clip(mi.Int32(dr.floor(py)), 0, self.height - 1)
        idx = mi.UInt32(iy * self.width + ix)
        cos = z / dr.maximum(r, 1e-12)
        imp = dr.rcp(dr.maximum(r * r * self.a_pix * cos * cos * cos, 1e-30))
        to_eye = -v / dr.maximum(r, 1e-12)
        return idx, to_eye, r, imp, inside


class _Image:
    """The splat target, held by an object so that a symbolic loop scatters into it instead of carrying it."""

    def __init__(self, n: int):
        self.data = dr.zeros(mi.Float, n)


def trace_photons(integ, splat: PinholeSplat, n_photons: int, seed: int, *, max_depth: int = -1,
                  partition: bool = True, near: float = 0.0) -> np.ndarray:
    """One batch of ``n_photons`` photons from the point lights: the (H, W, 3) image (W km⁻² sr⁻¹) of the
    paths they carry, every path (``partition`` False: a check against the path tracer) or the hybrid's
    share (a cloud vertex, and the vertex seen by the eye at ``near`` km or farther). ``integ`` is a
    configured :class:`~groundtruth.equiangular.EquiangularIntegrator`."""
    return _trace(integ, splat, int(n_photons), int(seed), int(max_depth), bool(partition), float(near))


@dr.syntax
def _trace(integ, splat, n_photons, seed, max_depth, partition, near):
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(seed, n_photons)
    img = _Image(splat.width * splat.height * 3)
    limit = mi.UInt32(2**31 if max_depth < 0 else max_depth)
    k, pmf = integ.light_dist.sample_pmf(sampler.next_1d(), True)
    o = dr.gather(mi.Point3f, integ.light_pos, k)
    d = mi.warp.square_to_uniform_sphere(sampler.next_2d())
    power = 4.0 * math.pi * dr.gather(mi.Color3f, integ.light_power, k) / pmf  # W per photon
    beta = mi.Color3f(1.0)  # the walk's throughput (Russian roulette on it, as the path tracer's)
    seen_cloud = mi.Bool(False)
    depth = mi.UInt32(0)  # real vertices so far; vertex n is order n, allowed while n + 1 ≤ max_depth
    act = mi.Bool(True)
    while act:
        act &= depth + 2 <= limit
        tg = integ._ground_t(o, d)
        te = integ._air_exit(o, d)
        t, w_null, found = integ._collide(o, d, sampler, act, dr.minimum(tg, te))
        surf = mi.Bool(False)
        if dr.hint(integ.has_ground, mode="scalar"):
            surf = act & ~found & dr.isfinite(tg) & (t >= tg) & (tg <= te)
        act &= found | surf
        x = o + t * d
        if dr.hint(integ.has_ground, mode="scalar"):
            x[surf] = mi.Point3f(x.x, x.y, integ.g_height + 1e-6)
        vol = act & ~surf
        sig_t = mi.Color3f(integ.sig_t_air)
        if dr.hint(integ.has_cloud, mode="scalar"):
            sig_t += integ.kappa * integ._rho(x, vol)
        # the connection to the eye
        idx, to_eye, r, imp, seen = splat.project(x, act)
        seen &= r >= near  # nearer vertices are the path tracer's (their 1/r² has an infinite variance here)
        cos_o = dr.dot(to_eye, d)
        val_air, val_cloud = integ._scattering_parts(x, cos_o, seen & vol)
        if dr.hint(partition, mode="scalar"):
            f_vol = dr.select(seen_cloud, val_air + val_cloud, val_cloud)
        else:
            f_vol = val_air + val_cloud
        intensity = dr.select(vol, power * beta * w_null * f_vol / dr.mean(sig_t), 0.0)
        if dr.hint(integ.has_ground, mode="scalar"):
            f_g = mi.Color3f(integ.g_albedo) * (INV_PI * dr.maximum(to_eye.z, 0.0))
            if dr.hint(partition, mode="scalar"):
                f_g = dr.select(seen_cloud, f_g, 0.0)
            intensity[surf] = power * beta * w_null * f_g
        seen &= dr.any(intensity > 0.0)
        value = intensity * imp * integ._transmittance(x, to_eye, r, sampler, seen)
        dr.scatter_reduce(dr.ReduceOp.Add, img.data, value.x, idx * 3 + 0, seen)
        dr.scatter_reduce(dr.ReduceOp.Add, img.data, value.y, idx * 3 + 1, seen)
        dr.scatter_reduce(dr.ReduceOp.Add, img.data, value.z, idx * 3 + 2, seen)
        # the walk goes on
        _, sig_s, sc = integ._scattering(x, 0.0, vol)
        if dr.hint(partition, mode="scalar"):
            wn, cos, weight, cloud = integ._sample_component(x, d, sig_s, sc, sampler, vol, directed=False)
            seen_cloud |= cloud
            beta[vol] *= w_null * weight / dr.mean(sig_t)
        else:
            wn, cos, pdf = integ._sample_direction(x, d, sig_s, sc, sampler, vol, directed=False)
            val, _, _ = integ._scattering(x, cos, vol)
            beta[vol] *= w_null * val / (dr.mean(sig_t) * pdf)
        if dr.hint(integ.has_ground, mode="scalar"):
            wn[surf] = mi.warp.square_to_cosine_hemisphere(sampler.next_2d(surf))
            beta[surf] *= w_null * mi.Color3f(integ.g_albedo)
        o[act] = x
        d[act] = wn
        depth[act] += 1
        beta, act = integ._roulette(beta, depth, act, sampler)
    out = np.asarray(img.data, dtype=np.float64).reshape(splat.height, splat.width, 3)
    return out / n_photons



LT_BATCHES = 8
"""Photon batches per pass: their spread is the light-traced image's variance."""


def near_distance(eye, lo, hi) -> float:
    """The hybrid's split distance D, km: half the distance from the eye to the cloud's box [lo, hi].

    A light-traced vertex at distance r from the eye weighs 1/r², whose second moment over the air near
    the eye, ∫ r⁻⁴ r² dr, diverges: the paths whose first vertex from the eye lies within D are the path
    tracer's (there, 1/r² does not appear). Any D ≥ 0 gives an unbiased hybrid; this one keeps the air
    in front of the cloud on the photons' side and the eye's neighbourhood on the camera's."""
    eye, lo, hi = (np.asarray(v, dtype=np.float64) for v in (eye, lo, hi))
    return 0.5 * float(np.linalg.norm(np.maximum(np.maximum(lo - eye, eye - hi), 0.0)))


def add_light_traced(integ, storm, width: int, height: int, spp: int, seed: int, m1: np.ndarray, m2: np.ndarray,
                     *, max_depth: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """A hybrid pass: the path tracer's per-sample moments (m1, m2; (H, W, 3)) plus ``spp`` · W · H photons
    in :data:`LT_BATCHES` batches. Returns moments whose mean is the sum and whose m2 gives the pass's
    variance, m2 = m1² + n (Var_PT / n + Var_LT) with n = spp, as the merge of passes reads it."""
    if not integ.has_cloud:
        return m1, m2  # no cloud vertex: the path tracer has every path
    splat = PinholeSplat(storm.scene.camera, width, height)
    n = max(1, (spp * width * height) // LT_BATCHES)
    near = integ.near
    imgs = np.stack([trace_photons(integ, splat, n, seed * LT_BATCHES + b + 1, max_depth=max_depth,
                                   partition=True, near=near) for b in range(LT_BATCHES)])
    lt = imgs.mean(axis=0)
    var_lt = imgs.var(axis=0, ddof=1) / LT_BATCHES
    m1 = np.asarray(m1, dtype=np.float64)
    var_pt = np.maximum(np.asarray(m2, dtype=np.float64) - m1 * m1, 0.0) / spp
    mean = m1 + lt
    return mean, mean * mean + spp * (var_pt + var_lt)
