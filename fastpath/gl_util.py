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
