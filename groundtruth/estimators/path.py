"""The path tracer every equiangular estimator runs: a camera path through the medium, one estimate per segment.

Along the camera ray, and from every vertex along a direction of its own, the estimator (a subclass's
:meth:`PathTracer._estimate`) adds single scattering from the lights; the path continues from a real
collision found by delta tracking (:meth:`~groundtruth.estimators.shared.Medium.collide`), its direction
drawn from the mixture phase, or from the ground by cosine sampling. :meth:`PathTracer._vertex_directions`
draws both directions at a vertex: here they are one, a subclass may draw the next event's from another
density (:mod:`.directed`) so that its weight never enters the path's throughput.
Russian roulette after ``rr_depth`` vertices. ``max_depth`` means what it means for Mitsuba's ``volpath``:
2 is single scattering, −1 unbounded. In a bounded atmosphere (paper Fig. 6e,f; :mod:`scene.atmosphere`)
every segment ends at the ground or where it leaves the air box, and the camera sees the sky through the air.
"""

from __future__ import annotations

import time

import drjit as dr
import mitsuba as mi
import numpy as np

from scene import Storm
from scene.camera import CameraSpec

from ..volume import CloudVolume
from .light_tracing import TRACK_SAMPLES
from .shared import RR_MAX_SURVIVAL, TR_ROULETTE, Medium, PointLights, roulette


