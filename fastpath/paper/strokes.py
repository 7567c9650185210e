"""The strokes layer: every segment drawn as a line of its pixel width (paper §3).

A segment of linear intensity I(λ) (W sr⁻¹ km⁻¹, branching ratio and user
colour included, :mod:`scene.strokes`) drawn w pixels wide at depth z covers
w · 2 z tan(fov/2) / H km across, so its radiance is
L = I exp(−σ_t,air r) / (w · 2 z tan(fov/2)/H), W km⁻² sr⁻¹: the line carries
its power whatever width it is drawn at. Overlaps (joints, branches) blend by
MAX so a joint is not counted twice. This layer is separate from the glow: the
Mitsuba reference cannot see the channels (its point lights are not hit).
"""

from __future__ import annotations

import moderngl
import numpy as np

from scene import CameraSpec
from scene.strokes import Segments

from fastpath.core.gl_util import check, float_target, read_rgb, set_camera
from fastpath.core.programs import program


def render_strokes(ctx: moderngl.Context, seg: Segments, cam: CameraSpec, sigma_t: np.ndarray,
                   width: int, height: int, transmittance: np.ndarray | None = None) -> np.ndarray:
    """(height, width, 3) radiance of the lightning channels; ``transmittance`` (per segment) is the
    cloud's between the eye and the segment (default 1: no cloud)."""
    prog = program(ctx, vertex="strokes.vert", geometry="strokes.geom", fragment="strokes.frag")
    n = len(seg)
    verts = np.zeros((2 * n, 7), dtype=np.float32)
    verts[0::2, :3], verts[1::2, :3] = seg.p0, seg.p1
    vis = np.ones(n) if transmittance is None else np.asarray(transmittance, dtype=np.float64).reshape(n)
    verts[0::2, 3:6] = verts[1::2, 3:6] = seg.intensity * vis[:, None]
    # Width scales with the output resolution so that a stroke covers the same part of the image, but
    # not below 1 px: a thinner quad can miss every pixel centre and vanish. A 1 px quad covers one
    # sample per column, so the power (radiance ∝ 1/width) is still right.
    verts[0::2, 6] = verts[1::2, 6] = np.maximum(seg.width_px * (height / cam.height), 1.0)
    _, fbo = float_target(ctx, width, height, "strokes")
    vbo = ctx.buffer(verts.tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "3f 3f 1f", "in_pos", "in_intensity", "in_width")])
    try:
        set_camera(prog, cam, width, height)
        prog["sigma_t"].value = tuple(float(x) for x in sigma_t)
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        ctx.enable(moderngl.BLEND)
        ctx.blend_equation = moderngl.MAX
        ctx.blend_func = moderngl.ONE, moderngl.ONE
        vao.render(moderngl.LINES, vertices=2 * n)
        ctx.blend_equation = moderngl.FUNC_ADD
        ctx.disable(moderngl.BLEND)
        out = read_rgb(fbo, width, height)
        check(ctx, "strokes pass")
        return out
    finally:
        for o in (vao, vbo):
            o.release()
