"""Light tracing of the point lights' paths that scatter in the cloud: the hybrid reference's second half.

Why: a thundercloud is optically thick, scatters nearly all the light it meets (albedo ≈ 1), and is lit by
sources next to it. A camera path must random-walk through the cloud until one of its next-event estimates
finds the lit side, so the equiangular path tracer's multiple-scattering estimate has a heavy tail. Photons
started at the sources enter the cloud where it is lit, and every vertex of their walk connects to the
pinhole: the walk is where the light is.

The estimator (Veach 1997, §10.2, light tracing; for media Pauly et al. 2000). A photon leaves light k,
chosen with probability P(k) ∝ Ī_k, in a uniform direction with power β = 4π I_k / P(k) (W, per channel).
Delta tracking (:meth:`~.shared.Medium.collide`) finds its real collisions; at each collision x, the
intensity it scatters toward the eye, β w σ_s p(ω·ω_eye) / σ̄_t (W sr⁻¹; w the spectral null-collision
weight, σ̄_t the channel mean of σ_t), reaches the pinhole through T(x, eye), and lands in the pixel
containing x's projection with the box filter's density: the pixel's value is the mean radiance over its
area on the image plane at focal distance 1, so an intensity I at distance r seen at angle θ from the
optical axis adds I T / (r² A_pix cos³ θ) (W km⁻² sr⁻¹, A_pix the pixel's area on that plane). The
Lambertian ground adds β (ρ/π) cos θ_o at its hits. A ground hit or a real collision continues the walk as
the path tracer's does (cosine or phase sampling, the same Russian roulette). Outside the cloud's occupied
cells the eye vertex is taken from the photon's whole flight instead of its collision (the track-length
estimator, :func:`_connect_along`): in clear air a photon seldom collides in a given pixel's view.

The partition (what makes the hybrid unbiased; :mod:`.hybrid`). Every vertex of a path is labelled *air*
or *cloud* by the component of σ_s it scatters by. The path tracer (``sampling = "hybrid"``,
:class:`~.hybrid.HybridIntegrator`) counts the paths whose first vertex x₁ lies within D of the eye (every
label), and beyond D those whose vertices are all air, and the sun's and sky's. This tracer counts the
rest: x₁ (the vertex it connects to the eye) at D or farther, and at least one cloud vertex (less, under
the vpl estimator, the paths its virtual point lights gather: :func:`_gathered`). Its walk draws
labels as the path tracer's does (:meth:`~.hybrid.HybridIntegrator.sample_component`), without the
light-directed part; a connection takes the whole σ_s p once the photon has a cloud vertex, and the cloud's
σ_s,c p_c alone before.

D (:func:`near_distance`) keeps the eye's neighbourhood on the camera's side, where light tracing's 1/r² has
an infinite variance; any D ≥ 0 is unbiased. A pass traces one photon per camera sample, in
:data:`LT_BATCHES` batches whose spread gives its variance.

Checked against the path tracer, per pixel and on the image sum (tests/groundtruth/test_light_tracing.py):
the photons' single scattering of the cloud; the hybrid at orders ≤ 2 and at every order on a cloud thin
enough for the path tracer to converge.
"""

from __future__ import annotations

import itertools
import math

import drjit as dr
import mitsuba as mi
import numpy as np

from scene.camera import CameraSpec, camera_frame

from .records import Records
from .shared import INV_PI, hg, roulette, sample_hg, theta_end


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

    def clip_line(self, o, d, t_max):
        """The part [s_lo, s_hi] of the segment o + s d, s ∈ [0, t_max], inside the view frustum (empty:
        s_lo > s_hi): the four half-spaces v · (t f ∓ a) ≥ 0 (v from the eye; t, a the half-extent and
        axis of each side) are each linear in s."""
        s_lo, s_hi = mi.Float(0.0), mi.Float(t_max)
        v0 = o - self.eye
        for t, a in ((self.tx, self.r), (self.ty, self.u)):
            for n in (t * self.f - a, t * self.f + a):
                c0, c1 = dr.dot(v0, n), dr.dot(d, n)
                bound = -c0 / dr.select(c1 == 0.0, 1.0, c1)
                s_lo = dr.select(c1 > 0.0, dr.maximum(s_lo, bound), s_lo)
                s_hi = dr.select(c1 < 0.0, dr.minimum(s_hi, bound), s_hi)
                s_hi = dr.select((c1 == 0.0) & (c0 < 0.0), -1.0, s_hi)
        return s_lo, s_hi


