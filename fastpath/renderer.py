"""The fast path's frame: the layers of a storm image and their timings.

Layers (radiance W km⁻² sr⁻¹ at 675/520/460 nm, (H, W, 3), row 0 at the top):

* ``view`` — the cloud's billboards back to front and the glow split per
  pixel at the cloud's mean extinction depth (paper §4.1–4.2,
  :mod:`fastpath.paper.cloud_view`), each source's glow scaled by the cloud's
  transmittance between it and the eye (beyond the paper, whose table ignores
  the cloud: a source inside the cloud lights little of the air outside);
  without a cloud it is the glow alone; with a ground, plus ``ground``. In
  a bounded atmosphere the glow ends where the pixel's ray leaves the air,
  and with a ground where it meets the ground (``air_box`` and ``ground`` of
  :class:`fastpath.paper.glow.GlowSplat`). This is what the Mitsuba reference sees.
* ``strokes`` — the channels (§3), each segment attenuated by the air and by
  the cloud between it and the eye.
* ``ground`` — with a ground (Fig. 7's terrain): its Lambertian radiance from
  the point sources (:mod:`fastpath.beyond.ground`), times the cloud's transmittance
  in front of it; included in ``view``.
* ``sky`` — with a sun or a sky (Fig. 6e,f's sunset): their light scattered by
  the air and the sky seen through it (:mod:`fastpath.beyond.sky`), split at the
  cloud's mean extinction depth as the glow is (the air beyond it and the sky
  times the cloud's transmittance); included in ``view``. The sun and
  the sky also light the metaballs (:mod:`fastpath.beyond.sunlight`).
* ``transmittance`` — the cloud's transmittance along each pixel ray (grey).
* with ``extra_layers``: ``glow`` (unattenuated) and ``cloud`` (billboards only).

The composite is ``view + strokes``. :class:`FastRenderer` makes them by running the passes of
:mod:`fastpath.passes` in order over one frame context, with one precompute cache for what a storm's frames
share.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import moderngl
import numpy as np

from scene import Storm
from scene.memory import check_frame
from scene.settings import DiffusionSettings, ImpostorSettings, OctaveSettings, TransportSettings

from fastpath.core.context import create_context, make_current
from fastpath.paper.glow_table import GlowTable
from fastpath.beyond.glow_transport import AirBuildup
from fastpath.paper.impostors import ImpostorCache, auto_texture_size
from fastpath.paper.octree import Octree
from .passes import FrameContext, Pass, PrecomputeCache, default_passes, ground_end
from .passes import cloud as _cloud, diffusion as _diffusion, sky as _sky, table as _table

__all__ = ["FastRenderer", "Frame", "ground_end"]


@dataclass
class Frame:
    """One rendered frame: its layers (the module's list), their composite, and what it took."""

    layers: dict[str, np.ndarray]
    """Named (H, W, 3) float32 radiance layers."""
    composite: np.ndarray
    """The final image."""
    times: dict[str, float] = field(default_factory=dict)
    """Seconds per stage (table, cloud_lod, cloud_transmittance, cloud_gather, view, strokes, ground, total; with
    impostors also impostor_select and impostor_build, which ``view`` then excludes)."""
    info: dict = field(default_factory=dict)
    """GL renderer, table and cloud settings: for the sidecar."""
    cloud: np.ndarray | None = None
    """(H, W, 3) the cloud's billboards (or impostors) alone, before the glow: a by-product of the view pass."""
    pass_times: dict[str, float] = field(default_factory=dict)
    """Seconds per pass run (:mod:`fastpath.passes`), in the order they ran."""


class FastRenderer:
    """Owns one GL context and one :class:`fastpath.passes.PrecomputeCache`; renders frames of storms by running
    its ``passes`` (:func:`fastpath.passes.default_passes`) in order."""

    def __init__(self, ctx: moderngl.Context | None = None, device: str = "auto"):
        self.ctx = ctx or create_context(device)
        self.cache = PrecomputeCache(self.ctx)
        self.passes: list[Pass] = default_passes()

    def release(self) -> None:
        """Free the cache's GL objects and drop its arrays; the next frame makes them again. The context stays:
        releasing an EGL context has broken the other contexts of the process (tests/fastpath/core/test_context.py)."""
        self.cache.release()

    def impostor_cache(self, settings: ImpostorSettings, cam, height: int) -> ImpostorCache:
        """A cache of impostor textures for an animation at this image height (pass it to every frame); its
        settings are usually the scene's ``fastpath.impostors``."""
        return ImpostorCache(self.ctx, settings, auto_texture_size(settings, cam, height))

    def table(self, storm: Storm, spacing: str = "auto", ms: OctaveSettings | TransportSettings | None = None
              ) -> tuple[GlowTable, float]:
        """The glow table (Eqs. 5–7; ``ms``: its multiple scattering) and its precompute time:
        :func:`fastpath.passes.table.glow_table`."""
        return _table.glow_table(self.cache, storm, spacing, ms)

    def buildup(self, storm: Storm, spacing: str, ms: TransportSettings) -> tuple[AirBuildup, float]:
        """The transport table's air buildup and its time: :func:`fastpath.passes.table.buildup`."""
        return _table.buildup(self.cache, storm, spacing, ms)

    def octree(self, storm: Storm) -> tuple[Octree, float]:
        """The storm's octree (cached by the cloud's spec) and its build time."""
        return _cloud.octree(self.cache, storm)

    def chord_texture(self) -> moderngl.Texture:
        """The metaballs' billboard texture (owned by the cache)."""
        return self.cache.chord_texture()

    def kernel(self, storm: Storm, name: str) -> tuple[object, float]:
        """The transmittance kernel ``name`` (Eq. 10) and its precompute time: :func:`fastpath.passes.cloud.kernel`."""
        return _cloud.kernel(self.cache, storm, name)

    def sky_inputs(self, storm: Storm, times: dict | None = None):
        """The sky pass's table and sun shadow map: :func:`fastpath.passes.sky.sky_inputs`."""
        return _sky.sky_inputs(self.cache, storm, times)

    def sun_ms(self, storm: Storm):
        """The sunlight's higher orders in the air and their time: :func:`fastpath.passes.sky.sun_ms`."""
        return _sky.sun_ms(self.cache, storm)

    def diffusion_grid(self, storm: Storm, settings: DiffusionSettings):
        """The cloud's diffusion grid: :func:`fastpath.passes.diffusion.diffusion_grid`."""
        return _diffusion.diffusion_grid(self.cache, storm, settings)

    def leaf_optics(self, storm: Storm, tree: Octree) -> tuple[np.ndarray, np.ndarray]:
        """σ_t (km⁻¹) and the chord's reach at every leaf: :func:`fastpath.passes.diffusion.leaf_optics`."""
        return _diffusion.leaf_optics(self.cache, storm, tree)

    def render(self, storm: Storm, width: int | None = None, height: int | None = None, *, camera=None,
               extra_layers: bool = False, reuse_lighting: bool = False,
               impostors: ImpostorCache | None = None) -> Frame:
        """One frame of ``storm`` under its scene's ``[fastpath]`` settings (:class:`scene.FastpathSettings`;
        :func:`scene.with_fastpath` makes a storm with others, sharing the physics). ``width``, ``height``
        default to the camera's. ``camera`` replaces the scene's (a frame of an animation: the storm's
        precomputations are reused). ``reuse_lighting`` keeps the cuts and source-to-metaball optical depths
        across calls (they do not depend on the eye; an animation under fixed lightning computes them once).
        ``impostors`` draws the cloud with the hierarchical impostors of §4.3, reusing the textures the cache
        holds from earlier frames (:meth:`impostor_cache`). ``extra_layers`` adds the glow and the cloud
        alone."""
        # several renderers may live in one process (figures runs the flight's own): this one's context is
        # made current for the frame, or GL calls reach another context's objects
        make_current(self.ctx)
        cam = camera or storm.scene.camera
        w, h = width or cam.width, height or cam.height
        check_frame(w, h)
        fc = FrameContext(self.ctx, storm, self.cache, cam, w, h, extra_layers, reuse_lighting, impostors)
        t_all = time.perf_counter()
        for p in self.passes:
            if p.applies(fc):
                t0 = time.perf_counter()
                p.run(fc)
                fc.pass_times[p.name] = time.perf_counter() - t0
        fc.layers["transmittance"] = np.repeat(fc.cloud_transmittance[..., None], 3, axis=2)
        fc.times["total"] = time.perf_counter() - t_all
        return Frame(layers=fc.layers, composite=fc.layers["view"] + fc.layers["strokes"], times=fc.times,
                     info=fc.info, cloud=fc.cloud, pass_times=fc.pass_times)
