"""Cloud optical depth from a point source to metaballs: two GPU kernels and their NumPy oracle.

τ(r) = κ_c ∫_0^r ρ_c(l) dl between source k and metaball j (Eq. 10); the
attenuation ratio is exp(−τ).

* ``splat`` — the paper's way (§4.2, Fig. 3a): a cube of six 90° faces around
  the source; the metaballs are splatted onto the faces as billboards carrying
  their cumulative density (:mod:`fastpath.paper.cloud_textures`), and the value at
  each metaball's centre is read back. The paper multiplies attenuation ratios
  in distance order, reading the frame buffer after each metaball; here the
  same ordering comes from *distance shells*: the layered target has
  6 × SHELLS layers, a billboard adds its optical depth (exp of a sum = product
  of the ratios) to the layer of its face and shell, and a compute pass reads,
  for each metaball, the shells in front of it plus the fraction of its own
  shell ahead of it (own deposit replaced by its exact half chord). Both
  differ from the exact integral by the billboard approximation (a metaball's
  whole chord counts once it is in front), the shell ordering and the face
  resolution; the occluders are the metaballs of the source's octree cut, so
  the LOD coarsens the occluders too, as in the paper.
* ``raymarch`` — a compute shader marching a density volume (the field
  sampled on a grid, trilinear) from the source to each metaball's centre;
  independent of the cut's occluders (it sees the full-resolution field).

:func:`optical_depth_oracle` is the exact line integral through the same
metaballs (:func:`scene.field.line_integral`).
"""

from __future__ import annotations

import moderngl
import numpy as np

from fastpath.core.gl_util import check
from fastpath.core.programs import program
from scene.settings import KernelSettings


def optical_depth_sorted_billboards(source: np.ndarray, targets: np.ndarray, centres: np.ndarray, q: np.ndarray,
                                    radius, kappa: float, own: np.ndarray | None = None) -> np.ndarray:
    """The paper's own readback, exactly (NumPy, small N): billboards sorted by distance from the source,
    the frame buffer read at each metaball's centre before its own billboard is drawn.

    So τ_j = Σ over metaballs i nearer the source than j of κ q_i C_i(b_ij), the *whole* chord of i along
    the ray to j (ahead of the source), whether or not that chord lies in front of j. ``own[j]`` is the
    index of target j among the metaballs (excluded from its own sum). A reference for what the shells of
    :class:`SplatKernel` approximate; :func:`optical_depth_oracle` is the exact integral both approximate.
    """
    from scene.field import segment_integral

    c = np.asarray(centres, dtype=np.float64)
    Rm = np.broadcast_to(np.asarray(radius, dtype=np.float64), (len(c),))
    r_i = np.linalg.norm(c - source, axis=1)
    out = np.zeros(len(targets))
    for j, x in enumerate(np.asarray(targets, dtype=np.float64)):
        d = x - source
        L = np.linalg.norm(d)
        d = d / max(L, 1e-300)
        rel = c - source
        t = rel @ d
        b = np.sqrt(np.maximum(np.sum(rel * rel, axis=1) - t * t, 0.0))
        front = r_i < L
        if own is not None:
            front[own[j]] = False
        out[j] = kappa * np.sum(q[front] * segment_integral(b[front], -t[front], np.inf, Rm[front]))
    return out


FACE_FWD = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64)
FACE_RIGHT = np.array([[0, 1, 0], [0, -1, 0], [-1, 0, 0], [1, 0, 0], [1, 0, 0], [1, 0, 0]], dtype=np.float64)
FACE_UP = np.array([[0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 1, 0], [0, -1, 0]], dtype=np.float64)
"""The cube's face frames, as in ``cube_faces.glsl`` (order +x, −x, +y, −y, +z, −z)."""


def _cone_interval(ax, az, s):
    """Extremes of x/z over the directions within the cone (axis components ax, az; sin α = s), az > s.

    The tangent planes x = u z of the cone satisfy (ax − u az)² = s² (1 + u²)."""
    A = az * az - s * s
    disc = np.sqrt(np.maximum(ax * ax + az * az - s * s, 0.0)) * s
    return (ax * az - disc) / A, (ax * az + disc) / A