class _Image:
    """The splat target, held by an object so that a symbolic loop scatters into it instead of carrying it."""

    def __init__(self, n: int):
        self.data = dr.zeros(mi.Float, n)


def trace_photons(integ, splat: PinholeSplat, n_photons: int, seed: int, *, max_depth: int = -1,
                  partition: bool = True, near: float = 0.0, windows=None, record=None) -> np.ndarray:
    """One batch of ``n_photons`` photons from the point lights: the (H, W, 3) image (W km⁻² sr⁻¹) of the
    paths they carry, every path (``partition`` False: a check against the path tracer) or the hybrid's
    share (a cloud vertex, and the vertex seen by the eye at ``near`` km or farther). ``integ`` is a
    configured equiangular integrator (:mod:`groundtruth.estimators`), a
    :class:`~.hybrid.HybridIntegrator` where ``partition``.

    ``windows`` (:class:`~.weight_window.WeightWindows`) splits and roulettes the photons by their importance
    in place of the throughput's Russian roulette; the copies walk on in later generations of lanes.
    ``record`` (a :class:`~.records.Records` of :data:`~.weight_window.PILOT_FIELDS`) receives every vertex
    of a walk without windows, for learning them."""
    sampler = _sampler(seed, n_photons)
    o, d, power = _emit(integ.lights, sampler)
    state = (o, d, power, mi.Color3f(1.0), mi.Bool(False), mi.UInt32(0), mi.Bool(False))
    img = _Image(splat.width * splat.height * 3)
    args = (integ, splat, img, int(max_depth), bool(partition), float(near))
    if windows is None:
        _walk(*args, state, sampler, None, None, record)
    else:
        for generation in itertools.count():
            queue = _split_generation(*args, state, _seed_of(seed, generation), windows)
            if len(queue) == 0:
                break
            state = _state_of(queue)
    out = np.asarray(img.data, dtype=np.float64).reshape(splat.height, splat.width, 3)
    return out / n_photons


def _sampler(seed: int, lanes: int):
    """An independent sampler of ``lanes`` lanes seeded by ``seed``."""
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(int(seed), int(lanes))
    return sampler


QUEUE_FIELDS = 17
"""A split photon's record: origin, direction, power, throughput, cloud vertex so far, depth, lane, copies,
whether the origin is a volume vertex."""
QUEUE_ROOM = 2
"""A generation's queue first has room for this many records per lane (and 64 more); beyond, it is walked again."""


def _split_generation(integ, splat, img, max_depth, partition, near, state, seed, windows):
    """One generation of walks under ``windows`` (:func:`_walk`, its own sampler of ``seed``): the records
    (N, :data:`QUEUE_FIELDS`) of the copies that splitting made, in a fixed order (lane, then depth; each
    repeated as often as its copies). Where the queue overflows, the generation is walked again with the
    same numbers and room for all: keeping a first try's outcome only where it fits would bias it."""
    lanes = dr.width(state[0])
    if lanes >= 2**24:
        raise ValueError(f"{lanes} photons in one generation: at most 2^24 - 1 (its records hold lanes as float32)")
    cap = QUEUE_ROOM * lanes + 64
    while True:
        queue = Records(QUEUE_FIELDS, cap)
        trial = _Image(dr.width(img.data))
        _walk(integ, splat, trial, max_depth, partition, near, state, _sampler(seed, lanes), windows, queue, None)
        if not queue.overflowed():
            break
        cap = queue.needed() + queue.needed() // 4
    img.data += trial.data
    rec = queue.read(13, 14)
    return np.repeat(rec, rec[:, 15].astype(np.int64), axis=0)


def _state_of(queue: np.ndarray):
    """A generation's lanes from the split copies' records (:data:`QUEUE_FIELDS`)."""
    def v3(i, cls):
        return cls(*(np.ascontiguousarray(queue[:, i + k], dtype=np.float32) for k in range(3)))
    return (v3(0, mi.Point3f), v3(3, mi.Vector3f), v3(6, mi.Color3f), v3(9, mi.Color3f),
            mi.Bool(queue[:, 12] > 0.5), mi.UInt32(np.ascontiguousarray(queue[:, 13], dtype=np.uint32)),
            mi.Bool(queue[:, 16] > 0.5))


