"""The view pass: what the eye sees of the cloud and the air, radiance W km⁻² sr⁻¹ (paper §4.1–4.3).

Without a cloud ``view`` is the glow alone: the table looked up per pixel and source (Eqs. 6–7,
:mod:`fastpath.paper.glow`), ending where the pixel's ray leaves a bounded atmosphere or meets the ground. With
one, the billboards of the leaf metaballs are drawn back to front with their S_j (:mod:`fastpath.paper.cloud_view`)
and the glow is split per pixel at the cloud's mean extinction depth: the air in front arrives whole, the air
behind is attenuated by the cloud. Beyond the paper each source's glow is scaled by the cloud's transmittance
between it and the eye; with the cloud's diffusion the glow keeps only the light the cloud does not capture
(through its shadow from each source, the higher orders on a coarse pass) and the virtual sources of the
light leaving the cloud are added on the coarse pass; the sky pass is split like the glow (:mod:`.sky`). With
impostors (§4.3) the plan's nodes are drawn as textured squares among the remaining billboards.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from scene.atmosphere import air_box
from scene.settings import TransportSettings

from fastpath.paper.cloud_view import render_view
from fastpath.paper.glow import (HIGHER_ORDER_SHADOW_MIN_WIDTH, HIGHER_ORDER_SHADOW_SCALE, SHADOW_MIN_WIDTH, SHADOW_SCALE,
                    ShadowedGlow, coarse_scale, coarse_size, render_glow, render_glow_frame, render_glow_sun)
from fastpath.beyond.sky import has_sky_pass
from fastpath.beyond.source_shadow import diffuse_shadow_maps
from .cloud import eye_tau
from .frame import FrameContext, ground_end
from .sky import split_sky_glow
from .table import buildup, glow_table, rest_table


def glow_alone(fc: FrameContext, table) -> np.ndarray:
    """(H, W, 3) the glow of every source with no cloud in the way (the table's or the whole-ray model's)."""
    src, sc = fc.storm.sources, fc.storm.scene
    if fc.fs.glow == "sun2005":
        return render_glow_sun(fc.gl, table, fc.cam, src.position, src.intensity, fc.width, fc.height)
    return render_glow(fc.gl, table, fc.cam, src.position, src.intensity, fc.width, fc.height, air_box=air_box(sc),
                       ground=ground_end(sc))


class GlowPlan(NamedTuple):
    """The passes of the split glow (:func:`fastpath.paper.glow.render_glow_frame`)."""

    fine: list
    """(table, sources, intensities, shadow) drawn at full resolution."""
    coarse: list
    """(table, sources, intensities, shadow, normals) drawn at 1/``scale`` and upsampled."""
    scale: int
    table: object
    """The table of the fine pass (the single scattering's under the diffusion's direct shadow)."""
    n_virtual: int
    """The diffusion's virtual sources among the coarse passes."""


def glow_plan(fc: FrameContext, src_vis: np.ndarray) -> GlowPlan:
    """The split glow's passes: each source's glow times its visibility ``src_vis`` from the eye, or, with the
    diffusion's air sources, :func:`_diffusion_glow`."""
    src = fc.storm.sources
    if fc.diffusion is not None and fc.air_sources:
        return _diffusion_glow(fc, src_vis)
    return GlowPlan([(fc.table, src.position, src.intensity * src_vis[:, None], None)], [], 1, fc.table, 0)


def _diffusion_glow(fc: FrameContext, src_vis: np.ndarray) -> GlowPlan:
    """The air takes each source's light that the cloud does not capture, and the light the cloud sends out
    (its virtual sources, outside the cloud: no visibility of their own, the split takes the cloud in front)."""
    d, dsol, src, w = fc.diffusion, fc.diffusion_solution, fc.storm.sources, fc.width
    table = full = fc.table
    rest = src_vis * (1.0 - dsol.captured / (4 * np.pi))
    scale = coarse_scale(w, d.air_glow_scale)  # the coarse pass's factor
    coarse = []
    if d.direct_shadow and len(src.position):
        # the glow's single scattering takes the cloud's shadow from each source, per pixel
        # (fastpath.beyond.source_shadow); its higher orders, smooth, the factor and a coarse pass
        single, fc.times["table_single"] = glow_table(fc.cache, fc.storm, fc.spacing, None)
        shadow = ShadowedGlow(dsol.shadow_maps, coarse_scale(w, SHADOW_SCALE, SHADOW_MIN_WIDTH))
        r_tab = rest_table(fc.cache, full, single)
        r_int, r_shadow = src.intensity * rest[:, None], None
        if d.higher_orders == "diffuse-shadow" and isinstance(fc.glow_ms, TransportSettings):
            # the higher orders take the cloud's shadow spread over where their light came from
            if dsol.diffuse_maps is None:
                bup, _ = buildup(fc.cache, fc.storm, fc.spacing, fc.glow_ms)
                dsol.diffuse_maps = diffuse_shadow_maps(dsol.shadow_maps, float(bup.emission_cos[1]))
            # (its V̄, smoother than the single scattering's, coarser on the coarse pass's pixels)
            cw = coarse_size(w, fc.height, scale)[0]
            r_shadow = ShadowedGlow(dsol.diffuse_maps, coarse_scale(cw, HIGHER_ORDER_SHADOW_SCALE,
                                                                    HIGHER_ORDER_SHADOW_MIN_WIDTH))
            r_int = src.intensity
        coarse.append((r_tab, src.position, r_int, r_shadow, None))
        table, fine = single, (single, src.position, src.intensity, shadow)
    else:
        fine = (table, src.position, src.intensity * rest[:, None], None)
    v_pos, v_int, v_normal = dsol.virtual
    if d.air_profile == "isotropic":
        v_normal = None
    fc.info["air_sources"] = len(v_pos)
    if len(v_pos):
        coarse.append((full, v_pos, v_int, None, v_normal))
    return GlowPlan([fine], coarse, scale, table, len(v_pos))


