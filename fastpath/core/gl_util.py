"""Small helpers around moderngl: camera uniforms, float targets, read-back in the scene's row order."""

from __future__ import annotations

import moderngl
import numpy as np

from scene import CameraSpec
from scene.camera import camera_frame


class GLError(RuntimeError):
    """OpenGL reported an error (never swallowed)."""


def check(ctx: moderngl.Context, what: str) -> None:
    err = ctx.error
    if err != "GL_NO_ERROR":
        raise GLError(f"{what}: {err}")


def set_camera(prog, cam: CameraSpec, width: int, height: int) -> None:
    """Uniforms of camera.glsl: the frame of scene.camera at this resolution."""
    fr = camera_frame(cam)
    values = {"cam_eye": fr.origin, "cam_forward": fr.forward, "cam_right": fr.right, "cam_up": fr.up,
              "cam_tan_half": fr.tan_half_fov, "cam_aspect": width / height, "cam_size": (width, height)}
    for name, v in values.items():
        if name in prog:
            prog[name].value = tuple(float(x) for x in np.atleast_1d(v)) if np.ndim(v) else float(v)


_targets: dict[tuple, tuple] = {}


def float_target(ctx: moderngl.Context, width: int, height: int, name: str = "main"):
    """An RGBA32F colour texture and its framebuffer, kept per (context, name, size).

    Targets are pooled rather than released after each pass: moderngl
    re-binds the previously bound framebuffer when it creates one, and a
    released one there raises GL_INVALID_OPERATION.
    """
    key = (id(ctx), name, width, height)
    if key not in _targets:
        tex = ctx.texture((width, height), 4, dtype="f4")
        _targets[key] = (tex, ctx.framebuffer(color_attachments=[tex]))
    return _targets[key]


def read_rgb(fbo, width: int, height: int) -> np.ndarray:
    """(height, width, 3) float32 with row 0 at the top (GL's row 0 is the bottom)."""
    data = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype=np.float32).reshape(height, width, 4)
    return np.ascontiguousarray(data[::-1, :, :3])


def vec4_bytes(a) -> bytes:
    """(n, 3) floats as std430 vec4s (w = 0) for a shader storage buffer."""
    a = np.asarray(a, dtype=np.float32).reshape(-1, 3)
    return np.concatenate([a, np.zeros((len(a), 1), np.float32)], axis=1).tobytes()


def fullscreen_lights_pass(ctx: moderngl.Context, prog, cam: CameraSpec, width: int, height: int,
                           lights: np.ndarray, intensity: np.ndarray, what: str, target: str,
                           uniforms=None) -> np.ndarray:
    """One full-screen pass of ``prog`` (fullscreen.vert + a fragment shader over the point sources in
    storage buffers 0 = positions, 1 = intensities, uniform ``n_lights``) into a float target: (H, W, 3).
    ``uniforms(prog)`` sets the pass's own uniforms and binds its textures."""
    n = len(lights)
    pos = ctx.buffer(vec4_bytes(lights) if n else bytes(16))
    pw = ctx.buffer(vec4_bytes(intensity) if n else bytes(16))
    vao = ctx.vertex_array(prog, [])
    _, fbo = float_target(ctx, width, height, target)
    try:
        set_camera(prog, cam, width, height)
        prog["n_lights"].value = n
        if uniforms is not None:
            uniforms(prog)
        pos.bind_to_storage_buffer(0)
        pw.bind_to_storage_buffer(1)
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        ctx.disable(moderngl.BLEND)
        vao.render(moderngl.TRIANGLES, vertices=3)
        out = read_rgb(fbo, width, height)
        check(ctx, what)
        return out
    finally:
        for o in (vao, pw, pos):
            o.release()