def _seed_of(seed: int, generation: int) -> int:
    """A distinct 31-bit seed per (batch seed, generation of split copies)."""
    return (int(seed) * 0x9E3779B1 + generation * 0x85EBCA77 + 1) & 0x7FFFFFFF


@dr.syntax
def _walk(integ, splat, img, max_depth, partition, near, state, sampler, windows, queue, record):
    """The photons' walks (one per lane) from ``state``: along every flight the track-length connections of its
    points outside the occupied cells (:func:`_connect_along`, where ``integ.track_samples``), at every real
    collision inside them or ground hit a connection to the eye (:func:`_connect`; where ``integ.eye_lobe``,
    only at a vertex whose predecessor is the light or the ground, and from every volume vertex one through
    a vertex of its own, :func:`_connect_via_lobe`),
    then the next direction (:func:`_walk_on`), then the weight window (``windows``: the copies beyond the
    first into ``queue``) or else Russian roulette."""
    med = integ.medium
    lobe = bool(integ.eye_lobe)
    track = int(integ.track_samples)
    # copies: the loop assigns into its variables in place, and a retried generation starts from ``state`` again
    o, d, power, beta, seen_cloud, depth, from_vol = (type(v)(v) for v in state)
    # depth: vertex n is order n, allowed while n + 1 ≤ max_depth
    limit = mi.UInt32(2**31 if max_depth < 0 else max_depth)
    lane = dr.arange(mi.UInt32, dr.width(o))
    act = mi.Bool(True)
    while act:
        act &= depth + 2 <= limit
        flying = mi.Bool(act)
        t, w_null, surf, act, x, vol, sig_t = _collide(med, o, d, sampler, act)
        seen = _seen(splat, med, x, act, near)
        if dr.hint(lobe, mode="scalar"):
            seen &= ~from_vol  # the path through x is the lobe connection's of the vertex before
            flying &= ~from_vol
        if dr.hint(track > 0, mode="scalar"):
            # x₁ outside the occupied cells is the flight's track-length connection's, inside them x's own
            _connect_along(integ, splat, img, o, d, t, power * beta, seen_cloud, depth, flying, partition, near,
                           sampler)
            seen &= surf | med.occupied(x, seen)
        if dr.hint(partition and integ.gathers, mode="scalar"):
            seen &= ~_gathered(med, splat, x, d, t, depth, surf, near, seen)
        pix, value = _connect(img, splat, med, x, d, power * beta * w_null, sig_t, seen, surf, seen_cloud,
                              partition, sampler)
        if dr.hint(lobe, mode="scalar"):
            pix_l, value_l = _connect_via_lobe(integ, splat, img, x, d, power * beta * w_null, sig_t,
                                               vol & (depth + 3 <= limit), depth, seen_cloud, partition, near,
                                               sampler)
            larger = value_l > value  # the pilot's record keeps a vertex's larger splat
            pix = dr.select(larger, pix_l, pix)
            value = dr.select(larger, value_l, value)
        wn, beta, seen_cloud = _walk_on(integ, x, d, sig_t, w_null, beta, seen_cloud, vol, surf, partition,
                                        sampler)
        o[act] = x
        d[act] = wn
        depth[act] += 1
        from_vol[act] = vol
        if dr.hint(record is not None, mode="scalar"):
            record.add((lane, depth, x.x, x.y, x.z, dr.mean(power * beta), value, pix), act)
        if dr.hint(windows is not None, mode="scalar"):
            copies, scale = windows.copies(x, dr.mean(power * beta), sampler, act)
            beta *= scale
            queue.add((o.x, o.y, o.z, d.x, d.y, d.z, power.x, power.y, power.z, beta.x, beta.y, beta.z,
                       dr.select(seen_cloud, 1.0, 0.0), depth, lane, copies - 1, dr.select(from_vol, 1.0, 0.0)),
                      act & (copies > 1))
            act &= copies > 0
        else:
            beta, act = roulette(beta, depth, act, sampler, integ.rr_depth, integ.rr_max)


