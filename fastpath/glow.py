"""The glow pass on the GPU: Eqs. 6–7 per pixel (paper §4.1).

Two forms with the same per-source term (``glow_common.glsl``):

* ``fullscreen`` — the paper's: one full-screen pass, each pixel loops over all
  sources (in shader storage buffers);
* ``splat`` (default) — each source is drawn as a quad bounding the image of
  the cone of rays that pass within v < T of it (outside it the table is zero,
  Eq. 5's domain), blended additively into a float32 target. Same image up to
  float32 summation order; the cost scales with the area the sources cover
  instead of sources × pixels.

The table J = v · I_l (:mod:`fastpath.glow_table`) is an RGBA32F texture read
with ``texelFetch`` and interpolated bilinearly in float32 in the shader rather
than by the texture unit: hardware filtering weights have as little as 8
fractional bits on some GPUs, which alone would exceed the 1e-4 agreement with
the NumPy oracle; the cost is four fetches per source and pixel.
"""

from __future__ import annotations

import moderngl
import numpy as np

from scene import CameraSpec

from .gl_util import check, float_target, fullscreen_lights_pass, read_rgb, set_camera
from .glow_table import V_MIN, GlowTable
from .shaders import program

METHODS = ("splat", "fullscreen")


def _table_uniforms(prog, tex, table: GlowTable) -> None:
    prog["T"].value = float(table.T)
    prog["sigma_t"].value = tuple(float(x) for x in table.sigma_t)
    prog["table"].value = 0
    tex.use(0)


def _table_texture(ctx: moderngl.Context, table: GlowTable) -> moderngl.Texture:
    """The table J as an RGBA32F texture, read with texelFetch (see the module docstring)."""
    J = np.zeros(table.J.shape[:2] + (4,), dtype=np.float32)
    J[..., :3] = table.J
    tex = ctx.texture((table.n_u, table.n_v), 4, data=J.tobytes(), dtype="f4")
    tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
    return tex


def _table_defines(table: GlowTable) -> dict:
    return {"V_MIN": f"{V_MIN:e}", "QUADRATIC_V": int(table.spacing == "quadratic")}


class GlowSplat:
    """The splat glow of a set of sources, drawable source by source into the bound framebuffer.

    With ``cloud`` = (colour texture, depth texture) of the cloud's view pass
    (:mod:`fastpath.cloud_view`), each pixel's glow is split at the cloud's
    mean extinction depth and the part behind it is attenuated by the cloud.
    ``cloud_scale`` = s draws a coarse pass: the target (``width`` × ``height``)
    has 1/s of the cloud textures' resolution, and pixel (x, y) reads the
    cloud's texel (s x + s/2, s y + s/2) (:func:`upsample` brings it back).
    """

    def __init__(self, ctx: moderngl.Context, table: GlowTable, cam: CameraSpec, lights: np.ndarray,
                 intensity: np.ndarray, width: int, height: int, cloud: tuple | None = None, cloud_scale: int = 1):
        self.ctx = ctx
        self.cloud = cloud
        defines = {**_table_defines(table), "CLOUD_SPLIT": int(cloud is not None), "CLOUD_SCALE": int(cloud_scale)}
        self.tex = _table_texture(ctx, table)
        self.prog = program(ctx, vertex="glow_splat.vert", geometry="glow_splat.geom", fragment="glow_splat.frag",
                            defines=defines)
        n = len(lights)
        data = np.concatenate([np.asarray(lights, np.float32).reshape(-1, 3),
                               np.asarray(intensity, np.float32).reshape(-1, 3)], axis=1)
        self.vbo = ctx.buffer(data.tobytes() if n else bytes(24))
        self.vao = ctx.vertex_array(self.prog, [(self.vbo, "3f 3f", "in_pos", "in_power")])
        self.n = n
        set_camera(self.prog, cam, width, height)
        _table_uniforms(self.prog, self.tex, table)
        if cloud is not None:
            self.prog["cloud_colour"].value = 1
            self.prog["cloud_depth"].value = 2

    def draw(self, first: int = 0, count: int | None = None) -> None:
        """Add the glow of sources [first, first + count) to the bound target (RGB added, alpha kept)."""
        count = self.n - first if count is None else count
        if count <= 0:
            return
        ctx = self.ctx
        self.tex.use(0)
        if self.cloud is not None:
            self.cloud[0].use(1)
            self.cloud[1].use(2)
        ctx.enable(moderngl.BLEND)
        ctx.blend_equation = moderngl.FUNC_ADD
        ctx.blend_func = moderngl.ONE, moderngl.ONE, moderngl.ZERO, moderngl.ONE
        self.vao.render(moderngl.POINTS, vertices=count, first=first)
        ctx.disable(moderngl.BLEND)

    def release(self) -> None:
        for o in (self.vao, self.vbo, self.tex):
            o.release()


def render_glow(ctx: moderngl.Context, table: GlowTable, cam: CameraSpec, lights: np.ndarray,
                intensity: np.ndarray, width: int, height: int, method: str = "splat") -> np.ndarray:
    """(height, width, 3) glow radiance, W km⁻² sr⁻¹."""
    if method not in METHODS:
        raise ValueError(f"method = {method!r}: must be one of {METHODS}")
    _, fbo = float_target(ctx, width, height, "glow")
    fbo.use()
    fbo.clear(0.0, 0.0, 0.0, 0.0)
    n = len(lights)
    if method == "splat":
        if n:
            splat = GlowSplat(ctx, table, cam, lights, intensity, width, height)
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
    """(height, width, 3) glow of the density-independent model (:mod:`fastpath.glow_sun`), whole rays."""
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
                      name: str = "glow") -> np.ndarray:
    """(height, width, 3) glow radiance split at the cloud (:class:`GlowSplat` with ``cloud`` and
    ``cloud_scale``), W km⁻² sr⁻¹, into the pooled target ``name``."""
    splat = GlowSplat(ctx, table, cam, lights, intensity, width, height, cloud=cloud, cloud_scale=cloud_scale)
    _, fbo = float_target(ctx, width, height, name)
    try:
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        splat.draw()
        out = read_rgb(fbo, width, height)
        check(ctx, "glow pass (split at the cloud)")
        return out
    finally:
        splat.release()


def coarse_size(width: int, height: int, scale: int) -> tuple[int, int]:
    """The size of a coarse pass 1/``scale`` of (width, height), rounded up."""
    return -(-width // scale), -(-height // scale)


def upsample(img: np.ndarray, width: int, height: int, scale: int) -> np.ndarray:
    """(height, width, 3) from a coarse (⌈height/s⌉, ⌈width/s⌉, 3) pass by bilinear interpolation at the
    fine pixels' centres (edges clamped)."""
    if scale == 1:
        return img
    from scipy.ndimage import map_coordinates
    y = (np.arange(height) + 0.5) / scale - 0.5
    x = (np.arange(width) + 0.5) / scale - 0.5
    yy, xx = np.meshgrid(y, x, indexing="ij")
    return np.stack([map_coordinates(img[..., c], [yy, xx], order=1, mode="nearest") for c in range(img.shape[-1])],
                    axis=-1).astype(img.dtype)