class PathTracer(mi.SamplingIntegrator):
    """The shared walk of the equiangular integrators; subclasses define :meth:`_estimate`.

    Properties: ``max_depth`` (2), ``rr_depth`` (5), ``rr_max`` (the survival cap,
    :data:`~.shared.RR_MAX_SURVIVAL`); the lights' selection ``light_defensive`` (0.5),
    ``light_table`` (0), ``n_theta`` (16), ``theta_floor`` (0.01) (:class:`~.shared.PointLights`); the
    tabulated free flight's ``bin_cells`` (1) and the ratio tracker's roulette ``tr_roulette``
    (:data:`~.shared.TR_ROULETTE`) (:class:`~.shared.Medium`); the light tracer's ``eye_lobe`` (false; true:
    :func:`.light_tracing._connect_via_lobe`, measured and not adopted: docs/multiple-scattering.md) and its
    ``track_samples`` (:data:`.light_tracing.TRACK_SAMPLES`; :func:`.light_tracing._connect_along`). Call
    :meth:`configure` before rendering."""

    sampling = ""
    """The ``sampling`` name the integrator is chosen by (:data:`groundtruth.equiangular.ESTIMATORS`)."""

    def __init__(self, props=None):
        props = props if props is not None else mi.Properties()
        mi.SamplingIntegrator.__init__(self, props)
        self.max_depth = int(props.get("max_depth", 2))
        self.rr_depth = int(props.get("rr_depth", 5))
        self.rr_max = float(props.get("rr_max", RR_MAX_SURVIVAL))
        if not 0.0 < self.rr_max < 1.0:
            raise ValueError(f"rr_max = {self.rr_max}: must be in (0, 1)")
        self.bin_cells = float(props.get("bin_cells", 1.0))
        self.tr_roulette = float(props.get("tr_roulette", TR_ROULETTE))
        self.eye_lobe = bool(props.get("eye_lobe", False))
        self.track_samples = int(props.get("track_samples", TRACK_SAMPLES))
        if self.track_samples < 0:
            raise ValueError(f"track_samples = {self.track_samples}: must be 0 or more")
        self.light_defensive = float(props.get("light_defensive", 0.5))
        self.n_theta = int(props.get("n_theta", 16))
        self.light_table = int(props.get("light_table", 0))
        self.theta_floor = float(props.get("theta_floor", 0.01))

    def configure(self, storm: Storm, volume: CloudVolume | None, lights_pos=None, lights_power=None):
        """Bind the storm's medium (``volume`` None: no cloud) and its point sources, or the lights given."""
        self.medium = Medium(storm, volume, self.bin_cells, self.tr_roulette)
        self.lights = PointLights(storm.sources.position if lights_pos is None else lights_pos,
                                  storm.sources.intensity if lights_power is None else lights_power, self.medium,
                                  defensive=self.light_defensive, n_theta=self.n_theta, table=self.light_table,
                                  theta_floor=self.theta_floor)
        return self

    def add_photons(self, camera: CameraSpec, width: int, height: int, spp: int, seed: int, m1, m2, *,
                    photons_per_sample: float, vpl_photons: int, parts: dict | None = None):
        """A pass's moments (m1, m2 of ``spp`` samples per pixel of ``camera`` at width × height, (H, W, 3))
        plus those of the parts this estimator traces from the lights (:meth:`photon_parts`), each part's
        variance its batches' spread (:func:`.light_tracing.add_batches`). ``parts``, if given, receives
        name → (the part's image (H, W, 3), its seconds)."""
        from .light_tracing import add_batches
        t = time.perf_counter()
        for name, batches in self.photon_parts(camera, width, height, spp, seed,
                                               photons_per_sample=photons_per_sample, vpl_photons=vpl_photons):
            if parts is not None:
                parts[name] = (np.mean(batches, axis=0), time.perf_counter() - t)
            m1, m2 = add_batches(m1, m2, spp, batches)
            t = time.perf_counter()
        return m1, m2

    pilot_seconds = 0.0
    """What the pilot before the first pass took, s (:meth:`prepare`; set by whoever runs it)."""

    def pilot_spp(self) -> int:
        """Samples per pixel of the pilot image :meth:`prepare` needs; 0: none (here)."""
        return 0

    def prepare(self, path_traced: np.ndarray, camera: CameraSpec, width: int, height: int, seed: int) -> None:
        """Learn what this estimator needs before its first pass from its pilot image ``path_traced`` (H, W, 3,
        W km⁻² sr⁻¹; :meth:`pilot_spp`) of ``camera`` at width × height, seeded by ``seed``: nothing here."""

    def photon_parts(self, camera: CameraSpec, width: int, height: int, spp: int, seed: int, *,
                     photons_per_sample: float, vpl_photons: int):
        """(name, independent batch images (H, W, 3), W km⁻² sr⁻¹) of each part of a pass traced from the
        lights, each computed when the iteration reaches it (:mod:`.hybrid`, :mod:`.vpl`): none here."""
        return iter(())

    def _estimate(self, o, d, sampler, active, tg, te):
        """Single scattering along o + t d up to the ground (tg) or the air box (te), W km⁻² sr⁻¹."""
        raise NotImplementedError

    def _vertex_directions(self, x, d, sig_s, sc, sampler, active):
        """At the volume vertex x reached along d: (the path's next direction ω, its weight σ_s p / pdf, the
        next event's direction ω', its weight) per channel, km⁻¹. Here both are one draw of the mixture phase."""
        w, cos, pdf = self.medium.sample_phase(d, sig_s, sc, sampler, active)
        val, _, _ = self.medium.scattering(x, cos, active)
        weight = dr.select(active, val / pdf, 0.0)
        return w, weight, w, weight

    def _begin(self, ray, sampler, active):
        """(o, d, L, still active, the vertex limit): the camera ray and, in a bounded atmosphere, the sky
        seen through the air (order 0; at later vertices the sky is a next event)."""
        o = mi.Point3f(ray.o)
        d = mi.Vector3f(ray.d)
        L = mi.Color3f(0.0)
        act = mi.Bool(active)
        if self.medium.has_sky:
            L += mi.Color3f(self.medium.sky) * self.medium.transmittance(o, d, mi.Float(dr.inf), sampler, act)
        # another scattering vertex (order depth + 2) is allowed while depth + 3 ≤ max_depth
        limit = mi.UInt32(2**31 if self.max_depth < 0 else self.max_depth)
        return o, d, L, act, limit

    def _next_vertex(self, o, d, sampler, active):
        """The walk's next vertex x = o + t d before the ground or the air box's end: (t, the null-collision
        weight, on the ground, still active, x, the weight's factor w_null / σ̄_t at x in km, σ_s and the
        scattering coefficients' parts at x)."""
        med = self.medium
        t, w_null, surf, act = med.next_vertex(o, d, sampler, active, med.ground_t(o, d), med.air_exit(o, d))
        x = o + t * d
        f = w_null / dr.mean(med.extinction(o, d, t, x, act))
        _, sig_s, sc = med.scattering(x, 0.0, act)
        return t, w_null, surf, act, x, f, sig_s, sc

    @dr.syntax
    def sample(self, scene, sampler, ray, medium=None, active=True):
        o, d, L, act, limit = self._begin(ray, sampler, active)
        L[act] += self._estimate(o, d, sampler, act, self.medium.ground_t(o, d), self.medium.air_exit(o, d))
        beta = mi.Color3f(1.0)
        depth = mi.UInt32(0)
        while act:
            act &= depth + 3 <= limit
            t, w_null, surf, act, x, f, sig_s, sc = self._next_vertex(o, d, sampler, act)
            wn, weight, we, weight_e = self._vertex_directions(x, d, sig_s, sc, sampler, act & ~surf)
            beta_e = beta * f * weight_e
            beta[act & ~surf] *= f * weight
            if dr.hint(self.medium.has_ground, mode="scalar"):
                x = self.medium.onto_ground(x, surf)
                wn, beta = self.medium.bounce(wn, beta, w_null, surf, sampler)
                we[surf] = wn
                beta_e[surf] = beta
            ev = act & dr.any(beta_e > 0.0)  # a direction left out (directed.SIN_ALPHA_MIN) has no estimate
            L[ev] += beta_e * self._estimate(x, we, sampler, ev, self.medium.ground_t(x, we),
                                             self.medium.air_exit(x, we))
            o[act] = x
            d[act] = wn
            depth[act] += 1
            beta, act = roulette(beta, depth, act, sampler, self.rr_depth, self.rr_max)
        return mi.Spectrum(L), mi.Bool(True), []

    def aov_names(self):
        return []

    def to_string(self):
        n = self.lights.n if hasattr(self, "lights") else 0
        return f"{type(self).__name__}[sampling={self.sampling}, max_depth={self.max_depth}, lights={n}]"