def _emit(lights, sampler):
    """A photon: (origin x_k, a uniform direction, its power 4π I_k / P(k), W per channel), k ∝ Ī_k."""
    k, pmf = lights.dist.sample_pmf(sampler.next_1d(), True)
    o = dr.gather(mi.Point3f, lights.pos, k)
    d = mi.warp.square_to_uniform_sphere(sampler.next_2d())
    return o, d, 4.0 * math.pi * dr.gather(mi.Color3f, lights.power, k) / pmf


def _collide(med, o, d, sampler, act):
    """A photon's next vertex from o along d (:meth:`~.shared.Medium.next_vertex`, snapped onto the ground
    where it hits it): (t, w_null, on the ground, still active, x, a volume vertex, σ_t at x in km⁻¹)."""
    t, w_null, surf, act = med.next_vertex(o, d, sampler, act, med.ground_t(o, d), med.air_exit(o, d))
    x = o + t * d
    if med.has_ground:
        x = med.onto_ground(x, surf)
    vol = act & ~surf
    sig_t = mi.Color3f(med.sig_t_air)
    if med.has_cloud:
        sig_t += med.kappa * med.rho(x, vol)
    return t, w_null, surf, act, x, vol, sig_t


def _seen(splat, med, x, act, near):
    """Whether the vertex x projects into the image at ``near`` km or farther from the eye (nearer vertices
    are the path tracer's: their 1/r² has an infinite variance here)."""
    _, _, r, _, inside = splat.project(x, act)
    return inside & (r >= near)


def _gathered(med, splat, x, d, t, depth, surf, near, active):
    """Whether the path connected at x (reached along d from the walk's previous vertex, t km back) is the
    virtual lights' (:mod:`.vpl`): x a volume vertex after the walk's first, with the segments eye–x and
    x–(previous vertex) crossing air alone (:meth:`~.shared.Medium.clear_segment`)."""
    v = x - splat.eye
    r = dr.norm(v)
    ok = active & ~surf & (depth >= 1) & (dr.norm(x - t * d - splat.eye) >= near)
    ok &= med.first_occupied(splat.eye, v / dr.maximum(r, 1e-12), ok) > r
    return ok & med.clear_segment(x, -d, t, ok)


def _connect(img, splat, med, x, d, weight, sig_t, seen, surf, seen_cloud, partition, sampler):
    """Splat the vertex x (reached along d, photon weight β w_null in W) into ``img`` where ``seen``: the
    intensity it sends toward the eye (:func:`_toward_eye`) times T(x, eye) and the pinhole's importance.
    Returns (the pixel, the splat's channel mean: 0 where nothing was splatted)."""
    vol = seen & ~surf
    idx, to_eye, r, imp, _ = splat.project(x, seen)
    f_vol, f_g = _toward_eye(med, x, d, to_eye, vol, seen_cloud, partition)
    intensity = dr.select(vol, weight * f_vol / dr.mean(sig_t), 0.0)
    if med.has_ground:
        intensity[surf] = weight * f_g
    return _splat(img, med, x, to_eye, r, idx, intensity * imp, seen, sampler)


def _splat(img, med, x, to_eye, r, idx, value, seen, sampler):
    """Add ``value`` (intensity × the pinhole's importance) times T(x, eye) into pixel ``idx`` of ``img`` where
    ``seen`` and it is above 0: (the pixel, the splat's channel mean, 0 where nothing was splatted)."""
    seen &= dr.any(value > 0.0)
    value = value * med.transmittance(x, to_eye, r, sampler, seen)
    dr.scatter_reduce(dr.ReduceOp.Add, img.data, value.x, idx * 3 + 0, seen)
    dr.scatter_reduce(dr.ReduceOp.Add, img.data, value.y, idx * 3 + 1, seen)
    dr.scatter_reduce(dr.ReduceOp.Add, img.data, value.z, idx * 3 + 2, seen)
    return idx, dr.select(seen, dr.mean(value), 0.0)


TRACK_SAMPLES = 16
"""Track-length connections per photon flight (the integrators' ``track_samples``; 0: none, every volume
vertex connects at the photon's collisions alone): :func:`_connect_along`."""


