"""The sky pass: the sun's and the sky's light scattered by the air and the sky seen through it
(:mod:`fastpath.beyond.sky`, beyond the paper: Fig. 6e,f's sunset), radiance W km⁻² sr⁻¹.

With a cloud the view pass draws it split at the cloud's mean extinction depth, as the glow is
(:func:`split_sky_glow`), and this pass only files the layer; without a cloud it draws it whole and adds it to
``view``. Its inputs, which depend on the storm's physics only, are cached: the sky's table and the sun's
shadow map (:func:`sky_inputs`) and, with the sky's multiple scattering, the sunlight's higher orders in the
air (:func:`sun_ms`).
"""

from __future__ import annotations

import time

from scene import Storm

from fastpath.beyond.sky import has_sky_pass, render_sky
from .cache import PrecomputeCache
from .frame import FrameContext


def sky_inputs(cache: PrecomputeCache, storm: Storm, times: dict | None = None):
    """(:class:`fastpath.beyond.sky_light.SkyTable`, :class:`fastpath.beyond.sun_shadow.SunShadowMap` or None) of the sky
    pass, made once per storm's physics (the shadow map with a sun and a cloud; ``times["sky_tables"]``: the
    seconds it took, next to nothing when cached)."""
    from fastpath.beyond.sky_light import sky_table
    from fastpath.beyond.sun_shadow import sun_shadow_map

    def build():
        shadow = sun_shadow_map(storm) if storm.scene.sun.enabled and storm.n_metaballs else None
        return sky_table(storm), shadow

    t0 = time.perf_counter()
    value, _ = cache.get("sky_inputs", storm.physical_hash, build)
    if times is not None:
        times["sky_tables"] = time.perf_counter() - t0
    return value


def sun_ms(cache: PrecomputeCache, storm: Storm):
    """The sunlight's higher orders in the air (:func:`fastpath.beyond.sky_transport.sun_source`, cached per storm's
    physics) and its precompute time in seconds."""
    from fastpath.beyond.sky_transport import sun_source
    return cache.get("sun_ms", storm.physical_hash, lambda: sun_source(storm))


def sky_sun_ms(fc: FrameContext):
    """The sky pass's ``sun_ms``: the sunlight's and the skylight's higher orders in the air with the sky's
    multiple scattering (``times["sky_ms_table"]``), else None."""
    if not (fc.sky_ms and has_sky_pass(fc.storm)):
        return None
    value, fc.times["sky_ms_table"] = sun_ms(fc.cache, fc.storm)
    return value


def split_sky_glow(fc: FrameContext, glow_only):
    """The view pass's glow callable with the sky pass added, split at the cloud like the glow: the sunlit air
    between the eye and the cloud arrives whole (``fc.split_sky``, ``times["sky"]``)."""
    ms, (table, shadow) = sky_sun_ms(fc), sky_inputs(fc.cache, fc.storm, fc.times)

    def glow(cloud_tex):
        t1 = time.perf_counter()
        fc.split_sky = render_sky(fc.gl, fc.storm, fc.cam, fc.width, fc.height, sun_ms=ms, cloud=cloud_tex,
                                  table=table, shadow=shadow)
        fc.gl.finish()
        fc.times["sky"] = time.perf_counter() - t1
        return fc.split_sky if glow_only is None else glow_only(cloud_tex) + fc.split_sky
    return glow


class SkyPass:
    """The ``sky`` layer: filed from the view pass's split with a cloud, else drawn whole into ``view``."""

    name = "sky"

    def applies(self, fc: FrameContext) -> bool:
        return has_sky_pass(fc.storm)

    def run(self, fc: FrameContext) -> None:
        if fc.has_cloud:
            fc.layers["sky"] = fc.split_sky  # in the view already
            return
        ms, (table, shadow) = sky_sun_ms(fc), sky_inputs(fc.cache, fc.storm, fc.times)
        t0 = time.perf_counter()
        fc.layers["sky"] = render_sky(fc.gl, fc.storm, fc.cam, fc.width, fc.height, sun_ms=ms, table=table,
                                      shadow=shadow)
        fc.layers["view"] = fc.layers["view"] + fc.layers["sky"]
        fc.gl.finish()
        fc.times["sky"] = time.perf_counter() - t0
