"""The cloud-light pass: the light each leaf metaball sends toward the eye (paper §4.2, Eqs. 9–12).

For each point source k the octree cut of Eq. (12) lists the metaballs used for it, the transmittance kernel
gives the optical depth τ_kj to each (Eq. 10), and

    I_kj(λ) = I_k(λ) exp(−τ_kj − σ_t,air(λ) r_kj) / r_kj²,                      # Eq. (9)
    S_j(λ) = ω_c(λ) Σ_k I_kj(λ) p_HG(cos θ_kj),    W km⁻² sr⁻¹

(:func:`fastpath.paper.cloud_light.light_cloud`). Beyond the paper S_j also takes the sun's and the sky's light
(:mod:`.sun_sky`) and the cloud's own multiple scattering (:mod:`.diffusion`). The cuts and optical depths do
not depend on the eye: with ``reuse_lighting`` they are kept across frames. With impostors (§4.3) the frame's
view plan is made first, so that only the leaves it draws or re-renders are gathered.
"""

from __future__ import annotations

import time

import numpy as np

from scene.settings import TransportSettings

from fastpath.paper.cloud_light import light_cloud
from fastpath.beyond.sky import has_sky_pass
from .cloud import kernel, octree
from .diffusion import diffusion_term
from .frame import FrameContext
from .sun_sky import sun_sky_term
from .table import buildup


class CloudLightPass:
    """``fc.tree``, ``fc.kernel``, ``fc.light`` and ``fc.source_term`` (S_j per leaf) of a storm with a cloud;
    times ``octree``, ``volume``, ``cloud_*`` (lod, transmittance, gather, sun_sky, diffusion)."""

    name = "cloud_light"

    def applies(self, fc: FrameContext) -> bool:
        return fc.has_cloud

    def run(self, fc: FrameContext) -> None:
        storm, times, oct = fc.storm, fc.times, fc.octaves
        fc.tree, times["octree"] = octree(fc.cache, storm)
        fc.kernel, times["volume"] = kernel(fc.cache, storm, fc.fs.transmittance)
        # the air's buildup on the cloud's light: with the transport glow and the diffusion (which takes the
        # light the air scatters into the cloud out of the glow's higher orders)
        bup = None
        if fc.diffusion is not None and fc.diffusion.air_buildup and isinstance(fc.glow_ms, TransportSettings):
            bup, times["buildup"] = buildup(fc.cache, storm, fc.spacing, fc.glow_ms)
        fc.lighting_key = (storm.physical_hash, fc.fs.transmittance, fc.epsilon, oct.key() if oct else None,
                           bup is not None)
        transport = fc.cache.peek("transport", fc.lighting_key) if fc.reuse_lighting else None
        if fc.impostors is not None:
            t0 = time.perf_counter()
            fc.plan = fc.impostors.prepare(fc.tree, fc.cam, fc.width, fc.height, fc.lighting_key)
            times["impostor_select"] = time.perf_counter() - t0
        fc.light = light_cloud(fc.tree, storm, fc.kernel, fc.eye, fc.epsilon, transport,
                               fc.plan.needed if fc.plan is not None else None, oct, bup)
        if fc.reuse_lighting and transport is None:
            fc.cache.put("transport", fc.lighting_key, fc.light.transport)
        for k, v in fc.light.times.items():
            times[f"cloud_{k}"] = v
        fc.source_term = self._more_light(fc, fc.light.source_term)
        cuts = fc.light.cut_sizes
        fc.info.update(transmittance=fc.fs.transmittance, epsilon=fc.epsilon, lod=bool(fc.fs.lod and fc.fs.epsilon > 0),
                       metaballs=len(fc.tree.leaves), octree_levels=fc.tree.depth + 1, cut_total=int(sum(cuts)),
                       cut_mean=float(np.mean(cuts)) if cuts else 0.0, cloud=vars(fc.fs.kernels).copy())

    @staticmethod
    def _more_light(fc: FrameContext, S: np.ndarray) -> np.ndarray:
        """S_j plus the sun's and the sky's light and the diffusion's S_j^ms, where the scene has them."""
        times = fc.times
        if has_sky_pass(fc.storm):
            t0 = time.perf_counter()
            S = S + sun_sky_term(fc.cache, fc.storm, fc.tree, fc.eye, fc.octaves, fc.sky_ms, times)
            times["cloud_sun_sky"] = time.perf_counter() - t0 - times.get("air_light", 0.0)
        if fc.diffusion is not None:
            t0 = time.perf_counter()
            s_ms, fc.diffusion_solution, record = diffusion_term(fc, fc.light.transport)
            if fc.eye_emission:
                S = S + s_ms
            times["cloud_diffusion"] = time.perf_counter() - t0
            fc.info["cloud_diffusion_solve"] = record
        return S