def _flight_angles(splat, med, o, d, t_flight, near, active):
    """Where :func:`_connect_along` draws its points on the flight o + s d, s ∈ [0, t_flight]: (t₀ and h, the
    closest approach to the eye and its distance; [s_lo, s_hi], the part inside the view frustum and past the
    first point outside the occupied cells; θ_a; l₁ and c₂, the angle range [θ_a, θ_a + l₁) before and
    [c₂, θ_b) after the angles within D of the eye; Θ = l₁ + θ_b − c₂, the range's measure)."""
    rel = splat.eye - o
    t0 = dr.dot(rel, d)
    h = dr.maximum(dr.norm(rel - t0 * d), 1e-7)
    s_lo, s_hi = splat.clip_line(o, d, t_flight)  # the points outside the image splat nothing
    s_lo = dr.maximum(s_lo, med.first_free(o, d, s_hi, active & (s_hi > s_lo)))  # nor those in occupied cells
    th_a = dr.atan2(s_lo - t0, h)
    th_b = theta_end(t0, h, s_hi)
    th_d = dr.acos(dr.minimum(h / near, 1.0)) if near > 0.0 else mi.Float(0.0)
    c1 = dr.clip(-th_d, th_a, th_b)  # the angles within D of the eye, [c1, c2), are the path tracer's
    c2 = dr.clip(th_d, th_a, th_b)
    l1 = c1 - th_a
    return t0, h, s_lo, s_hi, th_a, l1, c2, l1 + (th_b - c2)


@dr.syntax
def _connect_along(integ, splat, img, o, d, t_flight, weight, seen_cloud, depth, active, partition, near, sampler):
    """The paths eye ← x₁ ← o with x₁ on the photon's flight o → o + t_flight d outside the cloud's occupied
    cells, splatted into ``img`` from ``integ.track_samples`` (K) points of the flight (``weight``: the
    photon's β in W per channel; its labels and ``depth`` as at the flight's collision).

    Why: in clear air a photon leaving the cloud collides seldom (σ_t ≈ 0.1 km⁻¹), so a pixel of the sky
    receives the cloud's glow scattered once toward the eye from few collisions, each landing in one pixel.
    The flight itself estimates the same integral: the photon passed the point y = o + s d with probability
    T̄(s) (the tracker follows the channel mean σ̄_t), so W T_c(s) / T̄(s) σ_s p(y) per km of flight has the
    collision estimator's mean (the track-length estimator; Spanier & Gelbard 1969). T_c / T̄ =
    exp(−(σ_t,air,c − σ̄_t,air) s) because the cloud's σ_t is grey, and outside the occupied cells σ_s is the
    air's alone. The points are equiangular from the eye (Kulla & Fajardo 2012): θ ~ U over the angles of the
    flight's part inside the view frustum, past its first point outside the occupied cells
    (:meth:`~.shared.Medium.first_free`) and at distance D (``near``) or more from the eye, in K strata;
    pdf(s) = h / (Θ r²) cancels the pinhole's 1/r², so a point weighs W T_c/T̄ σ_s p T(y, eye) Θ /
    (K h A_pix cos³ θ), at most π / D over h for a flight passing within D. The partition is the collision
    connection's, point by point: :func:`_gathered`, and the air's share only once the photon has a cloud
    vertex."""
    med = integ.medium
    k_n = int(integ.track_samples)
    t0, h, s_lo, s_hi, th_a, l1, c2, big = _flight_angles(splat, med, o, d, t_flight, near, active)
    ok = active & (s_hi > s_lo) & (big > 1e-6) & dr.isfinite(t_flight)
    if dr.hint(partition, mode="scalar"):
        ok &= seen_cloud  # before the photon's first cloud vertex the air's share is the path tracer's
    sig_air = mi.Color3f(med.sig_t_air)
    shift = sig_air - dr.mean(sig_air)
    # a flight from inside an occupied cell (out of the cloud) is never the gather's: x₁–o meets that cell
    gatherable = ok & ~med.occupied(o, ok)
    k = mi.UInt32(0)
    while ok & (k < k_n):  # a symbolic loop: the lanes with nothing to connect (most, in the cloud) skip it
        a = (mi.Float(k) + sampler.next_1d(ok)) / k_n * big
        th = dr.select(a < l1, th_a + a, c2 + (a - l1))
        s = dr.clip(t0 + h * dr.tan(th), s_lo, s_hi)
        y = o + s * d
        idx, to_eye, r, imp, inside = splat.project(y, ok)
        seen = inside & (r >= near)
        seen &= ~med.occupied(y, seen)
        if dr.hint(partition and integ.gathers, mode="scalar"):
            seen &= ~_gathered(med, splat, y, d, s, depth, mi.Bool(False), near, seen & gatherable)
        val_air, _ = med.scattering_parts(y, dr.dot(to_eye, d), seen)
        value = weight * dr.exp(-shift * s) * val_air * (big * r * r / (h * k_n)) * imp
        _splat(img, med, y, to_eye, r, idx, value, seen, sampler)
        k += 1


