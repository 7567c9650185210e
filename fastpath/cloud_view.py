"""The view pass: cloud billboards back to front, with each source's glow at its depth (paper §4.2).

Every leaf metaball is a camera-facing billboard (``billboard.vert/.frag``)
that multiplies what lies behind it by its attenuation ratio
α_j = exp(−κ q_j ∫f dl) and adds S_j (1 − α_j) e^{−σ_air t}: blending
dst = src + α dst, drawn in decreasing distance from the eye, into an RGBA32F
target cleared to (0, 0, 0, 1), whose alpha ends as the cloud's transmittance
along each pixel's ray.

Composition with the glow (§4.1): the glow of source k is added to the target
when the back-to-front sequence reaches the source's distance, so the
billboards in front of the source attenuate it pixel by pixel (a source
behind the cloud's edge keeps its glow beside the edge) and those behind it
do not. This places all of a source's glow at the source's distance along
the view ray, where most of it comes from (the table integrates within T of
the source). What the paper's table ignores and we keep ignoring: the
cloud's extinction *between the source and the scattering air* (glow from a
source inside the cloud is too bright) and the air's in-scattering inside
the cloud beyond the source's distance; both are measured against the
Mitsuba reference, which has them.
"""

from __future__ import annotations

import moderngl
import numpy as np

from scene import CameraSpec

from .cloud_textures import chord_defines
from .gl_util import check, float_target, read_rgb, set_camera
from .shaders import program


