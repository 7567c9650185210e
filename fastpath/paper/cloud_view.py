"""The view pass: cloud billboards back to front, with each source's glow at its depth (paper §4.2).

Every leaf metaball is a camera-facing billboard (``billboard.vert/.frag``)
that multiplies what lies behind it by its attenuation ratio
α_j = exp(−κ q_j ∫f dl) and adds S_j (1 − α_j) e^{−σ_air t}: blending
dst = src + α dst, drawn in decreasing distance from the eye, into an RGBA32F
target cleared to (0, 0, 0, 1), whose alpha ends as the cloud's transmittance
along each pixel's ray.

Composition with the glow (§4.1), per pixel: a second target composites
each billboard's distance d_j like its colour, giving D = Σ_j d_j (T_before,j −
T_after,j), so t̄ = D / (1 − T_c) is the mean depth at which the cloud
attenuates the pixel's ray (T_c its transmittance). The glow pass then splits
every source's glow integral at t̄ (two lookups of the same table: the
table's integral runs to the window's end, so a part of the ray is a
difference, ``glow_between`` in ``glow_common.glsl``): the air nearer than t̄
arrives whole, the air beyond it times T_c. This treats the cloud along a
ray as one thin layer at t̄; measured against placing all glow in front of,
behind, or at the depth of its source (``experiments cloud-study``). What
the paper's table ignores: the cloud's extinction *between the source and the
scattering air*; the renderer approximates it by one factor per source, the
cloud's transmittance from the source to the eye (:mod:`fastpath.renderer`).
"""

from __future__ import annotations

import moderngl
import numpy as np

from scene import CameraSpec

from fastpath.paper.cloud_textures import chord_defines
from fastpath.core.gl_util import check, set_camera
from fastpath.core.programs import program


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


_targets: dict[tuple, tuple] = {}


def _view_target(ctx: moderngl.Context, width: int, height: int, name: str):
    """Two RGBA32F attachments (colour + transmittance, depth moment) and their framebuffer, pooled like
    :func:`fastpath.core.gl_util.float_target`."""
    key = (id(ctx), name, width, height)
    if key not in _targets:
        tex = [ctx.texture((width, height), 4, dtype="f4") for _ in range(2)]
        for t in tex:
            t.filter = (moderngl.NEAREST, moderngl.NEAREST)
        _targets[key] = (tex, ctx.framebuffer(color_attachments=tex))
    return _targets[key]


def render_view(ctx: moderngl.Context, cam: CameraSpec, width: int, height: int, centres: np.ndarray,
                q: np.ndarray, radius, source_term: np.ndarray, kappa: float, sigma_air: np.ndarray,
                chord_tex: moderngl.Texture, glow=None, target: str = "view",
                impostors=None, layers: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) radiance of the billboards (+ the glow, split at the cloud's depth) and (H, W) cloud transmittance.

    ``glow`` is a callable ``glow(cloud_textures) -> (H, W, 3)`` that renders
    the glow against the cloud's colour and depth textures (the renderer
    passes one built on :class:`fastpath.paper.glow.GlowSplat`); ``radius`` is a
    scalar or one per metaball. ``impostors`` is ``(cache, centres, records)``
    of :class:`fastpath.paper.impostors.ImpostorCache`: textured squares drawn
    among the billboards in the same back-to-front order (by centre distance).
    ``layers``, if given, receives ``"cloud"``: the billboards' radiance before the glow is added.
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
    # one back-to-front sequence of kinds: 0 billboard, 1 near-eye billboard, 2 impostor
    kind = near.astype(np.int8)
    m = 0
    if impostors is not None and len(impostors[1]):
        cache, ic, rec = impostors
        iorder, idist = eye_distance_order(ic, eye)
        m = len(iorder)
        merged = np.argsort(-np.concatenate([dist, idist]), kind="stable")
        kind = np.concatenate([kind, np.full(m, 2, np.int8)])[merged]
        ibuf = ctx.buffer(np.ascontiguousarray(rec[iorder]).tobytes())
        iprog = cache.draw_program(cam, width, height, sigma_air)
    ibo = ctx.buffer(inst.tobytes() if n else bytes(32))
    tex, fbo = _view_target(ctx, width, height, target)
    try:
        for prog in progs:
            set_camera(prog, cam, width, height)
            prog["kappa"].value = float(kappa)
            prog["sigma_air"].value = tuple(float(x) for x in sigma_air)
            if "chord_tex" in prog:
                prog["chord_tex"].value = 0
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 1.0)
        if n + m:
            chord_tex.use(0)
            if m:
                cache.bind_textures()
            ctx.enable(moderngl.BLEND)
            ctx.blend_equation = moderngl.FUNC_ADD
            ctx.blend_func = moderngl.ONE, moderngl.SRC_ALPHA, moderngl.ZERO, moderngl.SRC_ALPHA
            # runs of the same program, in back-to-front order; each run is consecutive in its own buffer
            cuts = np.flatnonzero(np.diff(kind)) + 1
            pos = [0, 0]  # next billboard, next impostor
            for a, b in zip(np.concatenate([[0], cuts]), np.concatenate([cuts, [len(kind)]])):
                k = int(kind[a])
                if k == 2:
                    _render_impostors(ctx, iprog, ibuf, pos[1], pos[1] + int(b - a))
                    pos[1] += int(b - a)
                else:
                    _render_range(ctx, progs[k], ibo, pos[0], pos[0] + int(b - a))
                    pos[0] += int(b - a)
            ctx.disable(moderngl.BLEND)
        data = np.frombuffer(fbo.read(components=4, dtype="f4", attachment=0), dtype=np.float32)
        data = data.reshape(height, width, 4)[::-1]
        check(ctx, "cloud view pass")
        colour, trans = np.ascontiguousarray(data[..., :3]), np.ascontiguousarray(data[..., 3])
        if layers is not None:
            layers["cloud"] = colour
        if glow is not None:
            colour = colour + glow(tex)
        return colour, trans
    finally:
        ibo.release()
        if m:
            ibuf.release()


def _render_impostors(ctx, prog, buf, lo: int, hi: int) -> None:
    """Impostors [lo, hi) of the impostor buffer (records of :meth:`ImpostorCache.instances`)."""
    v = ctx.vertex_array(prog, [])
    try:
        v.bind(prog["in_centre_hs"].location, "f", buf, "4f", offset=lo * 48, stride=48, divisor=1)
        v.bind(prog["in_made"].location, "f", buf, "4f", offset=lo * 48 + 16, stride=48, divisor=1)
        if "in_fade" in prog:  # compiled out without a crossfade
            v.bind(prog["in_fade"].location, "f", buf, "1f", offset=lo * 48 + 32, stride=48, divisor=1)
        v.render(moderngl.TRIANGLE_STRIP, vertices=4, instances=hi - lo)
    finally:
        v.release()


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

