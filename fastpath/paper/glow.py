"""The glow pass on the GPU: Eqs. 6–7 per pixel (paper §4.1).

Two forms with the same per-source term (``glow_common.glsl``):

* ``fullscreen`` — the paper's: one full-screen pass, each pixel loops over all
  sources (in shader storage buffers);
* ``splat`` (default) — each source is drawn as a quad bounding the image of
  the cone of rays that pass within v < T of it (outside it the table is zero,
  Eq. 5's domain), blended additively into a float32 target. Same image up to
  float32 summation order; the cost scales with the area the sources cover
  instead of sources × pixels.

The table J = v · I_l (:mod:`fastpath.paper.glow_table`) is an RGBA32F texture read
with ``texelFetch`` and interpolated bilinearly in float32 in the shader rather
than by the texture unit: hardware filtering weights have as little as 8
fractional bits on some GPUs, which alone would exceed the 1e-4 agreement with
the NumPy oracle; the cost is four fetches per source and pixel.

Beyond the paper, for the multiple-scattering model ``diffusion``: a split glow
can take the cloud's shadow from each source (:class:`ShadowedGlow`,
:mod:`fastpath.beyond.source_shadow`): a coarse pass writes V̄ per source into the
layers of a texture array, and the glow pass multiplies each source's term by
it, read bilinearly. Smooth light (the glow's higher orders, the cloud's
virtual sources) is drawn in coarse passes (:func:`render_split_glows`,
:func:`coarse_scale`) and upsampled on the GPU into the frame's target (:func:`render_glow_frame`; the NumPy
:func:`upsample` is its oracle).
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING

import moderngl
import numpy as np

from scene import CameraSpec

from fastpath.core.gl_util import check, float_target, fullscreen_lights_pass, read_rgb, set_camera
from fastpath.paper.glow_table import GEOMETRIC_A, V_MIN, GlowTable
from fastpath.core.programs import program
from fastpath.beyond.source_shadow import NODES, PIECES

if TYPE_CHECKING:
    from fastpath.beyond.source_shadow import ShadowMaps

METHODS = ("splat", "fullscreen")


def _table_uniforms(prog, tex, table: GlowTable) -> None:
    prog["T"].value = float(table.T)
    prog["sigma_t"].value = tuple(float(x) for x in table.sigma_t)
    prog["table"].value = 0
    if "decay" in prog:  # the GLSL compiler drops it from a program that never reads the table
        prog["decay"].value = tuple(float(x) for x in table.kappa())
    tex.use(0)


def _table_texture(ctx: moderngl.Context, table: GlowTable) -> moderngl.Texture:
    """The table's values J e^{κ d} as an RGBA32F texture, read with texelFetch (see the module docstring)."""
    J = np.zeros(table.J.shape[:2] + (4,), dtype=np.float32)
    J[..., :3] = table.J
    tex = ctx.texture((table.n_u, table.n_v), 4, data=J.tobytes(), dtype="f4")
    tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
    return tex


def _table_defines(table: GlowTable) -> dict:
    return {"V_MIN": f"{V_MIN:e}", "QUADRATIC_V": int(table.spacing == "quadratic"),
            "GEOMETRIC": int(table.spacing == "geometric"), "GEOMETRIC_A": f"{GEOMETRIC_A:.1f}"}


SHADOW_SCALE = 8
"""The coarse factor of V̄ (:class:`ShadowedGlow`'s ``scale``) that the renderer asks for, never coarser than
:data:`SHADOW_MIN_WIDTH` pixels across (:func:`coarse_scale`)."""
SHADOW_MIN_WIDTH = 90
"""V̄'s coarse pass keeps at least this many pixels across the frame."""
HIGHER_ORDER_SHADOW_SCALE = 16
HIGHER_ORDER_SHADOW_MIN_WIDTH = 45
"""The same for the higher orders' spread shadow (:func:`fastpath.beyond.source_shadow.diffuse_shadow_maps`), on the
coarse pass's pixels: smoother, so coarser (chosen by comparing frames against V̄'s own 1/8 and 90 px)."""


