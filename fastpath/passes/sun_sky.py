"""The sun's and the sky's light on the cloud's leaves (beyond the paper; :mod:`fastpath.beyond.sunlight`,
:mod:`fastpath.beyond.air_light`): a directional light is a point source at infinity, so Eq. (9) applies with
parallel rays,

    S_j^sun(λ) = ω_c(λ) E_s(c_j, λ) e^{−τ_s,j} p_HG(−ω_s · e_j),   W km⁻² sr⁻¹     # Eq. (9), parallel light

τ_s,j the cloud's optical depth from leaf j toward the sun (Eq. 10); the sky's light arrives with the zenith's
transmittance. With the sky's multiple scattering the sky's term gives way to the sunlit air's light (six
parallel lights along the axes: a higher order of the sun). The optical depths do not depend on the eye and
are cached per physical scene.
"""

from __future__ import annotations

import time

import numpy as np

from scene import Storm

from fastpath.beyond.air_light import air_light as make_air_light, air_light_depths, air_light_term
from fastpath.beyond.sky import has_sky_pass
from fastpath.paper.octree import Octree
from fastpath.beyond.sunlight import sun_sky_depths, sun_sky_source_term
from .cache import PrecomputeCache
from .cloud import kernel
from .sky import sky_inputs, sun_ms


def sun_sky_tau(cache: PrecomputeCache, storm: Storm, tree: Octree) -> np.ndarray:
    """(2, M) optical depths of every leaf toward the sun and straight up (Eq. 10), cached per physical scene
    and march settings."""
    k = storm.scene.fastpath.kernels

    def build() -> np.ndarray:
        march, _ = kernel(cache, storm, "raymarch")
        return sun_sky_depths(storm, tree.leaves.centres, march.optical_depth_pairs)

    return cache.get("sun_tau", (storm.physical_hash, k.volume_oversample, k.march_step), build)[0]


def air_light(cache: PrecomputeCache, storm: Storm, tree: Octree, sky_ms: bool, times: dict):
    """(:class:`fastpath.beyond.air_light.AirLight`, (6, M) optical depths of the leaves along its axes), cached per
    physical scene (``times["air_light"]``: the seconds when it was made); None without ``sky_ms``."""
    if not sky_ms:
        return None

    def build():
        ms = sun_ms(cache, storm)[0] if has_sky_pass(storm) else None
        march, _ = kernel(cache, storm, "raymarch")
        table, shadow = sky_inputs(cache, storm)
        return (make_air_light(storm, ms, table=table, shadow=shadow),
                air_light_depths(storm, tree.leaves.centres, march.optical_depth_pairs))

    hit = cache.has("air_light", storm.physical_hash)
    t0 = time.perf_counter()
    value, _ = cache.get("air_light", storm.physical_hash, build)
    if not hit:
        times["air_light"] = time.perf_counter() - t0
    return value


def sun_sky_term(cache: PrecomputeCache, storm: Storm, tree: Octree, eye: np.ndarray, octaves=None,
                 sky_ms: bool = False, times: dict | None = None) -> np.ndarray:
    """(M, 3) S_j of the sun and the sky per leaf toward ``eye`` (:mod:`fastpath.beyond.sunlight`); with ``sky_ms``,
    the sky's S_j^sky gives way to the sunlit air's light (:mod:`fastpath.beyond.air_light`)."""
    centres = tree.leaves.centres
    air = air_light(cache, storm, tree, sky_ms, times if times is not None else {})
    S = sun_sky_source_term(storm, centres, eye, sun_sky_tau(cache, storm, tree), octaves, sky=air is None)
    if air is not None:
        S = S + air_light_term(storm, centres, eye, air[1], air[0], octaves)
    return S
