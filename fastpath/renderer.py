"""The fast path's frame: the layers of a storm image and their timings.

Layers (radiance W km⁻² sr⁻¹ at 675/520/460 nm, (H, W, 3), row 0 at the top):

* ``view`` — the cloud's billboards back to front and the glow split per
  pixel at the cloud's mean extinction depth (paper §4.1–4.2,
  :mod:`fastpath.cloud_view`), each source's glow scaled by the cloud's
  transmittance between it and the eye (beyond the paper, whose table ignores
  the cloud: a source inside the cloud lights little of the air outside);
  without a cloud it is the glow alone; with a ground, plus ``ground``. In
  a bounded atmosphere the glow ends where the pixel's ray leaves the air,
  and with a ground where it meets the ground (``air_box`` and ``ground`` of
  :class:`fastpath.glow.GlowSplat`). This is what the Mitsuba reference sees.
* ``strokes`` — the channels (§3), each segment attenuated by the air and by
  the cloud between it and the eye.
* ``ground`` — with a ground (Fig. 7's terrain): its Lambertian radiance from
  the point sources (:mod:`fastpath.ground`), times the cloud's transmittance
  in front of it; included in ``view``.
* ``sky`` — with a sun or a sky (Fig. 6e,f's sunset): their light scattered by
  the air and the sky seen through it (:mod:`fastpath.sky`), split at the
  cloud's mean extinction depth as the glow is (the air beyond it and the sky
  times the cloud's transmittance); included in ``view``. The sun and
  the sky also light the metaballs (:mod:`fastpath.sunlight`).
* ``transmittance`` — the cloud's transmittance along each pixel ray (grey).
* with ``extra_layers``: ``glow`` (unattenuated) and ``cloud`` (billboards only).

The composite is ``view + strokes``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import moderngl
import numpy as np

from scene import Storm
from scene.atmosphere import air_box
from scene.memory import check_frame

from .cloud_light import LightTransport, light_cloud
from .cloud_textures import chord_texture, density_volume
from .cloud_view import render_view
from .context import create_context, make_current, renderer_info
from .gl_util import check, float_target, read_rgb
from .glow import (HIGHER_ORDER_SHADOW_MIN_WIDTH, HIGHER_ORDER_SHADOW_SCALE, SHADOW_MIN_WIDTH, SHADOW_SCALE,
                   ShadowedGlow, coarse_scale, coarse_size, render_glow, render_glow_frame, render_glow_sun)
from .glow_sun import build_sun_table
from .glow_table import GlowTable, build_octave_table, build_table, resolve_spacing
from .glow_transport import AirBuildup, TransportSettings, cached_transport, source_slab
from .ground import render_ground
from .source_shadow import diffuse_shadow_maps
from .sky import has_sky_pass, render_sky
from .air_light import air_light, air_light_depths, air_light_term
from .sunlight import sun_sky_depths, sun_sky_source_term
from .impostors import ImpostorCache, ImpostorSettings, auto_texture_size
from .multiple_scattering import OctaveSettings, describe_one
from .octree import Octree, build_octree
from .strokes import render_strokes
from .transmittance import KERNELS, RaymarchKernel, SplatKernel, SplatSettings

GLOW_MODELS = ("table", "sun2005")


@dataclass(frozen=True)
class CloudSettings:
    """Tunables of the cloud stage that the scene's ``render`` block does not hold."""

    face_size: int = 128
    """Splat kernel: texels along a cube face."""
    shells: int = 32
    """Splat kernel: distance shells."""
    volume_oversample: float = 2.0
    """Ray-march kernel: density texels per voxel edge."""
    march_step: float = 0.25
    """Ray-march kernel: step as a fraction of the voxel edge."""
    stroke_step: float = 0.02
    """Strokes' and sources' cloud transmittance to the eye: midpoint-rule step, km."""


@dataclass
class Frame:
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


def ground_end(sc) -> tuple[float, float] | None:
    """(height, extent) of the scene's ground, where the glow's rays end (:class:`fastpath.glow.GlowSplat`), or
    None without one."""
    return (float(sc.ground.height), float(sc.ground.extent)) if sc.ground.enabled else None


