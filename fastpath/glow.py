"""The glow pass on the GPU: one full-screen pass evaluating Eqs. 6–7 per pixel (paper §4.1).

Sources (positions, intensities) live in shader storage buffers, so 50 to
5000 of them cost one loop per pixel. The table J = v · I_l
(:mod:`fastpath.glow_table`) is an RGBA32F texture read with ``texelFetch``
and interpolated bilinearly in float32 in the shader, rather than by the
texture unit: hardware filtering weights have as little as 8 fractional bits
on some GPUs, which alone would exceed the 1e-4 agreement with the NumPy
oracle; the cost is four fetches per source and pixel.
"""

from __future__ import annotations

import moderngl
import numpy as np

from scene import CameraSpec

from .gl_util import check, float_target, read_rgb, set_camera
from .glow_table import GlowTable, V_MIN
from .shaders import program


def _vec4(a: np.ndarray) -> bytes:
    a = np.asarray(a, dtype=np.float32).reshape(-1, 3)
    return np.concatenate([a, np.zeros((len(a), 1), np.float32)], axis=1).tobytes()


def render_glow(ctx: moderngl.Context, table: GlowTable, cam: CameraSpec, lights: np.ndarray,
                intensity: np.ndarray, width: int, height: int) -> np.ndarray:
    """(height, width, 3) glow radiance, W km⁻² sr⁻¹."""
    prog = program(ctx, vertex="fullscreen.vert", fragment="glow.frag",
                   defines={"V_MIN": f"{V_MIN:e}", "QUADRATIC_V": int(table.spacing == "quadratic")})
    J = np.zeros(table.J.shape[:2] + (4,), dtype=np.float32)
    J[..., :3] = table.J
    tex = ctx.texture((table.n_u, table.n_v), 4, data=J.tobytes(), dtype="f4")
    tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
    n = len(lights)
    pos = ctx.buffer(_vec4(lights) if n else np.zeros(4, np.float32).tobytes())
    pw = ctx.buffer(_vec4(intensity) if n else np.zeros(4, np.float32).tobytes())
    _, fbo = float_target(ctx, width, height, "glow")
    vao = ctx.vertex_array(prog, [])
    try:
        set_camera(prog, cam, width, height)
        prog["n_lights"].value = n
        prog["T"].value = float(table.T)
        prog["sigma_t"].value = tuple(float(x) for x in table.sigma_t)
        prog["table"].value = 0
        tex.use(0)
        pos.bind_to_storage_buffer(0)
        pw.bind_to_storage_buffer(1)
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        ctx.disable(moderngl.BLEND)
        vao.render(moderngl.TRIANGLES, vertices=3)
        out = read_rgb(fbo, width, height)
        check(ctx, "glow pass")
        return out
    finally:
        for o in (vao, pw, pos, tex):
            o.release()
