"""The one camera convention both renderers use.

Pinhole camera with a vertical field of view. Image coordinates: column i from
the left (0 … width−1), row j from the **top** (0 … height−1), i.e. row 0 is
the top row of the stored image (as in EXR and PNG). The ray of pixel (i, j)
goes from the eye through the pixel centre at continuous image coordinates
(x, y) = (i + 0.5, j + 0.5):

    d(x, y) ∝ f + (2x/W − 1) · tan(fov/2) · (W/H) · r + (1 − 2y/H) · tan(fov/2) · u

with f the forward axis, r = normalise(f × up) the right axis and u = r × f the
true up axis (world frame right-handed, z up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .spec import CameraSpec


@dataclass(frozen=True)
class CameraFrame:
    """Orthonormal camera frame and image geometry derived from a CameraSpec."""

    origin: np.ndarray
    """Eye position, km."""
    forward: np.ndarray
    """Unit viewing direction f."""
    right: np.ndarray
    """Unit right axis r."""
    up: np.ndarray
    """Unit up axis u (image rows go against it)."""
    tan_half_fov: float
    """tan(fov_y / 2)."""
    aspect: float
    """width / height."""
    width: int
    height: int


def camera_frame(cam: CameraSpec) -> CameraFrame:
    o = np.asarray(cam.position, dtype=np.float64)
    f = np.asarray(cam.look_at, dtype=np.float64) - o
    f /= np.linalg.norm(f)
    r = np.cross(f, np.asarray(cam.up, dtype=np.float64))
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    return CameraFrame(o, f, r, u, math.tan(math.radians(cam.fov_deg) / 2), cam.width / cam.height,
                       cam.width, cam.height)


def directions_at(cam: CameraSpec, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Unit ray directions through continuous image points (x right, y down, in pixels)."""
    fr = camera_frame(cam)
    sx = (2.0 * np.asarray(x, dtype=np.float64) / fr.width - 1.0) * fr.tan_half_fov * fr.aspect
    sy = (1.0 - 2.0 * np.asarray(y, dtype=np.float64) / fr.height) * fr.tan_half_fov
    d = fr.forward + sx[..., None] * fr.right + sy[..., None] * fr.up
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def pixel_directions(cam: CameraSpec) -> np.ndarray:
    """(height, width, 3) unit directions through every pixel centre."""
    j, i = np.meshgrid(np.arange(cam.height), np.arange(cam.width), indexing="ij")
    return directions_at(cam, i + 0.5, j + 0.5)


def project(cam: CameraSpec, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Project world points to continuous image coordinates.

    Returns ``(xy, depth)``: xy (N, 2) in pixels (x right, y down; pixel (i, j)
    covers [i, i+1) × [j, j+1)), depth (N,) along the forward axis in km
    (≤ 0 means behind the eye; xy is then meaningless).
    """
    fr = camera_frame(cam)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3) - fr.origin
    z = p @ fr.forward
    with np.errstate(divide="ignore", invalid="ignore"):
        sx = (p @ fr.right) / (z * fr.tan_half_fov * fr.aspect)
        sy = (p @ fr.up) / (z * fr.tan_half_fov)
    x = (sx + 1.0) * 0.5 * fr.width
    y = (1.0 - sy) * 0.5 * fr.height
    return np.stack([x, y], axis=-1), z


def far_from_points(cam: CameraSpec, points: np.ndarray, radius_px: float) -> np.ndarray:
    """(height, width) mask of pixels whose centre is more than ``radius_px`` from every point's projection.

    Points behind the eye are ignored. Used to leave out the pixels next to a
    point source, where one ray per pixel and the pixel footprint differ most.
    """
    xy, depth = project(cam, points)
    j, i = np.meshgrid(np.arange(cam.height) + 0.5, np.arange(cam.width) + 0.5, indexing="ij")
    mask = np.ones((cam.height, cam.width), dtype=bool)
    for (x, y), z in zip(xy, depth):
        if z > 0:
            mask &= np.hypot(i - x, j - y) > radius_px
    return mask


def _catmull_rom(points: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Uniform Catmull–Rom spline through ``points`` (K, 3) at parameters u ∈ [0, 1] (end points repeated)."""
    p = np.concatenate([points[:1], points, points[-1:]])
    K = len(points)
    x = np.clip(u, 0.0, 1.0) * (K - 1)
    i = np.minimum(np.floor(x).astype(int), K - 2)
    t = (x - i)[:, None]
    p0, p1, p2, p3 = p[i], p[i + 1], p[i + 2], p[i + 3]
    return 0.5 * (2 * p1 + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t**2 + (-p0 + 3 * p1 - 3 * p2 + p3) * t**3)


def camera_path(scene) -> list[CameraSpec]:
    """The cameras of the scene's animation, one per frame (paper §4.3); [scene.camera] without key frames.

    Eye and look-at follow Catmull–Rom splines through the key frames, passing
    through every key frame; frame f is at parameter f / (frames − 1).
    """
    anim = scene.animation
    if not anim.keyframes:
        return [scene.camera]
    pos = np.array([k.position for k in anim.keyframes], dtype=np.float64)
    look = np.array([k.look_at for k in anim.keyframes], dtype=np.float64)
    u = np.linspace(0.0, 1.0, anim.frames) if anim.frames > 1 else np.zeros(1)
    P, L = _catmull_rom(pos, u), _catmull_rom(look, u)
    return [replace(scene.camera, position=tuple(map(float, p)), look_at=tuple(map(float, l))) for p, l in zip(P, L)]
