"""Hierarchical impostors for the view pass (paper §4.3, Fig. 4, Eq. 13).

Per frame the octree is cut top-down for the eye: a node of level l ≥ 1
stands for all its leaves when

    R_l / r < C_dist,                                               # Eq. (13)

r the distance from the eye to the node's centre (the coarsest such node is
taken); the leaves not under any such node are drawn as their own billboards.
A chosen node's leaves are rendered into a texture "considering the billboard
of the larger metaball as the screen" (Fig. 4c): a perspective view from the
eye through the square of the node's tangent cone, into one layer of an
RGBA32F texture array (premultiplied light and transmittance; a second, R32F
array holds the depth moment the glow composition needs). The view pass then draws
one camera-facing textured square per node, sorted with the leaves' billboards
back to front by centre distance (``impostor.vert/.frag``).

Reuse: a node's texture is kept while the direction from the node to the eye
has turned by at most C_ang degrees since it was made, and the lighting (the
storm and its lighting settings) is unchanged; otherwise it is re-rendered
from the current eye. Reused textures are moved to the current distance: the
air between node and eye and the depth moment are shifted by the change of
distance (exact for the air; the metaballs' own parallax and the eye-dependent
phase inside the texture are the approximation, measured by
``experiments impostors``).

Beyond the paper (its named open problem, popping): with
``crossfade_frames`` = n > 0 a re-rendered texture is mixed with the one it
replaces over n frames (weights 1/(n+1), 2/(n+1), …), premultiplied light and
transmittance alike (a cross-dissolve of two semi-transparent layers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import moderngl
import numpy as np

from scene import CameraSpec
from scene.settings import ImpostorSettings

from fastpath.paper import lod
from fastpath.paper.cloud_textures import chord_defines
from fastpath.core.gl_util import check, set_camera
from fastpath.paper.octree import Octree
from fastpath.core.programs import program


def view_cut(tree: Octree, eye: np.ndarray, c_dist: float) -> lod.Cut:
    """The Eq. (13) cut for the eye: nodes of level ≥ 1 with R_l / r < C_dist, leaves elsewhere."""
    eye = np.asarray(eye, dtype=np.float64)
    return lod.top_down(tree, lambda lv, nodes: lv.radius < c_dist * np.linalg.norm(lv.centres[nodes] - eye, axis=1))


def auto_texture_size(settings: ImpostorSettings, cam: CameraSpec, height: int) -> int:
    """The texture side for ``texture_size = 0``: the pixel height of an impostor with R/r = C_dist, as a power of two."""
    if settings.texture_size:
        return settings.texture_size
    c = settings.c_dist
    px = height * (c / math.sqrt(1.0 - c * c)) / math.tan(math.radians(cam.fov_deg) / 2.0)
    return int(min(max(2 ** math.ceil(math.log2(max(px, 1.0))), 8), 256))


def sphere_in_frustum(cam: CameraSpec, width: int, height: int, centres: np.ndarray, radius) -> np.ndarray:
    """Whether each sphere reaches into the camera's view frustum (conservative: side planes and behind)."""
    from scene.camera import camera_frame
    fr = camera_frame(cam)
    p = np.asarray(centres, dtype=np.float64) - fr.origin
    x, y, z = p @ fr.right, p @ fr.up, p @ fr.forward
    R = np.broadcast_to(np.asarray(radius, dtype=np.float64), z.shape)
    tx, ty = fr.tan_half_fov * width / height, fr.tan_half_fov
    ok = z > -R
    for u, t in ((x, tx), (-x, tx), (y, ty), (-y, ty)):
        ok &= (u - z * t) / math.sqrt(1.0 + t * t) < R
    return ok


def window_half_size(radius: float, distance: np.ndarray) -> np.ndarray:
    """Half-width (km) of the square, at the node's centre, of its sphere's tangent cone from the eye."""
    return radius * distance / np.sqrt(np.maximum(distance * distance - radius * radius, 1e-30))


@dataclass
class _Entry:
    layer: int
    direction: np.ndarray
    """Unit vector node → eye when the texture was made."""
    distance: float
    half_size: float
    made: int
    old_layer: int = -1
    old_distance: float = 0.0