def _connect_via_lobe(integ, splat, img, x, d, weight, sig_t, active, depth, seen_cloud, partition, near,
                      sampler):
    """From the volume vertex x (reached along d, photon weight β w_null in W), the paths eye ← y ← x: a
    direction ω' from q = ½ p_x(d · ω') + ½ p_HG(g; ω' · ω_eye), a vertex y by delta tracking along it, and
    y's connection to the eye. Splats into ``img`` and returns (the pixel, the splat's channel mean).

    Why: the vertex connection (:func:`_connect`) weighs p(d · ω_eye), which a cloud's forward lobe (g ≈
    0.85) makes vary over orders of magnitude with the photon's last direction. Here the two phase functions
    at x and y are sampled together, so the splat varies as their convolution, a broader lobe. The intensity
    at y is W / σ̄_t(x) · σ_s p(x; d · ω') / q(ω') · w_null · σ_s p(y; ω' · ω_eye) / σ̄_t(y) (the ground at y:
    ρ_g/π cos θ_o, no σ̄_t), with the partition's share summed over the labels of x and y: the whole once
    the photon has a cloud vertex, else less the product of their air parts (x and y air)."""
    med = integ.medium
    _, sig_s, sc = med.scattering(x, 0.0, active)
    eye_dir = dr.normalize(splat.eye - x)
    g = med.g_c if med.has_cloud else med.g_m
    to_eye_lobe = active & (sampler.next_1d(active) < 0.5)
    w, _, _ = med.draw_phase(d, sig_s, sc, sampler, active & ~to_eye_lobe)
    cos_e = sample_hg(g, sampler.next_1d(to_eye_lobe))
    phi = 2.0 * math.pi * sampler.next_1d(to_eye_lobe)
    sin_e = dr.safe_sqrt(1.0 - cos_e * cos_e)
    w[to_eye_lobe] = mi.Frame3f(eye_dir).to_world(mi.Vector3f(sin_e * dr.cos(phi), sin_e * dr.sin(phi), cos_e))
    cos_x = dr.dot(d, w)
    q = 0.5 * med.phase_pdf(cos_x, sig_s, sc) + 0.5 * hg(g, dr.dot(w, eye_dir))
    air_x, cloud_x = med.scattering_parts(x, cos_x, active)
    t, w_null, surf, ok, y, vol, sig_t_y = _collide(med, x, w, sampler, active)
    seen = _seen(splat, med, y, ok, near)
    if partition and integ.gathers:
        seen &= ~_gathered(med, splat, y, w, t, depth + 1, surf, near, seen)
    vol &= seen
    idx, to_eye, r, imp, _ = splat.project(y, seen)
    air_y, cloud_y = med.scattering_parts(y, dr.dot(to_eye, w), vol)
    whole_x, whole_y = air_x + cloud_x, air_y + cloud_y
    share = whole_x * whole_y
    if partition:
        share = dr.select(seen_cloud, share, share - air_x * air_y)
    f_y = share / dr.mean(sig_t_y)
    if med.has_ground:
        f_g = mi.Color3f(med.g_albedo) * (INV_PI * dr.maximum(to_eye.z, 0.0))
        f_y[surf] = dr.select(seen_cloud, whole_x, cloud_x) * f_g if partition else whole_x * f_g
    intensity = dr.select(seen, weight / (dr.mean(sig_t) * dr.maximum(q, 1e-30)) * w_null * f_y, 0.0)
    return _splat(img, med, y, to_eye, r, idx, intensity * imp, seen, sampler)