def splat_instances(rel: np.ndarray, q: np.ndarray, radius: np.ndarray, guard: float, r0: float, dr: float,
                    shells: int) -> np.ndarray:
    """One row per (metaball, face, shell) its image reaches: the instance data of ``cube_splat.vert``.

    Columns: rel xyz, q | box u0 v0 u1 v1 | shell start, end (km), radius, face | layer (13 float32).
    """
    r = np.linalg.norm(rel, axis=1)
    sa = np.minimum(radius / np.maximum(r, 1e-300), 1.0)
    inside = r <= radius * 1.0001
    g = rel / np.maximum(r, 1e-300)[:, None]
    k = 1.0 / np.sqrt(1.0 + guard * guard)
    s0 = np.clip(np.floor((r - radius - r0) / dr), 0, shells - 1).astype(np.int64)
    s1 = np.clip(np.floor((r + radius - r0) / dr), 0, shells - 1).astype(np.int64)
    rows = []
    for f in range(6):
        lx, ly, lz = g @ FACE_RIGHT[f], g @ FACE_UP[f], g @ FACE_FWD[f]
        outside = ((lz < -sa) | ((lx - guard * lz) * k > sa) | ((-lx - guard * lz) * k > sa)
                   | ((ly - guard * lz) * k > sa) | ((-ly - guard * lz) * k > sa)) & ~inside
        full = inside | (lz <= sa + 1e-6)
        box = np.tile([-guard, -guard, guard, guard], (len(r), 1)).astype(np.float64)
        b = ~full & ~outside
        box[b, 0], box[b, 2] = _cone_interval(lx[b], lz[b], sa[b])
        box[b, 1], box[b, 3] = _cone_interval(ly[b], lz[b], sa[b])
        eps = 1e-5
        box[:, :2] = np.maximum(box[:, :2] - eps, -guard)
        box[:, 2:] = np.minimum(box[:, 2:] + eps, guard)
        keep = np.flatnonzero(~outside & (box[:, 0] < box[:, 2]) & (box[:, 1] < box[:, 3]))
        span = s1[keep] - s0[keep] + 1
        node = np.repeat(keep, span)
        shell = np.repeat(s0[keep] - np.cumsum(span) + span, span) + np.arange(span.sum())
        row = np.empty((len(node), 13), dtype=np.float32)
        row[:, :3], row[:, 3] = rel[node], q[node]
        row[:, 4:8] = box[node]
        row[:, 8] = np.where(shell == 0, 0.0, r0 + shell * dr)
        row[:, 9] = np.where(shell == shells - 1, 1e30, r0 + (shell + 1) * dr)
        row[:, 10], row[:, 11], row[:, 12] = radius[node], f, f * shells + shell
        rows.append(row)
    return np.concatenate(rows)


_cube_targets: dict[tuple, tuple] = {}


def _cube_target(ctx: moderngl.Context, F: int, S: int):
    """The layered RG32F cube target (6 × S layers of F²), pooled per (context, size) like
    :func:`fastpath.core.gl_util.float_target` (moderngl re-binds the previous framebuffer when it makes one)."""
    key = (id(ctx), F, S)
    if key not in _cube_targets:
        tex = ctx.texture_array((F, F, 6 * S), 2, dtype="f4")
        tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        tex.repeat_x = tex.repeat_y = False
        _cube_targets[key] = (tex, ctx.framebuffer(color_attachments=[tex]))
    return _cube_targets[key]