def _eye_optical_depth(storm: Storm, eye: np.ndarray, points: np.ndarray, step: float) -> np.ndarray:
    """κ ∫ ρ_c dl from the eye (one point, or one per point) to each point (midpoint rule on the field,
    clipped to its bounds)."""
    if len(points) == 0 or storm.n_metaballs == 0:
        return np.zeros(len(points))
    lo, hi = storm.field.bounds()
    eye = np.broadcast_to(np.asarray(eye, dtype=np.float64), np.shape(points))
    seg = points - eye
    L = np.linalg.norm(seg, axis=1)
    d = seg / np.maximum(L, 1e-12)[:, None]
    inv = 1.0 / np.where(np.abs(d) > 1e-12, d, 1e-12)
    t0, t1 = (lo - eye) * inv, (hi - eye) * inv
    tn = np.maximum(np.minimum(t0, t1).max(axis=1), 0.0)
    tf = np.minimum(np.maximum(t0, t1).min(axis=1), L)
    out = np.zeros(len(points))
    for i in np.flatnonzero(tf > tn):
        n = max(int(np.ceil((tf[i] - tn[i]) / step)), 1)
        t = tn[i] + (np.arange(n) + 0.5) * (tf[i] - tn[i]) / n
        out[i] = storm.cloud.kappa * storm.field.density(eye[i] + t[:, None] * d[i]).sum() * (tf[i] - tn[i]) / n
    return out


