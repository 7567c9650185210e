"""The low-variance reference: a Mitsuba scene rendered by one of the equiangular estimators.

Next-event estimation toward the point lights in participating media with equiangular sampling (Kulla &
Fajardo, "Importance Sampling Techniques for Path Tracing in Participating Media", EGSR 2012), its
extensions, and a light tracer for the paths through the cloud; one module each under
:mod:`groundtruth.estimators`, chosen by ``sampling`` (:data:`ESTIMATORS`). All of them see the medium stock
``volpath`` sees (the same cloud grid, :func:`groundtruth.volume.converged_cloud`) and are unbiased.

Validation (tests/groundtruth): the quadrature of the paper's Eq. 2 in air (isotropic, Rayleigh, HG); each
strategy alone and the first estimator against the default mixture through cloud and air; per pixel
against a line-integral oracle through the cloud and against stock ``volpath`` at depths 2, 3 and −1 (slow
tests); the sun's quadrature and ``volpath`` through cloud and ground in a bounded atmosphere; the hybrid
and the vpl estimator against the product path tracer.
"""

from __future__ import annotations

import time

import mitsuba as mi
import numpy as np

from scene import Storm

from .estimators.directed import DirectedIntegrator
from .estimators.hybrid import HybridIntegrator
from .estimators.kulla import KullaIntegrator
from .estimators.path import PathTracer
from .estimators.product import ProductIntegrator
from .estimators.vpl import VplIntegrator
from .volume import CloudVolume

ESTIMATORS = {cls.sampling: cls for cls in (ProductIntegrator, DirectedIntegrator, HybridIntegrator, VplIntegrator,
                                                  KullaIntegrator)}
"""``sampling`` → the integrator class of that estimator."""


def make_integrator(props=None) -> PathTracer:
    """The integrator of ``props["sampling"]`` (default 'product'), built from the same properties."""
    props = props if props is not None else mi.Properties()
    sampling = str(props.get("sampling", "product"))
    if sampling not in ESTIMATORS:
        raise ValueError(f"sampling = {sampling!r}: must be one of {', '.join(ESTIMATORS)}")
    return ESTIMATORS[sampling](props)


def scene_options(storm: Storm, volume: CloudVolume | None, sampling: str, *, eye=None, lights_pos=None) -> dict:
    """The properties the estimator ``sampling`` takes from the scene: the split distance D (``near``, km;
    :func:`~.estimators.light_tracing.near_distance`) of those that trace photons from the lights, half the
    distance from the eye (``eye``, default the storm's camera) to the cloud's box, or without a cloud to the
    box of the point lights (``lights_pos``, default the storm's sources)."""
    from .estimators.light_tracing import near_distance
    if not issubclass(ESTIMATORS.get(sampling, PathTracer), HybridIntegrator):
        return {}
    eye = storm.scene.camera.position if eye is None else eye
    if volume is not None:
        return {"near": near_distance(eye, volume.lo, volume.hi)}
    pos = np.asarray(storm.sources.position if lights_pos is None else lights_pos, dtype=np.float64).reshape(-1, 3)
    return {"near": near_distance(eye, pos.min(axis=0), pos.max(axis=0)) if len(pos) else 0.0}


def equiangular_scene(storm: Storm, volume: CloudVolume | None, *, scattering: str = "single", width: int,
                      height: int, spp: int, seed: int = 0, max_depth: int | None = None,
                      lights_pos=None, lights_power=None, camera=None,
                      sampling: str = "product", options: dict | None = None) -> tuple["mi.Scene", tuple]:
    """A Mitsuba scene holding only the sensor, rendered by the estimator ``sampling`` (:data:`ESTIMATORS`;
    ``options``: its properties) wrapped in :class:`~groundtruth.moments.ChannelMoments`.

    Returns (scene, keep-alive): the second item holds the Python integrator objects, which must outlive
    every render of the scene. An estimator that learns from a pilot (:meth:`~.estimators.path.PathTracer.prepare`)
    has learned.
    """
    from .mitsuba_scene import SCATTERING, scene_dict
    from .moments import ChannelMoments

    depth = SCATTERING[scattering] if max_depth is None else max_depth
    props = mi.Properties()
    props["max_depth"] = depth
    props["sampling"] = sampling
    for k, v in (options or {}).items():
        props[k] = v
    integ = make_integrator(props).configure(storm, volume, lights_pos, lights_power)
    cam = camera or storm.scene.camera
    d = scene_dict(cam, storm.air, _NoLights(), width=width, height=height, spp=spp, seed=seed)
    wrapper_props = mi.Properties()
    wrapper_props["nested"] = integ
    d["integrator"] = ChannelMoments(wrapper_props)
    d.pop("air")
    d["sensor"].pop("medium")
    scene = mi.load_dict(d)
    if integ.pilot_spp():
        from .estimators.weight_window import seed_of_pilot
        from .mitsuba_scene import render_moments
        t0 = time.perf_counter()
        integ.prepare(render_moments(scene, integ.pilot_spp(), seed_of_pilot(seed, 0))[0], cam, width, height, seed)
        integ.pilot_seconds = time.perf_counter() - t0
    return scene, (integ, d["integrator"])


class _NoLights:
    """No Mitsuba emitters: the integrator holds the point lights itself."""
    position = np.zeros((0, 3))
    intensity = np.zeros((0, 3))