class SplatKernel:
    """The cube-splatting transmittance kernel on one context."""

    def __init__(self, ctx: moderngl.Context, chord_tex: moderngl.Texture,
                 settings: KernelSettings = KernelSettings()):
        """``settings``: the cube's face size and shells (``[fastpath.kernels]``, validated there)."""
        self.ctx, self.settings, self.chord_tex = ctx, settings, chord_tex
        F, S = settings.face_size, settings.shells
        defines = {"SHELLS": S}
        self.splat = program(ctx, vertex="cube_splat.vert", fragment="cube_splat.frag", defines=defines)
        self.read = program(ctx, compute="cube_read.comp", defines=defines)
        self.layers, self.fbo = _cube_target(ctx, F, S)
        # texel centres span [−g, g]: one extra texel each side of the 90° face, for bilinear reads at its edge
        self.guard = 1.0 + 2.0 / F

    def optical_depth(self, sources: np.ndarray, cuts: list, kappa: float) -> list[np.ndarray]:
        """τ from ``sources[k]`` to the centre of every node of ``cuts[k]`` (its occluders), per source."""
        ctx = self.ctx
        sizes = [len(c) for c in cuts]
        total = int(sum(sizes))
        out_buf = ctx.buffer(reserve=max(total, 1) * 4)
        F, S = self.settings.face_size, self.settings.shells
        try:
            self.chord_tex.use(0)
            self.layers.use(1)
            self.splat["chord_tex"].value = 0
            for p in (self.splat, self.read):
                p["guard"].value = self.guard
            self.read["layers"].value = 1
            self.splat["kappa"].value = kappa
            offset = 0
            for s, cut in zip(sources, cuts):
                n = len(cut)
                if n == 0:
                    continue
                rel = cut.centres - s
                r = np.linalg.norm(rel, axis=1)
                r0 = max(float((r - cut.radius).min()), 0.0)
                dr = max((float(r.max()) - r0) / S, 1e-6) * (1.0 + 1e-6)
                inst = splat_instances(rel, cut.q, cut.radius, self.guard, r0, dr, S)
                ibo = ctx.buffer(inst.tobytes())
                vao = ctx.vertex_array(self.splat, [(ibo, "4f 4f 4f 1f/i", "in_rel_q", "in_box", "in_shell", "in_layer")])
                nodes = np.empty((n, 4), dtype=np.float32)
                nodes[:, :3], nodes[:, 3] = rel, cut.radius
                nbuf = ctx.buffer(nodes.tobytes())
                try:
                    self.read["r0"].value, self.read["dr"].value = r0, dr
                    self.fbo.use()
                    ctx.viewport = (0, 0, F, F)
                    self.fbo.clear(0.0, 0.0, 0.0, 0.0)
                    ctx.enable(moderngl.BLEND)
                    ctx.blend_equation = moderngl.FUNC_ADD
                    ctx.blend_func = moderngl.ONE, moderngl.ONE
                    vao.render(moderngl.TRIANGLE_STRIP, vertices=4, instances=len(inst))
                    ctx.disable(moderngl.BLEND)
                    nbuf.bind_to_storage_buffer(0)
                    out_buf.bind_to_storage_buffer(2)
                    self.read["n_nodes"].value = n
                    self.read["out_offset"].value = offset
                    self.read.run(group_x=(n + 63) // 64)
                finally:
                    for o in (vao, ibo, nbuf):
                        o.release()
                offset += n
            tau = np.frombuffer(out_buf.read(), dtype=np.float32)[:total].astype(np.float64) if total else np.zeros(0)
            check(ctx, "cloud transmittance (splat)")
        finally:
            out_buf.release()
        return list(np.split(tau, np.cumsum(sizes)[:-1])) if cuts else []


class RaymarchKernel:
    """The ray-marching transmittance kernel: a density volume texture and a compute shader."""

    def __init__(self, ctx: moderngl.Context, rho: np.ndarray, lo: np.ndarray, hi: np.ndarray, step_km: float):
        if not step_km > 0:
            raise ValueError(f"step_km = {step_km}: must be > 0")
        self.ctx, self.lo, self.hi, self.step = ctx, np.asarray(lo, float), np.asarray(hi, float), float(step_km)
        nz, ny, nx = rho.shape
        self.volume = ctx.texture3d((nx, ny, nz), 1, data=np.ascontiguousarray(rho, dtype=np.float32).tobytes(),
                                    dtype="f4")
        self.volume.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.volume.repeat_x = self.volume.repeat_y = self.volume.repeat_z = False
        self.prog = program(ctx, compute="raymarch.comp")

    def release(self) -> None:
        self.volume.release()

    def optical_depth_pairs(self, a: np.ndarray, b: np.ndarray, kappa: float) -> np.ndarray:
        """κ ∫ ρ dl from each a[i] to b[i] ((n, 3) km)."""
        a, b = np.broadcast_arrays(np.asarray(a, float).reshape(-1, 3), np.asarray(b, float).reshape(-1, 3))
        n = len(a)
        if n == 0:
            return np.zeros(0)
        ctx = self.ctx

        def vec4(x):
            v = np.zeros((n, 4), dtype=np.float32)
            v[:, :3] = x
            return ctx.buffer(v.tobytes())

        ba, bb, bo = vec4(a), vec4(b), ctx.buffer(reserve=n * 4)
        try:
            p = self.prog
            p["density"].value = 0
            self.volume.use(0)
            p["box_lo"].value = tuple(float(x) for x in self.lo)
            p["box_hi"].value = tuple(float(x) for x in self.hi)
            p["step_km"].value = self.step
            p["kappa"].value = float(kappa)
            p["n_pairs"].value = n
            ba.bind_to_storage_buffer(0)
            bb.bind_to_storage_buffer(1)
            bo.bind_to_storage_buffer(2)
            per = 65535 * 64  # GL guarantees 65535 work groups per dimension
            for base in range(0, n, per):
                p["base"].value = base
                p.run(group_x=(min(per, n - base) + 63) // 64)
            tau = np.frombuffer(bo.read(), dtype=np.float32).astype(np.float64)
            check(ctx, "cloud transmittance (raymarch)")
            return tau
        finally:
            for o in (ba, bb, bo):
                o.release()

    def optical_depth(self, sources: np.ndarray, cuts: list, kappa: float) -> list[np.ndarray]:
        """τ from ``sources[k]`` to every node centre of ``cuts[k]`` (one dispatch for all sources)."""
        if not cuts:
            return []
        a = np.concatenate([np.broadcast_to(s, (len(c), 3)) for s, c in zip(sources, cuts)])
        b = np.concatenate([c.centres for c in cuts])
        tau = self.optical_depth_pairs(a, b, kappa)
        return list(np.split(tau, np.cumsum([len(c) for c in cuts])[:-1]))