class FastRenderer:
    """Owns one GL context; renders frames of storms (per-storm precomputations are cached)."""

    def __init__(self, ctx: moderngl.Context | None = None, device: str = "auto",
                 cloud: CloudSettings = CloudSettings()):
        self.ctx = ctx or create_context(device)
        self.cloud = cloud
        self._tables: dict[tuple, GlowTable] = {}
        self._buildups: dict[tuple, AirBuildup] = {}
        self._rest_tables: dict[tuple, tuple] = {}
        self._trees: dict[object, Octree] = {}
        self._volumes: dict[tuple, RaymarchKernel] = {}
        self._transport: dict[tuple, LightTransport] = {}
        self._sun_tau: dict[tuple, np.ndarray] = {}
        self._sun_ms: dict[str, object] = {}
        self._air_lights: dict[str, tuple] = {}
        self._sky_inputs: dict[str, tuple] = {}
        self._diffusion_grids: dict[tuple, object] = {}
        self._leaf_sigma: dict[str, tuple] = {}
        self._diffusion: dict[tuple, tuple] = {}
        self._chord = None

    def impostor_cache(self, settings: ImpostorSettings, cam, height: int) -> ImpostorCache:
        """A cache of impostor textures for an animation at this image height (pass it to every frame)."""
        return ImpostorCache(self.ctx, settings, auto_texture_size(settings, cam, height))

    def table(self, storm: Storm, spacing: str = "auto", ms: "OctaveSettings | TransportSettings | None" = None
              ) -> tuple[GlowTable, float]:
        """The glow table for the storm's air and settings (cached), and its precompute time. ``ms``, the air's
        multiple scattering in the same table: :class:`OctaveSettings`, the octave sum
        (:func:`fastpath.glow_table.build_octave_table`), or :class:`TransportSettings`, the point source's
        radiative transfer (:func:`fastpath.glow_transport.build_transport_table`); None: single scattering."""
        r = storm.scene.render
        spacing = resolve_spacing(spacing, storm.air, r.truncation)
        slab = source_slab(storm) if isinstance(ms, TransportSettings) else None
        key = self._table_key(storm, spacing, ms)
        if key in self._tables:
            return self._tables[key], 0.0
        t0 = time.perf_counter()
        if isinstance(ms, TransportSettings):
            tab, self._buildups[key], _ = cached_transport(storm.air, r.truncation, r.table_size, r.table_size,
                                                           spacing, ms, slab)
        elif ms is not None:
            tab = build_octave_table(storm.air, r.truncation, ms, r.table_size, r.table_size, spacing)
        else:
            tab = build_table(storm.air, r.truncation, r.table_size, r.table_size, spacing)
        dt = time.perf_counter() - t0
        self._tables[key] = tab
        return tab, dt

    @staticmethod
    def _table_key(storm: Storm, spacing: str, ms) -> tuple:
        r = storm.scene.render
        return (tuple(storm.air.sigma_t), tuple(storm.air.sigma_s_rayleigh), tuple(storm.air.sigma_s_haze),
                storm.air.haze_g, r.truncation, r.table_size, spacing, type(ms).__name__, ms.key() if ms else None,
                source_slab(storm) if isinstance(ms, TransportSettings) else None)

    def buildup(self, storm: Storm, spacing: str, ms: TransportSettings) -> tuple["AirBuildup", float]:
        """The air's buildup factor from the photons of the transport table (:meth:`table`, cached with it), and
        the time it took to make (the table's, when it was not made yet)."""
        spacing = resolve_spacing(spacing, storm.air, storm.scene.render.truncation)
        key = self._table_key(storm, spacing, ms)
        dt = 0.0
        if key not in self._buildups:
            _, dt = self.table(storm, spacing, ms)
        return self._buildups[key], dt

    def octree(self, storm: Storm) -> tuple[Octree, float]:
        """The storm's octree (cached by the cloud's spec: the lightning of an animation's flashes changes,
        the cloud does not) and its build time."""
        key = storm.scene.cloud
        if key in self._trees:
            return self._trees[key], 0.0
        t0 = time.perf_counter()
        tree = build_octree(storm.field)
        self._trees[key] = tree
        return tree, time.perf_counter() - t0

    def chord_texture(self) -> moderngl.Texture:
        if self._chord is None:
            self._chord = chord_texture(self.ctx)
        return self._chord

    def kernel(self, storm: Storm, name: str) -> tuple[object, float]:
        """The transmittance kernel ``name`` for this storm, and its precompute time (the density volume)."""
        if name not in KERNELS:
            raise ValueError(f"transmittance = {name!r}: must be one of {', '.join(KERNELS)}")
        c = self.cloud
        if name == "splat":
            return SplatKernel(self.ctx, self.chord_texture(), SplatSettings(c.face_size, c.shells)), 0.0
        key = (storm.scene.cloud, c.volume_oversample, c.march_step)
        if key in self._volumes:
            return self._volumes[key], 0.0
        t0 = time.perf_counter()
        rho, lo, hi = density_volume(storm.field, c.volume_oversample)
        k = RaymarchKernel(self.ctx, rho, lo, hi, float(storm.field.spacing.min()) * c.march_step)
        self._volumes[key] = k
        return k, time.perf_counter() - t0

    def render(self, storm: Storm, width: int | None = None, height: int | None = None,
               spacing: str = "auto", glow_model: str = "table", transmittance: str | None = None,
               epsilon: float | None = None, lod: bool | None = None, extra_layers: bool = False,
               camera=None, reuse_lighting: bool = False, impostors: ImpostorCache | None = None,
               octaves: OctaveSettings | None = None,
               glow_ms: "OctaveSettings | TransportSettings | None" = None, sky_ms: bool = False,
               diffusion: "DiffusionSettings | None" = None) -> Frame:
        """One frame. ``glow_model``: 'table' (the paper's, truncated at T) or 'sun2005' (density-independent,
        whole rays; :mod:`fastpath.glow_sun`). ``transmittance``, ``epsilon``, ``lod`` default to the
        scene's ``render`` block; ``lod=False`` is ε = 0 (every leaf for every source). ``camera`` replaces the
        scene's (a frame of an animation: the storm's precomputations are reused). ``reuse_lighting`` keeps
        the cuts and source-to-metaball optical depths across calls (they do not depend on the eye; an
        animation under fixed lightning computes them once). ``impostors`` draws the cloud with the
        hierarchical impostors of §4.3, reusing the textures the cache holds from earlier frames. ``octaves``
        adds the cloud's multiple scattering by the octave sum (:mod:`fastpath.multiple_scattering`; beyond
        the paper); None is the paper's single scattering. ``glow_ms`` adds the air's multiple scattering to the
        glow's one table: the octave sum (:class:`OctaveSettings`) or the point source's radiative transfer
        (:class:`TransportSettings`, :mod:`fastpath.glow_transport`); see :meth:`table`. ``sky_ms`` adds the
        sunlight's higher orders in the air to the sky pass (:mod:`fastpath.sky_transport`; a scene with a
        sun only) and lights the cloud by the sunlit air (:mod:`fastpath.air_light`, in place of the sky's
        S_j^sky). ``diffusion`` solves the diffusion equation in the cloud (:mod:`fastpath.cloud_diffusion`):
        with ``air_sources`` the light it sends out lights the air (virtual sources in the glow, each source's
        glow keeping the light the cloud does not capture); with ``eye_emission`` it adds the cloud's orders
        ≥ 2 to its look, in place of ``octaves`` (without it, ``octaves`` may give the look)."""
        # several renderers may live in one process (figures runs the flight's own): this one's context is
        # made current for the frame, or GL calls reach another context's objects
        make_current(self.ctx)
        return self._render(storm, width, height, spacing, glow_model, transmittance, epsilon, lod, extra_layers,
                            camera, reuse_lighting, impostors, octaves, glow_ms, sky_ms, diffusion)

    def _render(self, storm, width, height, spacing, glow_model, transmittance, epsilon, lod, extra_layers, camera,
                reuse_lighting, impostors, octaves, glow_ms, sky_ms, diffusion) -> Frame:
        if glow_model not in GLOW_MODELS:
            raise ValueError(f"glow_model = {glow_model!r}: must be one of {GLOW_MODELS}")
        if diffusion is not None and octaves is not None and diffusion.eye_emission:
            raise ValueError("octaves and diffusion's eye_emission are two models of the cloud's look: give one "
                             "(diffusion with eye_emission=False lights only the air)")
        rs = storm.scene.render
        spacing = resolve_spacing(spacing, storm.air, rs.truncation)
        transmittance = rs.transmittance if transmittance is None else transmittance
        epsilon = rs.epsilon if epsilon is None else epsilon
        lod = rs.lod if lod is None else lod
        if not epsilon >= 0.0:
            raise ValueError(f"epsilon = {epsilon}: must be >= 0")
        cam = camera or storm.scene.camera
        w, h = width or cam.width, height or cam.height
        check_frame(w, h)
        eye = np.asarray(cam.position, dtype=np.float64)
        ctx = self.ctx
        times: dict[str, float] = {}
        info = {"gl": renderer_info(ctx), "glow_model": glow_model, "resolution": [w, h],
                "point_sources": len(storm.sources),
                "multiple_scattering": vars(octaves).copy() if octaves else None,
                "glow_multiple_scattering": describe_one(glow_ms),
                "sky_multiple_scattering": bool(sky_ms),
                "cloud_diffusion": describe_one(diffusion)}
        t_all = time.perf_counter()
        t0 = time.perf_counter()
        if glow_model == "sun2005":
            tab = build_sun_table(storm.air)
            times["table"] = time.perf_counter() - t0
            info.update(sun_table=list(tab.G.shape))
        else:
            tab, times["table"] = self.table(storm, spacing, glow_ms)
            info.update(table_size=tab.n_u, truncation_km=tab.T, table_spacing=tab.spacing)
        layers: dict[str, np.ndarray] = {}
        src = storm.sources
        if storm.n_metaballs == 0:
            t0 = time.perf_counter()
            glow = self._glow(storm, tab, glow_model, cam, w, h)
            ctx.finish()
            times["glow"] = time.perf_counter() - t0
            layers["view"] = glow
            trans = np.ones((h, w), dtype=np.float32)
        else:
            tree, times["octree"] = self.octree(storm)
            kernel, times["volume"] = self.kernel(storm, transmittance)
            eps = epsilon if lod else 0.0
            # the air's buildup on the cloud's light: with the transport glow and the diffusion (which takes the
            # light the air scatters into the cloud out of the glow's higher orders)
            buildup = None
            if diffusion is not None and diffusion.air_buildup and isinstance(glow_ms, TransportSettings):
                buildup, times["buildup"] = self.buildup(storm, spacing, glow_ms)
            lkey = (storm.physical_hash, transmittance, eps, octaves.key() if octaves else None, buildup is not None)
            transport = self._transport.get(lkey) if reuse_lighting else None
            plan = None
            if impostors is not None:
                t0 = time.perf_counter()
                plan = impostors.prepare(tree, cam, w, h, lkey)
                times["impostor_select"] = time.perf_counter() - t0
            light = light_cloud(tree, storm, kernel, eye, eps, transport, plan.needed if plan is not None else None,
                                octaves, buildup)
            if reuse_lighting and transport is None:
                self._transport = {lkey: light.transport}
            for k, v in light.times.items():
                times[f"cloud_{k}"] = v
            source_term = light.source_term
            if has_sky_pass(storm):
                t0 = time.perf_counter()
                source_term = source_term + self._sun_sky_term(storm, tree, eye, octaves, sky_ms, times)
                times["cloud_sun_sky"] = time.perf_counter() - t0 - times.get("air_light", 0.0)
            if diffusion is not None:
                t0 = time.perf_counter()
                s_ms, record = self._diffusion_term(storm, tree, light.transport, diffusion, eye, lkey, sky_ms)
                if diffusion.eye_emission:
                    source_term = source_term + s_ms
                times["cloud_diffusion"] = time.perf_counter() - t0
                info["cloud_diffusion_solve"] = record
            info.update(transmittance=transmittance, epsilon=epsilon if lod else 0.0, lod=bool(lod and epsilon > 0),
                        metaballs=len(tree.leaves), octree_levels=tree.depth + 1,
                        cut_total=int(sum(light.cut_sizes)), cut_mean=float(np.mean(light.cut_sizes)) if light.cut_sizes else 0.0,
                        cloud=vars(self.cloud).copy())
            t0 = time.perf_counter()
            leaves = tree.leaves
            glow = None
            # the cloud between a source and the eye also stands between it and most of the air whose glow
            # the eye sees near the source's image: each source's glow is scaled by that transmittance
            src_vis = np.exp(-self._eye_tau(storm, kernel, eye, src.position))
            info["source_visibility_mean"] = float(src_vis.mean()) if len(src_vis) else 1.0
            g_pos, g_int = src.position, src.intensity * src_vis[:, None]
            full_tab = tab
            v_pos, v_int, v_normal, v_scale = np.zeros((0, 3)), np.zeros((0, 3)), None, 1
            shadow = rest_tab = r_shadow = None
            if diffusion is not None and diffusion.air_sources:
                # the air takes each source's light that the cloud does not, and the light the cloud sends out
                dsol = self._diffusion[(lkey, diffusion.key(), bool(sky_ms))][0]
                rest = src_vis * (1.0 - dsol.captured / (4 * np.pi))
                v_scale = coarse_scale(w, diffusion.air_glow_scale)  # the coarse pass's factor
                if diffusion.direct_shadow and len(g_pos):
                    # the glow's single scattering takes the cloud's shadow from each source, per pixel
                    # (fastpath.source_shadow); its higher orders, smooth, the factor and a coarse pass
                    single, times["table_single"] = self.table(storm, spacing, None)
                    shadow = ShadowedGlow(dsol.shadow_maps, coarse_scale(w, SHADOW_SCALE, SHADOW_MIN_WIDTH))
                    rest_tab = self._rest_table(tab, single)
                    r_pos, r_int = g_pos, src.intensity * rest[:, None]
                    if diffusion.higher_orders == "diffuse-shadow" and isinstance(glow_ms, TransportSettings):
                        # the higher orders take the cloud's shadow spread over where their light came from
                        if dsol.diffuse_maps is None:
                            bup, _ = self.buildup(storm, spacing, glow_ms)
                            dsol.diffuse_maps = diffuse_shadow_maps(dsol.shadow_maps, float(bup.emission_cos[1]))
                        # (its V̄, smoother than the single scattering's, coarser on the coarse pass's pixels)
                        cw = coarse_size(w, h, v_scale)[0]
                        r_shadow = ShadowedGlow(dsol.diffuse_maps, coarse_scale(cw, HIGHER_ORDER_SHADOW_SCALE,
                                                                                HIGHER_ORDER_SHADOW_MIN_WIDTH))
                        r_int = src.intensity
                    tab, g_int = single, src.intensity
                else:
                    g_int = src.intensity * rest[:, None]
                v_pos, v_int, v_normal = dsol.virtual
                if diffusion.air_profile == "isotropic":
                    v_normal = None
                # (a virtual source sits outside the cloud, so the eye's view of its air is the split's business:
                # no visibility of the source itself, which a fringe of the cloud's base can hide from the eye)
                info["air_sources"] = len(v_pos)
            # (table, sources, intensities, shadow, normals) of each coarse pass
            coarse_passes = [(rest_tab, r_pos, r_int, r_shadow, None)] if rest_tab is not None else []
            if len(v_pos):
                coarse_passes.append((full_tab, v_pos, v_int, None, v_normal))
            if glow_model == "table" and len(g_pos) + len(v_pos):
                def glow(cloud_tex):
                    # smooth light (the higher orders, the virtual sources) on coarse passes, upsampled on the GPU
                    return render_glow_frame(ctx, [(tab, g_pos, g_int, shadow)], coarse_passes, cam, w, h,
                                             cloud_tex, v_scale, air_box=air_box(storm.scene),
                                             ground=ground_end(storm.scene))
            split_sky: dict = {}
            if has_sky_pass(storm):
                # the sky pass is split at the cloud's mean depth like the glow: the sunlit air between the
                # eye and the cloud arrives whole (fastpath.sky)
                sun_ms = self._sky_sun_ms(storm, sky_ms, times)
                sky_table, sun_shadow = self.sky_inputs(storm, times)
                glow_only = glow

                def glow(cloud_tex):
                    t1 = time.perf_counter()
                    split_sky["sky"] = render_sky(ctx, storm, cam, w, h, sun_ms=sun_ms, cloud=cloud_tex,
                                                  table=sky_table, shadow=sun_shadow)
                    ctx.finish()
                    times["sky"] = time.perf_counter() - t1
                    return split_sky["sky"] if glow_only is None else glow_only(cloud_tex) + split_sky["sky"]
            cloud_only: dict = {}
            if plan is None:
                view, trans = render_view(ctx, cam, w, h, leaves.centres, leaves.q, leaves.radius, source_term,
                                          storm.cloud.kappa, storm.air.sigma_t, self.chord_texture(), glow=glow,
                                          layers=cloud_only)
            else:
                t1 = time.perf_counter()
                impostors.build(cam, plan, leaves, source_term, storm.cloud.kappa, storm.air.sigma_t,
                                self.chord_texture())
                ctx.finish()
                times["impostor_build"] = time.perf_counter() - t1
                direct = plan.direct_leaves
                view, trans = render_view(ctx, cam, w, h, leaves.centres[direct], leaves.q[direct], leaves.radius,
                                          source_term[direct], storm.cloud.kappa, storm.air.sigma_t,
                                          self.chord_texture(), glow=glow, layers=cloud_only,
                                          impostors=(impostors, *impostors.instances(plan)))
                info["impostors"] = vars(plan.stats)
            if glow_model == "sun2005":  # no per-source table segments: the whole glow lies behind the cloud
                sun = render_glow_sun(ctx, tab, cam, src.position, src.intensity * src_vis[:, None], w, h)
                view = view + sun * trans[..., None]
            ctx.finish()
            times["view"] = time.perf_counter() - t0 - times.get("impostor_build", 0.0) - times.get("sky", 0.0)
            layers["view"] = view
            if extra_layers:
                layers["glow"] = self._glow(storm, tab, glow_model, cam, w, h)
                layers["cloud"] = cloud_only["cloud"]
        t0 = time.perf_counter()
        seg = storm.segments
        mid = 0.5 * (seg.p0 + seg.p1)
        seg_tau = self._eye_tau(storm, kernel, eye, mid) if storm.n_metaballs else np.zeros(len(mid))
        layers["strokes"] = render_strokes(ctx, seg, cam, storm.air.sigma_t, w, h, transmittance=np.exp(-seg_tau))
        ctx.finish()
        times["strokes"] = time.perf_counter() - t0
        if storm.scene.ground.enabled:
            t0 = time.perf_counter()
            g = storm.scene.ground
            below = src.position.copy()
            below[:, 2] = g.height
            # the cloud's shadow on the ground, one number per source: its transmittance straight down
            vis = (np.exp(-self._eye_tau(storm, kernel, src.position, below)) if storm.n_metaballs
                   else np.ones(len(src)))
            ground = render_ground(ctx, cam, w, h, g, storm.air.sigma_t, src.position,
                                   src.intensity * vis[:, None], scene=storm.scene)
            layers["ground"] = ground * trans[..., None]  # behind every metaball: the cloud lies above it
            layers["view"] = layers["view"] + layers["ground"]  # what the reference sees: all but the strokes
            ctx.finish()
            times["ground"] = time.perf_counter() - t0
            info["ground_source_visibility_mean"] = float(vis.mean()) if len(vis) else 1.0
        if storm.n_metaballs and has_sky_pass(storm):
            layers["sky"] = split_sky["sky"]  # in the view already
        elif has_sky_pass(storm):
            sun_ms = self._sky_sun_ms(storm, sky_ms, times)
            sky_table, sun_shadow = self.sky_inputs(storm, times)
            t0 = time.perf_counter()
            layers["sky"] = render_sky(ctx, storm, cam, w, h, sun_ms=sun_ms, table=sky_table, shadow=sun_shadow)
            layers["view"] = layers["view"] + layers["sky"]
            ctx.finish()
            times["sky"] = time.perf_counter() - t0
        layers["transmittance"] = np.repeat(trans[..., None], 3, axis=2)
        times["total"] = time.perf_counter() - t_all
        return Frame(layers=layers, composite=layers["view"] + layers["strokes"], times=times, info=info,
                     cloud=cloud_only.get("cloud") if storm.n_metaballs else None)

    def _rest_table(self, table: GlowTable, single: GlowTable) -> GlowTable:
        """``table`` less its single scattering ``single`` (same T, nodes and spacing): the glow's higher orders
        (cached per pair)."""
        hit = self._rest_tables.get((id(table), id(single)))
        if hit is not None and hit[0] is table and hit[1] is single:
            return hit[2]
        if (table.T, table.n_u, table.n_v, table.spacing) != (single.T, single.n_u, single.n_v, single.spacing):
            raise ValueError("a glow table and its single scattering must share T, nodes and spacing")
        rest = GlowTable(J=table.plain() - single.plain(), T=table.T, spacing=table.spacing, sigma_t=table.sigma_t)
        self._rest_tables[(id(table), id(single))] = (table, single, rest)
        return rest

    def _sky_sun_ms(self, storm: Storm, sky_ms: bool, times: dict):
        """The sky pass's ``sun_ms``: the sunlight's higher orders with ``sky_ms`` under a sun, else None."""
        if not (sky_ms and storm.scene.sun.enabled):
            return None
        sun_ms, times["sky_ms_table"] = self.sun_ms(storm)
        return sun_ms

    def sky_inputs(self, storm: Storm, times: dict | None = None):
        """(:class:`fastpath.sky_light.SkyTable`, :class:`fastpath.sun_shadow.SunShadowMap` or None) of the sky
        pass, made once per storm's physics (the shadow map with a sun and a cloud; ``times["sky_tables"]``: the
        time it took, next to nothing when cached)."""
        from .sky_light import sky_table
        from .sun_shadow import sun_shadow_map
        key = storm.physical_hash
        t0 = time.perf_counter()
        if key not in self._sky_inputs:
            shadow = sun_shadow_map(storm) if storm.scene.sun.enabled and storm.n_metaballs else None
            self._sky_inputs = {key: (sky_table(storm), shadow)}
        if times is not None:
            times["sky_tables"] = time.perf_counter() - t0
        return self._sky_inputs[key]

    def sun_ms(self, storm: Storm):
        """The sunlight's higher orders in the air (:func:`fastpath.sky_transport.sun_source`, cached per
        storm's physics) and its precompute time."""
        from .sky_transport import sun_source
        key = storm.physical_hash
        if key in self._sun_ms:
            return self._sun_ms[key], 0.0
        t0 = time.perf_counter()
        self._sun_ms[key] = sun_source(storm)
        return self._sun_ms[key], time.perf_counter() - t0

    def diffusion_grid(self, storm: Storm, settings: "DiffusionSettings"):
        """The cloud's diffusion grid and its matrices (:func:`fastpath.cloud_diffusion.build_grid`), cached per
        physical scene and grid."""
        from .cloud_diffusion import build_grid
        key = (storm.physical_hash, settings.coarsen, settings.density, settings.min_optical_size)
        if key not in self._diffusion_grids:
            c = storm.cloud
            self._diffusion_grids = {key: build_grid(storm.field, c.kappa, c.albedo, c.g, settings)}
        return self._diffusion_grids[key]

    def leaf_optics(self, storm: Storm, tree: Octree) -> tuple[np.ndarray, np.ndarray]:
        """σ_t(c_j) = κ ρ_c(c_j) at every leaf's centre (km⁻¹) and its chord's reach
        per face (:func:`fastpath.cloud_diffusion.leaf_reach`), cached per physical scene."""
        from .cloud_diffusion import leaf_reach
        key = storm.physical_hash
        if key not in self._leaf_sigma:
            lv = tree.leaves
            sigma = storm.cloud.kappa * storm.field.density(lv.centres)
            self._leaf_sigma = {key: (sigma, leaf_reach(storm.field, storm.cloud.kappa, lv.centres, lv.index))}
        return self._leaf_sigma[key]

    def _diffusion_term(self, storm: Storm, tree: Octree, transport: LightTransport, settings: "DiffusionSettings",
                        eye: np.ndarray, lkey: tuple, sky_ms: bool = False):
        """S_j^ms of :mod:`fastpath.cloud_diffusion` per leaf (None without ``eye_emission``) and a record of the
        solve (unknowns, iterations, residual, escaping power, seconds). The reduced light is the point
        sources' cut (Eq. 9 without the phase) and, under a sun and for the cloud's look only, the sun's and
        the sky's (with ``sky_ms``, the air's light in place of the sky's, :mod:`fastpath.air_light`). The solve
        does not depend on the eye: it is kept per lighting (``lkey``), settings and ``sky_ms``, and a later frame
        only takes φ_d at its emission points."""
        from . import cloud_diffusion as cd
        from .air_light import air_light_reduced
        from .sunlight import sun_sky_reduced_light
        grid = self.diffusion_grid(storm, settings)
        sigma, reach = self.leaf_optics(storm, tree)
        key = (lkey, settings.key(), bool(sky_ms))
        if key not in self._diffusion:
            t0 = time.perf_counter()
            means = cd.node_means(tree, sigma)
            chords = [m * float(np.min(tree.spacing)) for m in means]    # x = σ_t h per node
            sums = [m * lv.count for m, lv in zip(means, tree.levels)]   # Σ σ_t over a node's leaves
            reaches = cd.node_means(tree, reach)
            captured = None
            if settings.captured_directions:
                kernel, _ = self.kernel(storm, "raymarch")
                captured = cd.captured_solid_angle(storm.sources.position, storm.field.bounds(),
                                                   kernel.optical_depth_pairs, storm.cloud.kappa,
                                                   settings.captured_directions)
            phi, flux = cd.reduced_light(tree, transport.incident, chords, reaches, sums, captured, storm.sources,
                                         storm.air.sigma_t)
            # the air takes the cloud's light of the channel's sources only: the sunlight's higher orders in
            # the air are the sky pass's (fastpath.sky_transport), which knows no cloud; the sun and the sky
            # feed the cloud's look alone (the equation is linear: a second solve)
            sol = air = cd.solve_cloud(grid, tree, storm, settings, sigma, phi, flux)
            if has_sky_pass(storm) and settings.eye_emission:
                lit = self._air_light(storm, tree, sky_ms, {})
                p2, f2 = sun_sky_reduced_light(storm, tree.leaves.centres, self._sun_sky_tau(storm, tree),
                                               chords[0], reach, sky=lit is None)
                if lit is not None:
                    pa, fa = air_light_reduced(tree.leaves.centres, lit[1], lit[0], chords[0], reach)
                    p2, f2 = p2 + pa, f2 + fa
                sun = cd.solve_cloud(grid, tree, storm, settings, sigma, p2, f2)
                sol = cd.DiffusionSolution(phi=air.phi + sun.phi,
                                           q1=None if air.q1 is None else air.q1 + sun.q1,
                                           iterations=[a + b for a, b in zip(air.iterations, sun.iterations)],
                                           residual=[max(a, b) for a, b in zip(air.residual, sun.residual)])
            record = {"unknowns": int(grid.inside.sum()), "cell_km": grid.h.tolist(), "iterations": sol.iterations,
                      "residual": sol.residual}
            if settings.air_sources:
                fp, fs, fw = cd.escaping_faces(grid, air)
                sol.virtual = cd.virtual_sources(fp, fs, fw, settings.air_sources, float(np.max(grid.h)))
                vp = sol.virtual[0]
                sol.captured = captured
                if settings.direct_shadow:
                    from .source_shadow import build_shadow_maps
                    kernel, _ = self.kernel(storm, "raymarch")
                    sol.shadow_maps = build_shadow_maps(storm.sources.position, storm.field.bounds(),
                                                        kernel.optical_depth_pairs, storm.cloud.kappa)
                record.update(escaping_power_w=fw.sum(axis=0).tolist(), air_sources=len(vp))
            record["solve_s"] = time.perf_counter() - t0
            self._diffusion = {key: (sol, record)}
        sol, record = self._diffusion[key]
        if not settings.eye_emission:
            return None, record
        pts = tree.leaves.centres
        if settings.look != "centre":
            pts = cd.emission_points(pts, eye, reach, storm.field.radius, float(np.min(tree.spacing)))
        s_ms = cd.emission(grid, sol, storm.cloud.albedo, pts)
        if settings.look == "exitant":
            e = np.asarray(eye, dtype=np.float64)[None, :] - tree.leaves.centres
            e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-12)
            s_ms = cd.exitant_look(grid, sol, grid.cell_of_lattice(tree.leaves.index), e, s_ms)
        return s_ms, record

    def _sun_sky_tau(self, storm: Storm, tree: Octree) -> np.ndarray:
        """(2, M) optical depths of every leaf toward the sun and straight up, cached per physical scene (they
        do not depend on the eye)."""
        key = (storm.physical_hash, self.cloud.volume_oversample, self.cloud.march_step)
        if key not in self._sun_tau:
            march, _ = self.kernel(storm, "raymarch")
            self._sun_tau = {key: sun_sky_depths(storm, tree.leaves.centres, march.optical_depth_pairs)}
        return self._sun_tau[key]

    def _sun_sky_term(self, storm: Storm, tree: Octree, eye: np.ndarray, octaves=None, sky_ms: bool = False,
                      times: dict | None = None) -> np.ndarray:
        """S_j of the sun and the sky per leaf (:mod:`fastpath.sunlight`); with ``sky_ms``, the sky's S_j^sky
        gives way to the sunlit air's light (:mod:`fastpath.air_light`: a higher order of the sun)."""
        centres = tree.leaves.centres
        air = self._air_light(storm, tree, sky_ms, times if times is not None else {})
        S = sun_sky_source_term(storm, centres, eye, self._sun_sky_tau(storm, tree), octaves, sky=air is None)
        if air is not None:
            S = S + air_light_term(storm, centres, eye, air[1], air[0], octaves)
        return S

    def _air_light(self, storm: Storm, tree: Octree, sky_ms: bool, times: dict):
        """(:class:`fastpath.air_light.AirLight`, (6, M) optical depths of the leaves along its axes), cached per
        physical scene; None without ``sky_ms`` (the sunlight's higher orders)."""
        if not sky_ms:
            return None
        key = storm.physical_hash
        if key not in self._air_lights:
            t0 = time.perf_counter()
            sun_ms = self.sun_ms(storm)[0] if storm.scene.sun.enabled else None
            kernel, _ = self.kernel(storm, "raymarch")
            table, shadow = self.sky_inputs(storm)
            self._air_lights = {key: (air_light(storm, sun_ms, table=table, shadow=shadow),
                                      air_light_depths(storm, tree.leaves.centres, kernel.optical_depth_pairs))}
            times["air_light"] = time.perf_counter() - t0
        return self._air_lights[key]

    def _eye_tau(self, storm: Storm, kernel, eye: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Cloud optical depth from the eye (or one start per point) to each point: the ray-march kernel
        when it is in use, else NumPy."""
        if isinstance(kernel, RaymarchKernel):
            return kernel.optical_depth_pairs(np.ascontiguousarray(np.broadcast_to(eye, points.shape)), points,
                                              storm.cloud.kappa)
        return _eye_optical_depth(storm, eye, points, self.cloud.stroke_step)

    def _glow(self, storm: Storm, tab, glow_model: str, cam, w: int, h: int) -> np.ndarray:
        src = storm.sources
        if glow_model == "sun2005":
            return render_glow_sun(self.ctx, tab, cam, src.position, src.intensity, w, h)
        return render_glow(self.ctx, tab, cam, src.position, src.intensity, w, h, air_box=air_box(storm.scene),
                           ground=ground_end(storm.scene))