def eye_distance_order(points: np.ndarray, eye: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices sorting ``points`` from far to near the eye, and the sorted distances."""
    d = np.linalg.norm(points - eye, axis=1)
    order = np.argsort(-d, kind="stable")
    return order, d[order]


def near_eye(cam: CameraSpec, centres: np.ndarray, radius) -> np.ndarray:
    """Metaballs drawn with the exact per-pixel program (``NEAR_EYE 1``): the eye is in or near the sphere,
    or its tangent square reaches the eye's plane (a billboard beside or behind the eye)."""
    from scene.camera import camera_frame
    rel = centres - np.asarray(cam.position, dtype=np.float64)
    d = np.linalg.norm(rel, axis=1)
    R = np.broadcast_to(radius, d.shape)
    near = d <= 1.1 * R
    hs = np.where(near, 0.0, R * d / np.sqrt(np.maximum(d * d - R * R, 1e-30)))
    return near | (rel @ camera_frame(cam).forward - 1.4143 * hs <= 1e-3 * np.maximum(d, 1.0))


def render_view(ctx: moderngl.Context, cam: CameraSpec, width: int, height: int, centres: np.ndarray,
                q: np.ndarray, radius, source_term: np.ndarray, kappa: float, sigma_air: np.ndarray,
                chord_tex: moderngl.Texture, glow=None, glow_positions: np.ndarray | None = None,
                target: str = "view") -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) radiance of billboards (+ glow when given) and (H, W) cloud transmittance to the eye.

    ``glow`` is a :class:`fastpath.glow.GlowSplat` whose sources are ordered
    far to near (``glow_positions`` in that order); ``radius`` is a scalar
    or one per metaball.
    """
    eye = np.asarray(cam.position, dtype=np.float64)
    n = len(q)
    order, dist = eye_distance_order(centres, eye) if n else (np.zeros(0, int), np.zeros(0))
    inst = np.empty((n, 8), dtype=np.float32)
    inst[:, :3], inst[:, 3] = centres[order], q[order]
    inst[:, 4:7], inst[:, 7] = source_term[order], np.broadcast_to(radius, (n,))[order]
    near = near_eye(cam, centres[order], np.broadcast_to(radius, (n,))[order]) if n else np.zeros(0, bool)
    progs = [program(ctx, vertex="billboard.vert", fragment="billboard.frag",
                     defines={**chord_defines(), "NEAR_EYE": k}) for k in (0, 1)]
    ibo = ctx.buffer(inst.tobytes() if n else bytes(32))
    tex, fbo = float_target(ctx, width, height, target)
    try:
        for prog in progs:
            set_camera(prog, cam, width, height)
            prog["kappa"].value = float(kappa)
            prog["sigma_air"].value = tuple(float(x) for x in sigma_air)
            if "chord_tex" in prog:
                prog["chord_tex"].value = 0
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 1.0)

        def billboards(lo: int, hi: int) -> None:
            if hi <= lo:
                return
            chord_tex.use(0)
            ctx.enable(moderngl.BLEND)
            ctx.blend_equation = moderngl.FUNC_ADD
            ctx.blend_func = moderngl.ONE, moderngl.SRC_ALPHA, moderngl.ZERO, moderngl.SRC_ALPHA
            # runs of the same program, in order
            cls = near[lo:hi]
            cuts = np.flatnonzero(np.diff(cls.astype(np.int8))) + 1
            for a, b in zip(np.concatenate([[0], cuts]), np.concatenate([cuts, [hi - lo]])):
                _render_range(ctx, progs[int(cls[a])], ibo, lo + int(a), lo + int(b))
            ctx.disable(moderngl.BLEND)

        drawn = 0
        if glow is not None and glow_positions is not None and len(glow_positions):
            gd = np.linalg.norm(glow_positions - eye, axis=1)
            for k in range(len(gd)):
                upto = int(np.searchsorted(-dist, -gd[k], side="right"))  # billboards farther than source k
                billboards(drawn, upto)
                drawn = max(drawn, upto)
                glow.draw(k, 1)
        billboards(drawn, n)
        data = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype=np.float32).reshape(height, width, 4)[::-1]
        check(ctx, "cloud view pass")
        return np.ascontiguousarray(data[..., :3]), np.ascontiguousarray(data[..., 3])
    finally:
        ibo.release()


def _render_range(ctx, prog, ibo, lo: int, hi: int) -> None:
    """Instances [lo, hi) of the billboard buffer: a VAO whose attributes start at instance ``lo``
    (moderngl has no base-instance draw)."""
    v = ctx.vertex_array(prog, [])
    try:
        v.bind(prog["in_centre_q"].location, "f", ibo, "4f", offset=lo * 32, stride=32, divisor=1)
        v.bind(prog["in_source_r"].location, "f", ibo, "4f", offset=lo * 32 + 16, stride=32, divisor=1)
        v.render(moderngl.TRIANGLE_STRIP, vertices=4, instances=hi - lo)
    finally:
        v.release()


def view_oracle(cam: CameraSpec, width: int, height: int, centres: np.ndarray, q: np.ndarray, radius: float,
                source_term: np.ndarray, kappa: float, sigma_air: np.ndarray, glow=None) -> tuple[np.ndarray, np.ndarray]:
    """NumPy oracle of :func:`render_view` (exact chords, same back-to-front order): radiance and transmittance.

    ``glow`` is ``(table, positions, intensities)`` or None; each source's glow
    (:func:`fastpath.glow_table.glow_lookup`) is attenuated by the billboards
    nearer to the eye than the source, as in the GL pass.
    """
    from scene.camera import pixel_directions
    from scene.field import segment_integral

    from .glow_table import glow_lookup

    eye = np.asarray(cam.position, dtype=np.float64)
    scaled = type(cam)(**{**vars(cam), "width": width, "height": height}) if (width, height) != (cam.width, cam.height) else cam
    dirs = pixel_directions(scaled).reshape(-1, 3)
    rel = centres - eye
    dist = np.linalg.norm(rel, axis=1)
    t = dirs @ rel.T                                               # (P, M)
    b = np.sqrt(np.maximum(dist[None, :] ** 2 - t * t, 0.0))
    tau = kappa * q[None, :] * segment_integral(b, -t, np.inf, radius)
    alpha = np.exp(-tau)
    emit = source_term[None, :, :] * (1.0 - alpha)[..., None] * np.exp(-dist[None, :, None] * sigma_air)
    # transmittance in front of each metaball: product of α of the nearer ones (ties: the GL order)
    order = np.argsort(-dist, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    a_sorted = alpha[:, order]                                     # far → near
    front = np.concatenate([np.cumprod(a_sorted[:, ::-1], axis=1)[:, ::-1][:, 1:], np.ones((len(dirs), 1))], axis=1)
    L = np.einsum("pm,pmc->pc", front, emit[:, order, :])
    if glow is not None:
        table, pos, inten = glow
        for xk, ik in zip(pos, inten):
            dk = np.linalg.norm(xk - eye)
            nearer = dist[order] < dk
            atten = np.prod(np.where(nearer[None, :], a_sorted, 1.0), axis=1)
            L += atten[:, None] * glow_lookup(table, eye, dirs, xk[None], ik[None])
    return L.reshape(height, width, 3), np.prod(alpha, axis=1).reshape(height, width)