def _toward_eye(med, x, d, to_eye, active, seen_cloud, partition):
    """(σ_s p(ω_eye · d) at a volume vertex, km⁻¹ sr⁻¹; (ρ_g / π) cos θ_o at a ground vertex, sr⁻¹ or None
    without a ground): with ``partition``, the cloud's σ_s,c p_c alone until the photon has a cloud vertex,
    and the ground's nothing until then (a ground vertex is an air vertex)."""
    val_air, val_cloud = med.scattering_parts(x, dr.dot(to_eye, d), active)
    f_vol = dr.select(seen_cloud, val_air + val_cloud, val_cloud) if partition else val_air + val_cloud
    f_g = None
    if med.has_ground:
        f_g = mi.Color3f(med.g_albedo) * (INV_PI * dr.maximum(to_eye.z, 0.0))
        if partition:
            f_g = dr.select(seen_cloud, f_g, 0.0)
    return f_vol, f_g


def _walk_on(integ, x, d, sig_t, w_null, beta, seen_cloud, vol, surf, partition, sampler):
    """The walk's next direction at x: (ω, β, a cloud vertex so far?). A labelled vertex with ``partition``
    (:meth:`~.hybrid.HybridIntegrator.sample_component`), else the mixture phase; the ground's cosine."""
    med = integ.medium
    _, sig_s, sc = med.scattering(x, 0.0, vol)
    if partition:
        wn, cos, weight, cloud = integ.sample_component(x, d, sig_s, sc, sampler, vol, directed=False)
        seen_cloud = seen_cloud | cloud
        beta[vol] *= w_null * weight / dr.mean(sig_t)
    else:
        wn, cos, pdf = med.sample_phase(d, sig_s, sc, sampler, vol)
        val, _, _ = med.scattering(x, cos, vol)
        beta[vol] *= w_null * val / (dr.mean(sig_t) * pdf)
    if med.has_ground:
        wn, beta = med.bounce(wn, beta, w_null, surf, sampler)
    return wn, beta, seen_cloud


LT_BATCHES = 8
"""Photon batches per pass: their spread is the light-traced image's variance."""


def near_distance(eye, lo, hi) -> float:
    """The hybrid's split distance D, km: half the distance from the eye to the box [lo, hi] (the cloud's, or
    without a cloud the point lights').

    A light-traced vertex at distance r from the eye weighs 1/r², whose second moment over the air near
    the eye, ∫ r⁻⁴ r² dr, diverges: the paths whose first vertex from the eye lies within D are the path
    tracer's (there, 1/r² does not appear). Any D ≥ 0 gives an unbiased hybrid; this one keeps the air
    in front of the cloud on the photons' side and the eye's neighbourhood on the camera's."""
    eye, lo, hi = (np.asarray(v, dtype=np.float64) for v in (eye, lo, hi))
    return 0.5 * float(np.linalg.norm(np.maximum(np.maximum(lo - eye, eye - hi), 0.0)))


def light_traced_batches(integ, camera: CameraSpec, width: int, height: int, spp: int, seed: int, *,
                         max_depth: int = -1, photons_per_sample: float = 1.0, windows=None) -> list[np.ndarray]:
    """A hybrid pass's light-traced images (H, W, 3; W km⁻² sr⁻¹): ``photons_per_sample`` · ``spp`` · W · H
    photons (under ``windows``, :func:`trace_photons`) in :data:`LT_BATCHES` independent batches, whose
    spread is their variance (:func:`add_batches` adds them to the path tracer's moments)."""
    splat = PinholeSplat(camera, width, height)
    n = max(1, int(round(photons_per_sample * spp * width * height)) // LT_BATCHES)
    return [trace_photons(integ, splat, n, seed * LT_BATCHES + b + 1, max_depth=max_depth, partition=True,
                          near=integ.near, windows=windows) for b in range(LT_BATCHES)]


def add_batches(m1: np.ndarray, m2: np.ndarray, spp: int, imgs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample moments (m1, m2 of ``spp`` samples) plus the mean of independent batch images ``imgs``
    (each (H, W, 3)), whose spread is their variance: (mean, m2) with m2 = mean² + spp (Var_m1 / spp +
    Var_batches), as the merge of passes reads it."""
    imgs = np.stack(imgs)
    extra = imgs.mean(axis=0)
    var_extra = imgs.var(axis=0, ddof=1) / len(imgs)
    m1 = np.asarray(m1, dtype=np.float64)
    var_pt = np.maximum(np.asarray(m2, dtype=np.float64) - m1 * m1, 0.0) / spp
    mean = m1 + extra
    return mean, mean * mean + spp * (var_pt + var_extra)