@dataclass
class ImpostorStats:
    """What one frame did with its impostors."""

    impostors: int = 0
    leaves_direct: int = 0
    """Leaves drawn as their own billboards."""
    leaves_in_impostors: int = 0
    rendered: int = 0
    """Textures (re-)rendered this frame."""
    reused: int = 0
    culled: int = 0
    """Eq. (13) nodes outside the view frustum (not drawn)."""
    overflow: int = 0
    """Nodes drawn as their leaves because every texture layer was in use."""
    levels: dict = field(default_factory=dict)
    """Impostors per octree level."""


@dataclass
class ViewPlan:
    """One frame's use of the impostors (:meth:`ImpostorCache.prepare`)."""

    cut: lod.Cut
    impostors: np.ndarray
    """Indices into ``cut`` of the impostors drawn."""
    build: list
    """Indices into ``cut`` of the impostors (re-)rendered this frame."""
    direct_leaves: np.ndarray
    """Leaves (Morton order) drawn as their own billboards."""
    needed: np.ndarray
    """Bool per leaf: its light is needed this frame (drawn, or in a texture being rendered)."""
    stats: ImpostorStats


class ImpostorCache:
    """Impostor textures of one storm and lighting, kept across the frames of an animation.

    ``prepare`` decides, for the current eye, which nodes are impostors and
    which of their textures must be (re-)rendered; ``build`` renders those;
    ``instances`` gives the view pass its records. Textures live in two
    layered arrays (RGBA32F light and transmittance, R32F depth moment) that
    grow when needed, up to GL_MAX_ARRAY_TEXTURE_LAYERS.
    """

    def __init__(self, ctx: moderngl.Context, settings: ImpostorSettings, size: int):
        self.ctx = ctx
        self.settings = settings
        self.size = int(size)
        self.capacity = 0
        self.colour = self.depth = self.fbo = None
        self.entries: dict[tuple[int, int], _Entry] = {}
        self.free: list[int] = []
        self.lighting_key = None
        self.frame = -1
        self.max_layers = int(ctx.info.get("GL_MAX_ARRAY_TEXTURE_LAYERS", 256))

    # ------------------------------------------------------------ textures
    def _grow(self, need: int) -> None:
        if need <= self.capacity:
            return
        cap = min(max(need, 2 * self.capacity, 64), self.max_layers)
        shape = (self.size, self.size, cap)
        colour = self.ctx.texture_array(shape, 4, dtype="f4")
        depth = self.ctx.texture_array(shape, 1, dtype="f4")  # blending takes the shader's alpha, not the target's
        for t in (colour, depth):
            t.filter = (moderngl.LINEAR, moderngl.LINEAR)
            t.repeat_x = t.repeat_y = False
        if self.capacity:
            # keep the textures already made (a rare event: read back and upload)
            for old, new in ((self.colour, colour), (self.depth, depth)):
                new.write(old.read(), viewport=(0, 0, 0, self.size, self.size, self.capacity))
        for t in (self.colour, self.depth):
            if t is not None:
                t.release()
        if self.fbo is not None:
            self.fbo.release()
        self.colour, self.depth = colour, depth
        self.fbo = self.ctx.framebuffer(color_attachments=[colour, depth])
        self.free.extend(range(self.capacity, cap))
        self.capacity = cap

    def _take(self) -> int:
        """A free layer, or −1 when the arrays are full (GL_MAX_ARRAY_TEXTURE_LAYERS)."""
        if not self.free and self.capacity < self.max_layers:
            self._grow(self.capacity + 1)
        return self.free.pop(0) if self.free else -1

    # ------------------------------------------------------------ per frame
    def prepare(self, tree: Octree, cam: CameraSpec, width: int, height: int, lighting_key) -> "ViewPlan":
        """This frame's plan for ``cam``: the Eq. (13) cut, which impostors to draw and which to (re-)render,
        the leaves drawn as billboards, and the leaves whose light is needed."""
        self.frame += 1
        if lighting_key != self.lighting_key:
            for e in self.entries.values():
                self._free(e)
            self.entries.clear()
            self.lighting_key = lighting_key
        eye = np.asarray(cam.position, dtype=np.float64)
        cut = view_cut(tree, eye, self.settings.c_dist)
        is_imp = cut.level >= 1
        # impostors whose sphere lies outside the view frustum draw nothing: no texture, no leaves (exact)
        visible = sphere_in_frustum(cam, width, height, cut.centres, cut.radius)
        culled = int((is_imp & ~visible).sum())
        imp_idx = np.flatnonzero(is_imp & visible)
        keys = list(zip(cut.level[imp_idx].tolist(), cut.node[imp_idx].tolist()))
        rel = eye - cut.centres[imp_idx]
        dist = np.linalg.norm(rel, axis=1)
        dirs = rel / dist[:, None]
        alive = set(keys)
        for key in [k for k in self.entries if k not in alive]:
            self._free(self.entries.pop(key))
        cos_tol = math.cos(math.radians(self.settings.c_ang_deg))
        fade = self.settings.crossfade_frames
        stats = ImpostorStats(culled=culled)
        drawn, plan, overflow = [], [], []
        for i, key in enumerate(keys):
            e = self.entries.get(key)
            if e is not None and e.old_layer >= 0 and self.frame - e.made > fade:
                self.free.append(e.old_layer)  # its crossfade has ended
                e.old_layer = -1
            if e is not None and float(dirs[i] @ e.direction) >= cos_tol:
                stats.reused += 1
                drawn.append(i)
                continue
            layer = self._take()
            if layer < 0:  # every layer in use: this node's leaves are drawn as billboards (exact, slower)
                overflow.append(i)
                if e is not None:
                    self._free(self.entries.pop(key))
                continue
            entry = _Entry(layer=layer, direction=dirs[i], distance=float(dist[i]),
                           half_size=float(window_half_size(float(cut.radius[imp_idx[i]]), dist[i])), made=self.frame)
            if e is not None:
                if fade > 0:
                    if e.old_layer >= 0:
                        self.free.append(e.old_layer)
                    entry.old_layer, entry.old_distance = e.layer, e.distance
                else:
                    self.free.append(e.layer)
            self.entries[key] = entry
            plan.append(int(imp_idx[i]))
            drawn.append(i)
        stats.rendered, stats.overflow = len(plan), len(overflow)
        stats.impostors = len(drawn)
        drawn_idx = imp_idx[drawn]
        for l in np.unique(cut.level[drawn_idx]).tolist():
            stats.levels[int(l)] = int((cut.level[drawn_idx] == l).sum())
        stats.leaves_in_impostors = int(cut.count[drawn_idx].sum())
        direct = [np.flatnonzero(~is_imp)] + [np.arange(cut.start[imp_idx[i]], cut.start[imp_idx[i]] + cut.count[imp_idx[i]])
                                              for i in overflow]
        direct_leaves = cut.start[direct[0]]
        if overflow:
            direct_leaves = np.sort(np.concatenate([direct_leaves] + direct[1:]))
        stats.leaves_direct = len(direct_leaves)
        needed = np.zeros(int(cut.count.sum()), dtype=bool)
        needed[direct_leaves] = True
        for j in plan:
            needed[cut.start[j]:cut.start[j] + cut.count[j]] = True
        return ViewPlan(cut=cut, impostors=drawn_idx, build=plan, direct_leaves=direct_leaves, needed=needed,
                        stats=stats)

    def _free(self, e: "_Entry") -> None:
        self.free.append(e.layer)
        if e.old_layer >= 0:
            self.free.append(e.old_layer)

    def build(self, cam: CameraSpec, vp: "ViewPlan", leaves, source_term: np.ndarray, kappa: float,
              sigma_air: np.ndarray, chord_tex: moderngl.Texture) -> None:
        """Render the planned nodes' leaves into their layers (all in one pass, back to front from the eye)."""
        cut = vp.cut
        plan = [(j, self.entries[(int(cut.level[j]), int(cut.node[j]))]) for j in vp.build]
        if not plan:
            return
        ctx = self.ctx
        eye = np.asarray(cam.position, dtype=np.float64)
        up = np.asarray(cam.up, dtype=np.float64)
        idx, frames, layers = [], [], []
        for j, entry in plan:
            a, n = int(cut.start[j]), int(cut.count[j])
            idx.append(np.arange(a, a + n))
            nrm = -entry.direction
            frames.append(np.repeat([[*nrm, entry.half_size / entry.distance]], n, axis=0))
            layers.append(np.full(n, entry.layer))
        idx, frames, layers = np.concatenate(idx), np.concatenate(frames), np.concatenate(layers)
        d = np.linalg.norm(leaves.centres[idx] - eye, axis=1)
        order = np.lexsort((-d, layers))  # back to front within each layer (layers blend independently)
        idx, frames, layers = idx[order], frames[order], layers[order]
        m = len(idx)
        inst = np.zeros((m, 16), dtype=np.float32)
        inst[:, :3], inst[:, 3] = leaves.centres[idx], leaves.q[idx]
        inst[:, 4:7], inst[:, 7] = source_term[idx], leaves.radius
        inst[:, 8:12], inst[:, 12] = frames, layers
        clear = program(ctx, vertex="impostor_clear.vert", fragment="impostor_clear.frag")
        prog = program(ctx, vertex="impostor_build.vert", fragment="billboard.frag",
                       defines={**chord_defines(), "NEAR_EYE": 0, "POINT_SPRITE": 1})
        set_camera(prog, cam, self.size, self.size)
        prog["kappa"].value = float(kappa)
        prog["sigma_air"].value = tuple(float(x) for x in sigma_air)
        prog["imp_up"].value = tuple(float(x) for x in up)
        prog["tex_size"].value = float(self.size)
        if "chord_tex" in prog:
            prog["chord_tex"].value = 0
        lbuf = ctx.buffer(np.array([e.layer for _, e in plan], dtype=np.float32).tobytes())
        ibo = ctx.buffer(inst.tobytes())
        vc = ctx.vertex_array(clear, [(lbuf, "f/i", "in_layer")])
        vb = ctx.vertex_array(prog, [(ibo, "4f 4f 4f 1f 3x4", "in_centre_q", "in_source_r", "in_frame", "in_layer")])
        try:
            self.fbo.use()
            ctx.viewport = (0, 0, self.size, self.size)
            ctx.disable(moderngl.BLEND)
            vc.render(moderngl.TRIANGLE_STRIP, vertices=4, instances=len(plan))
            chord_tex.use(0)
            ctx.enable(moderngl.BLEND)
            ctx.blend_equation = moderngl.FUNC_ADD
            ctx.blend_func = moderngl.ONE, moderngl.SRC_ALPHA, moderngl.ZERO, moderngl.SRC_ALPHA
            ctx.enable(moderngl.PROGRAM_POINT_SIZE)
            vb.render(moderngl.POINTS, vertices=m)
            ctx.disable(moderngl.PROGRAM_POINT_SIZE)
            ctx.disable(moderngl.BLEND)
            check(ctx, "impostor textures")
        finally:
            for o in (vc, vb, lbuf, ibo):
                o.release()

    def instances(self, vp: "ViewPlan") -> tuple[np.ndarray, np.ndarray]:
        """(centres (n, 3), instance records (n, 12) float32) of this frame's impostors."""
        cut = vp.cut
        fade = self.settings.crossfade_frames
        rec = np.zeros((len(vp.impostors), 12), dtype=np.float32)
        for row, j in enumerate(vp.impostors):
            e = self.entries[(int(cut.level[j]), int(cut.node[j]))]
            w = 1.0 if e.old_layer < 0 else min(1.0, (self.frame - e.made + 1) / (fade + 1))
            rec[row] = [*cut.centres[j], e.half_size, e.distance, e.layer, e.old_distance, e.old_layer, w, 0, 0, 0]
        return cut.centres[vp.impostors], rec

    def draw_program(self, cam: CameraSpec, width: int, height: int, sigma_air: np.ndarray) -> moderngl.Program:
        prog = program(self.ctx, vertex="impostor.vert", fragment="impostor.frag",
                       defines={"CROSSFADE": int(self.settings.crossfade_frames > 0)})
        set_camera(prog, cam, width, height)
        prog["imp_up"].value = tuple(float(x) for x in cam.up)
        prog["sigma_air"].value = tuple(float(x) for x in sigma_air)
        prog["imp_colour"].value = 1
        prog["imp_depth"].value = 2
        return prog

    def bind_textures(self) -> None:
        self.colour.use(1)
        self.depth.use(2)

    def release(self) -> None:
        for o in (self.colour, self.depth, self.fbo):
            if o is not None:
                o.release()
        self.colour = self.depth = self.fbo = None
        self.entries.clear()
        self.capacity = 0
        self.free = []