def _split_glow(fc: FrameContext, plan: GlowPlan):
    """The glow callable of the view pass: ``glow(cloud_textures) -> (H, W, 3)``, split per pixel at the cloud's
    mean depth; smooth light (the higher orders, the virtual sources) on coarse passes, upsampled on the GPU."""
    sc = fc.storm.scene

    def glow(cloud_tex):
        return render_glow_frame(fc.gl, plan.fine, plan.coarse, fc.cam, fc.width, fc.height, cloud_tex, plan.scale,
                                 air_box=air_box(sc), ground=ground_end(sc))
    return glow


def _billboards(fc: FrameContext, glow) -> tuple[np.ndarray, np.ndarray, dict]:
    """render_view over every leaf, or with the impostors of the frame's plan among the direct leaves:
    (view, transmittance, {"cloud": billboards alone})."""
    leaves, kappa, sigma_air = fc.tree.leaves, fc.storm.cloud.kappa, fc.storm.air.sigma_t
    chord = fc.cache.chord_texture()
    cloud_only: dict = {}
    plan, imp = fc.plan, fc.impostors
    if plan is None:
        view, trans = render_view(fc.gl, fc.cam, fc.width, fc.height, leaves.centres, leaves.q, leaves.radius,
                                  fc.source_term, kappa, sigma_air, chord, glow=glow, layers=cloud_only)
        return view, trans, cloud_only
    t1 = time.perf_counter()
    imp.build(fc.cam, plan, leaves, fc.source_term, kappa, sigma_air, chord)
    fc.gl.finish()
    fc.times["impostor_build"] = time.perf_counter() - t1
    direct = plan.direct_leaves
    view, trans = render_view(fc.gl, fc.cam, fc.width, fc.height, leaves.centres[direct], leaves.q[direct],
                              leaves.radius, fc.source_term[direct], kappa, sigma_air, chord,
                              glow=glow, layers=cloud_only, impostors=(imp, *imp.instances(plan)))
    fc.info["impostors"] = vars(plan.stats)
    return view, trans, cloud_only


class ViewPass:
    """``view`` (and with ``extra_layers`` ``glow`` and ``cloud``), ``fc.cloud_transmittance``."""

    name = "view"

    def applies(self, fc: FrameContext) -> bool:
        return True

    def run(self, fc: FrameContext) -> None:
        if not fc.has_cloud:
            t0 = time.perf_counter()
            fc.layers["view"] = glow_alone(fc, fc.table)
            fc.gl.finish()
            fc.times["glow"] = time.perf_counter() - t0
            fc.cloud_transmittance = np.ones((fc.height, fc.width), dtype=np.float32)
            return
        self._cloud_view(fc)

    @staticmethod
    def _cloud_view(fc: FrameContext) -> None:
        times, src = fc.times, fc.storm.sources
        t0 = time.perf_counter()
        # the cloud between a source and the eye also stands between it and most of the air whose glow
        # the eye sees near the source's image: each source's glow is scaled by that transmittance
        src_vis = np.exp(-eye_tau(fc.storm, fc.kernel, fc.eye, src.position))
        fc.info["source_visibility_mean"] = float(src_vis.mean()) if len(src_vis) else 1.0
        plan = glow_plan(fc, src_vis)
        glow = _split_glow(fc, plan) if fc.fs.glow == "table" and len(src.position) + plan.n_virtual else None
        if has_sky_pass(fc.storm):
            glow = split_sky_glow(fc, glow)
        view, trans, cloud_only = _billboards(fc, glow)
        if fc.fs.glow == "sun2005":  # no per-source table segments: the whole glow lies behind the cloud
            sun = render_glow_sun(fc.gl, plan.table, fc.cam, src.position, src.intensity * src_vis[:, None],
                                  fc.width, fc.height)
            view = view + sun * trans[..., None]
        fc.gl.finish()
        times["view"] = time.perf_counter() - t0 - times.get("impostor_build", 0.0) - times.get("sky", 0.0)
        fc.layers["view"], fc.cloud_transmittance, fc.cloud = view, trans, cloud_only.get("cloud")
        if fc.extra_layers:
            fc.layers["glow"] = glow_alone(fc, plan.table)
            fc.layers["cloud"] = cloud_only["cloud"]