@dataclass(frozen=True)
class ShadowedGlow:
    """What ``DIRECT_SHADOW`` needs (:mod:`fastpath.beyond.source_shadow`): each source's glow times V̄, the cloud's
    shadow from the source averaged over the pixel's ray, weighted by the drawn table's glow (meant for the
    single-scattering table)."""

    maps: "ShadowMaps"
    """The sources' shadow maps (:func:`fastpath.beyond.source_shadow.build_shadow_maps`), one layer per source."""
    scale: int = SHADOW_SCALE
    """V̄ is computed at 1/this of the frame's resolution and read bilinearly (it is smooth across the image;
    it costs NODES table lookups and map reads per pixel and source), in [1, 16]."""

    def __post_init__(self):
        if not isinstance(self.scale, int) or not 1 <= self.scale <= 16:
            raise ValueError(f"shadow scale = {self.scale!r}: must be an integer in [1, 16]")


SHADOW_LAYERS = 256
"""Sources per batch of the shadowed glow (the layers of its V̄ target)."""


def exitant_profile_factor(e: np.ndarray, rel: np.ndarray, n: np.ndarray) -> np.ndarray:
    """The NumPy oracle of ``exitant_profile`` (glow_common.glsl): the glow of a virtual source on cloud faces of
    outward normal ``n`` over that of an isotropic source of the same power, for eye rays ``e`` (..., 3, unit)
    and ``rel`` = source − eye (..., 3, km).

    The faces send the diffusion's exitant radiance L(μ) = j (1 + 3μ/2) / 2π into their half-space
    (:func:`fastpath.beyond.cloud_diffusion.exitant_look`), so the patch's intensity is P f(c) / 4π with
    f(c) = 2c (1 + 3c/2) for c = n·ω > 0 and 0 behind (mean 1 over the sphere). Along the ray, the light that
    scatters toward the eye leaves the source in the directions ω(θ') = cos θ' ŵ + sin θ' e, θ' ∈ (−π/2, π/2)
    (ŵ toward the ray's closest point), evenly in θ' for an isotropic phase without extinction, where
    dt / r² = dθ' / v: the factor is (1/π) ∫ f(R cos(θ' − φ)) dθ', with A = n·ŵ, B = n·e, R = √(A² + B²),
    φ = atan2(B, A), in closed form over the part of the sweep in front of the faces. (The haze's phase
    function and the air's extinction weight the sweep unevenly; measured by ``ms-study``.)"""
    e = np.asarray(e, dtype=np.float64)
    rel = np.asarray(rel, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    w = np.einsum("...i,...i->...", e, rel)[..., None] * e - rel
    v = np.linalg.norm(w, axis=-1)
    A = np.where(v > 1e-9, np.einsum("...i,...i->...", n, w) / np.maximum(v, 1e-300), 0.0)
    B = np.einsum("...i,...i->...", n, e)
    R = np.sqrt(A * A + B * B)
    phi = np.arctan2(B, A)
    lo = np.maximum(-0.5 * np.pi, -0.5 * np.pi - phi)
    hi = np.minimum(0.5 * np.pi, 0.5 * np.pi - phi)
    F = 2.0 * R * (np.sin(hi) - np.sin(lo)) + 3.0 * R * R * (0.5 * (hi - lo) + 0.25 * (np.sin(2 * hi) - np.sin(2 * lo)))
    return np.where((hi > lo) & (R > 1e-9), F / np.pi, 0.0)


class GlowSplat:
    """The splat glow of a set of sources, drawable source by source into the bound framebuffer.

    With ``cloud`` = (colour texture, depth texture) of the cloud's view pass
    (:mod:`fastpath.paper.cloud_view`), each pixel's glow is split at the cloud's
    mean extinction depth and the part behind it is attenuated by the cloud.
    ``cloud_scale`` = s draws a coarse pass: the target (``width`` × ``height``)
    has 1/s of the cloud textures' resolution, and pixel (x, y) reads the
    cloud's texel (s x + s/2, s y + s/2) (:func:`upsample` brings it back).
    With ``shadow`` (:class:`ShadowedGlow`), each source's glow is multiplied by its V̄ per pixel
    (:mod:`fastpath.beyond.source_shadow`). With ``normals`` (K, 3), each source is a patch of cloud faces of that
    outward normal (the diffusion's virtual sources), and its glow is multiplied per pixel by the ray's mean
    of its exitant profile (:func:`exitant_profile_factor`, ``EXITANT_PROFILE`` in the shader). With
    ``air_box`` = (lo, hi), a bounded atmosphere's box (:func:`scene.atmosphere.air_box`), the air ends where
    the pixel's ray leaves it, and with ``ground`` = (height, extent), an opaque ground square
    (:class:`scene.spec.GroundSpec`), where it meets the ground: the glow beyond, which the table would count,
    is taken off by one more lookup of the table of Eq. (5), seen from the ray's end and attenuated to the
    eye (``AIR_BOX``, ``GROUND_END`` in the shader;
    :func:`fastpath.paper.glow_table.glow_between_lookup` from 0 to that end is its oracle).
    V̄ still averages the cloud's shadow over the table's whole window along the ray, the air beyond the box
    included (the box matters most in the top rows of a sunset, whose rays leave the air within the window).
    """

    def __init__(self, ctx: moderngl.Context, table: GlowTable, cam: CameraSpec, lights: np.ndarray,
                 intensity: np.ndarray, width: int, height: int, cloud: tuple | None = None, cloud_scale: int = 1,
                 shadow: ShadowedGlow | None = None, normals: np.ndarray | None = None,
                 air_box: tuple[np.ndarray, np.ndarray] | None = None, ground: tuple[float, float] | None = None):
        self.ctx = ctx
        self.cloud = cloud
        n = len(lights)
        if normals is not None and shadow is not None:
            raise ValueError("a glow is either shadowed (channel sources) or has emitter normals (virtual sources)")
        defines = {**_table_defines(table), "CLOUD_SPLIT": int(cloud is not None), "CLOUD_SCALE": int(cloud_scale),
                   "DIRECT_SHADOW": int(shadow is not None), "EXITANT_PROFILE": int(normals is not None),
                   "AIR_BOX": int(air_box is not None), "GROUND_END": int(ground is not None)}
        self.air_box, self.ground = air_box, ground
        self.tex = _table_texture(ctx, table)
        self.prog = program(ctx, vertex="glow_splat.vert", geometry="glow_splat.geom", fragment="glow_splat.frag",
                            defines=defines)
        cols = [np.asarray(lights, np.float32).reshape(-1, 3), np.asarray(intensity, np.float32).reshape(-1, 3)]
        fmt, names = "3f 3f", ["in_pos", "in_power"]
        self.extra: list = []
        if shadow is not None:
            if shadow.maps.tau.shape[0] != n:
                raise ValueError(f"the shadowed glow has {shadow.maps.tau.shape[0]} maps for {n} sources")
            cols.append(np.arange(n, dtype=np.float32)[:, None])
            fmt, names = fmt + " 1f", names + ["in_shadow"]
        if normals is not None:
            cols.append(np.asarray(normals, np.float32).reshape(-1, 3))
            fmt, names = fmt + " 3f", names + ["in_normal"]
        data = np.concatenate(cols, axis=1)
        self.vbo = ctx.buffer(data.tobytes() if n else bytes(4 * data.shape[1]))
        self.vao = ctx.vertex_array(self.prog, [(self.vbo, fmt, *names)])
        self.n = n
        # programs are cached by (file, defines) and so shared by every splat with the same defines: each
        # draw sets its own uniforms (set here, a splat made after this one and drawn before it would leave
        # its camera and table on the shared program)
        self._camera, self._size, self._table = cam, (width, height), table
        self.shadow = shadow
        if shadow is not None:
            m = shadow.maps
            size = m.size
            maps = ctx.texture_array((size, size, max(n, 1)), 2,
                                     data=m.texture_data().tobytes() if n else bytes(8 * size * size), dtype="f4")
            maps.filter = (moderngl.LINEAR, moderngl.LINEAR)
            maps.repeat_x = maps.repeat_y = False
            cw, ch = coarse_size(width, height, shadow.scale)
            vbar = ctx.texture_array((cw, ch, max(1, min(n, SHADOW_LAYERS))), 1, dtype="f4")
            vbar.filter = (moderngl.LINEAR, moderngl.LINEAR)
            vbar.repeat_x = vbar.repeat_y = False
            self.vbar_fbo = ctx.framebuffer(color_attachments=[vbar])
            self.shadow_prog = program(ctx, vertex="glow_splat.vert", geometry="glow_splat.geom",
                                       fragment="glow_shadow.frag",
                                       defines={**_table_defines(table), "DIRECT_SHADOW": 1, "LAYERED": 1,
                                                "NODES": NODES, "PIECES": PIECES})
            # the V̄ pass reads no power (12 bytes skipped)
            self.shadow_vao = ctx.vertex_array(self.shadow_prog, [(self.vbo, "3f 12x 1f", "in_pos", "in_shadow")])
            self.extra = [maps, vbar, self.shadow_vao, self.vbar_fbo]
            self._vbar_size = (cw, ch)

    def draw(self, first: int = 0, count: int | None = None, target: moderngl.Framebuffer | None = None) -> None:
        """Add the glow of sources [first, first + count) to ``target`` (RGB added, alpha kept); without a
        shadow, ``target`` may be None: the bound framebuffer. With one, each batch of :data:`SHADOW_LAYERS`
        sources first draws its V̄ into the coarse layers, then the glow."""
        count = self.n - first if count is None else count
        if count <= 0:
            return
        if self.shadow is None:
            self._draw(first, count)
            return
        if target is None:
            raise ValueError("the shadowed glow needs its target framebuffer (its V̄ pass binds another)")
        for a in range(first, first + count, SHADOW_LAYERS):
            b = min(a + SHADOW_LAYERS, first + count)
            self._shadow_pass(a, b - a)
            target.use()
            self.prog["layer_base"].value = float(a)
            self._draw(a, b - a)

    def _shadow_pass(self, first: int, count: int) -> None:
        ctx = self.ctx
        sp = self.shadow_prog
        set_camera(sp, self._camera, *self._vbar_size)
        _table_uniforms(sp, self.tex, self._table)
        sp["shadow"].value = 4
        self.vbar_fbo.use()
        self.vbar_fbo.clear(1.0, 0.0, 0.0, 0.0)   # outside a footprint the glow is 0: any V̄ will do
        self.extra[0].use(4)
        sp["layer_base"].value = float(first)
        ctx.disable(moderngl.BLEND)
        self.shadow_vao.render(moderngl.POINTS, vertices=count, first=first)

    def _draw(self, first: int, count: int) -> None:
        ctx = self.ctx
        set_camera(self.prog, self._camera, *self._size)
        _table_uniforms(self.prog, self.tex, self._table)
        if self.air_box is not None:
            self.prog["box_lo"].value = tuple(float(x) for x in self.air_box[0])
            self.prog["box_hi"].value = tuple(float(x) for x in self.air_box[1])
        if self.ground is not None:
            self.prog["ground_h"].value = float(self.ground[0])
            self.prog["ground_extent"].value = float(self.ground[1])
        if self.cloud is not None:
            self.prog["cloud_colour"].value = 1
            self.prog["cloud_depth"].value = 2
            self.cloud[0].use(1)
            self.cloud[1].use(2)
        if self.shadow is not None:
            self.prog["vbar_tex"].value = 5
            self.prog["vbar_scale"].value = float(self.shadow.scale)
            self.extra[1].use(5)
        ctx.enable(moderngl.BLEND)
        ctx.blend_equation = moderngl.FUNC_ADD
        ctx.blend_func = moderngl.ONE, moderngl.ONE, moderngl.ZERO, moderngl.ONE
        self.vao.render(moderngl.POINTS, vertices=count, first=first)
        ctx.disable(moderngl.BLEND)

    def release(self) -> None:
        for o in (*self.extra[::-1], self.vao, self.vbo, self.tex):
            o.release()


def render_glow(ctx: moderngl.Context, table: GlowTable, cam: CameraSpec, lights: np.ndarray,
                intensity: np.ndarray, width: int, height: int, method: str = "splat",
                air_box: tuple | None = None, ground: tuple | None = None) -> np.ndarray:
    """(height, width, 3) glow radiance, W km⁻² sr⁻¹ (``air_box``, ``ground``: see :class:`GlowSplat`; the splat
    method)."""
    if method not in METHODS:
        raise ValueError(f"method = {method!r}: must be one of {METHODS}")
    if (air_box is not None or ground is not None) and method != "splat":
        raise ValueError(f"method = {method!r}: a glow that ends at the air box or the ground needs method = 'splat'")
    _, fbo = float_target(ctx, width, height, "glow")
    fbo.use()
    fbo.clear(0.0, 0.0, 0.0, 0.0)
    n = len(lights)
    if method == "splat":
        if n:
            splat = GlowSplat(ctx, table, cam, lights, intensity, width, height, air_box=air_box, ground=ground)
            try:
                splat.draw()
            finally:
                splat.release()
        out = read_rgb(fbo, width, height)
        check(ctx, "glow pass (splat)")
        return out
    tex = _table_texture(ctx, table)
    prog = program(ctx, vertex="fullscreen.vert", fragment="glow.frag", defines=_table_defines(table))
    try:
        return fullscreen_lights_pass(ctx, prog, cam, width, height, lights, intensity, "glow pass (fullscreen)",
                                      "glow", lambda p: _table_uniforms(p, tex, table))
    finally:
        tex.release()


def render_glow_sun(ctx: moderngl.Context, table, cam: CameraSpec, lights: np.ndarray, intensity: np.ndarray,
                    width: int, height: int) -> np.ndarray:
    """(height, width, 3) glow of the density-independent model (:mod:`fastpath.beyond.glow_sun`), whole rays."""
    K = table.K
    prog = program(ctx, vertex="fullscreen.vert", fragment="glow_sun.frag", defines={"K_MAX": K, "V_MIN": f"{V_MIN:e}"})
    n_xi, n_a = table.G.shape[1:]
    tex = ctx.texture((n_a, n_xi * (K + 1)), 1, data=table.G.astype(np.float32).tobytes(), dtype="f4")
    tex.filter = (moderngl.NEAREST, moderngl.NEAREST)

    def uniforms(p):
        p["sigma_t"].value = tuple(float(x) for x in table.sigma_t)
        p["coeffs"].value = tuple(float(x) for x in table.coeffs.reshape(-1))
        p["n_xi"].value = n_xi
        p["G"].value = 0
        tex.use(0)

    try:
        return fullscreen_lights_pass(ctx, prog, cam, width, height, lights, intensity, "glow pass (sun2005)",
                                      "glow", uniforms)
    finally:
        tex.release()


def render_split_glow(ctx: moderngl.Context, table: GlowTable, cam: CameraSpec, lights: np.ndarray,
                      intensity: np.ndarray, width: int, height: int, cloud: tuple, cloud_scale: int = 1,
                      name: str = "glow", shadow: ShadowedGlow | None = None,
                      air_box: tuple | None = None, ground: tuple | None = None) -> np.ndarray:
    """(height, width, 3) glow radiance split at the cloud (:class:`GlowSplat` with ``cloud``, ``cloud_scale``,
    ``shadow``, ``air_box`` and ``ground``), W km⁻² sr⁻¹, into the pooled target ``name``."""
    return render_split_glows(ctx, [(table, lights, intensity, shadow)], cam, width, height, cloud, cloud_scale,
                              name, air_box, ground)


def render_split_glows(ctx: moderngl.Context, passes: list[tuple], cam: CameraSpec, width: int, height: int,
                       cloud: tuple, cloud_scale: int = 1, name: str = "glow",
                       air_box: tuple | None = None, ground: tuple | None = None) -> np.ndarray:
    """The sum of :func:`render_split_glow` over ``passes`` of (table, lights, intensity, shadow or None[, normals
    or None]), in one target and one read-back (``normals``, ``air_box``, ``ground``: see :class:`GlowSplat`)."""
    with _splats(ctx, passes, cam, width, height, cloud, cloud_scale, air_box, ground) as splats:
        _, fbo = _draw_splats(ctx, splats, width, height, name)
        out = read_rgb(fbo, width, height)
        check(ctx, "glow pass (split at the cloud)")
        return out


def render_glow_frame(ctx: moderngl.Context, fine: list[tuple], coarse: list[tuple], cam: CameraSpec, width: int,
                      height: int, cloud: tuple, scale: int, name: str = "glow",
                      air_box: tuple | None = None, ground: tuple | None = None) -> np.ndarray:
    """(height, width, 3) W km⁻² sr⁻¹: the ``fine`` passes (as :func:`render_split_glows`) plus the ``coarse``
    ones drawn at 1/``scale`` (:func:`coarse_size`, ``cloud_scale`` = ``scale``) and added bilinearly
    upsampled, all on the GPU with one read-back (``upsample_add.frag``; :func:`upsample` is its oracle:
    the sum equals ``render_split_glows(fine) + upsample(render_split_glows(coarse))``; ``air_box``, ``ground``:
    see :class:`GlowSplat`)."""
    if not coarse or scale == 1:
        return render_split_glows(ctx, fine + coarse, cam, width, height, cloud, 1, name, air_box, ground)
    cw, ch = coarse_size(width, height, scale)
    with _splats(ctx, coarse, cam, cw, ch, cloud, scale, air_box, ground) as coarse_splats, \
            _splats(ctx, fine, cam, width, height, cloud, 1, air_box, ground) as fine_splats:
        c_tex, _ = _draw_splats(ctx, coarse_splats, cw, ch, name + "_coarse")
        _, fbo = _draw_splats(ctx, fine_splats, width, height, name)
        fbo.use()
        prog = program(ctx, vertex="fullscreen.vert", fragment="upsample_add.frag")
        prog["coarse"].value = 0
        prog["scale"].value = int(scale)
        prog["fine_size"].value = (int(width), int(height))
        c_tex.use(0)
        vao = ctx.vertex_array(prog, [])
        try:
            ctx.enable(moderngl.BLEND)
            ctx.blend_equation = moderngl.FUNC_ADD
            ctx.blend_func = moderngl.ONE, moderngl.ONE, moderngl.ZERO, moderngl.ONE
            vao.render(moderngl.TRIANGLES, vertices=3)
            ctx.disable(moderngl.BLEND)
        finally:
            vao.release()
        out = read_rgb(fbo, width, height)
        check(ctx, "glow pass (fine and coarse, split at the cloud)")
        return out


@contextmanager
def _splats(ctx: moderngl.Context, passes: list[tuple], cam: CameraSpec, width: int, height: int, cloud: tuple,
            cloud_scale: int, air_box: tuple | None = None, ground: tuple | None = None):
    """The :class:`GlowSplat` of each (table, lights, intensity, shadow[, normals]) pass, released on exit."""
    splats = []
    try:
        for table, lights, intensity, shadow, *rest in passes:
            splats.append(GlowSplat(ctx, table, cam, lights, intensity, width, height, cloud=cloud,
                                    cloud_scale=cloud_scale, shadow=shadow, normals=rest[0] if rest else None,
                                    air_box=air_box, ground=ground))
        yield splats
    finally:
        for splat in splats:
            splat.release()


def _draw_splats(ctx: moderngl.Context, splats: list, width: int, height: int, name: str):
    """Clear the pooled float target ``name`` and add every splat's glow to it: its (texture, framebuffer)."""
    tex, fbo = float_target(ctx, width, height, name)
    fbo.use()
    fbo.clear(0.0, 0.0, 0.0, 0.0)
    for splat in splats:
        splat.draw(target=fbo)
    return tex, fbo


COARSE_MIN_WIDTH = 120
"""A coarse pass keeps at least this many pixels across the frame: a smooth light's detail is angular, and at
the studies' 32–45 px a 6× pass would have 6–8 (:func:`coarse_scale`). Chosen by comparing coarse passes
with full resolution on tiny at 720 px."""


def coarse_scale(width: int, scale: int, min_width: int = COARSE_MIN_WIDTH) -> int:
    """The coarse factor a frame ``width`` pixels wide uses for a requested ``scale``: at most ``scale``, at
    least 1, and no coarser than ``min_width`` pixels across."""
    return max(1, min(int(scale), int(width) // int(min_width)))


def coarse_size(width: int, height: int, scale: int) -> tuple[int, int]:
    """The size of a coarse pass 1/``scale`` of (width, height), rounded up."""
    return -(-width // scale), -(-height // scale)


def upsample(img: np.ndarray, width: int, height: int, scale: int) -> np.ndarray:
    """(height, width, 3) from a coarse (⌈height/s⌉, ⌈width/s⌉, 3) pass by bilinear interpolation at the
    fine pixels' centres (edges clamped). Separable: rows, then columns (faster than map_coordinates).
    The oracle of ``upsample_add.frag`` (:func:`render_glow_frame`), which does it in the frame's pass."""
    if scale == 1:
        return img

    def axis(n_fine: int, n_coarse: int):
        x = np.clip((np.arange(n_fine) + 0.5) / scale - 0.5, 0.0, n_coarse - 1.0)
        i0 = np.minimum(np.floor(x).astype(np.int64), max(n_coarse - 2, 0))
        i1 = np.minimum(i0 + 1, n_coarse - 1)
        return i0, i1, (x - i0).astype(np.float32)

    y0, y1, ay = axis(height, img.shape[0])
    x0, x1, ax = axis(width, img.shape[1])
    c = img.astype(np.float32, copy=False)
    rows = c[y0] * (1.0 - ay)[:, None, None] + c[y1] * ay[:, None, None]
    out = rows[:, x0] * (1.0 - ax)[None, :, None] + rows[:, x1] * ax[None, :, None]
    return out.astype(img.dtype, copy=False)
