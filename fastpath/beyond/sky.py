"""The sun and the sky in the air, fast path (paper Fig. 6e,f's sunset): a full-screen pass.

With a bounded atmosphere (:mod:`scene.atmosphere`) each pixel ray o + t e
crosses the air for t ∈ [0, t_end) (t_end: the ground or the air box) and
gets, W km⁻² sr⁻¹,

    L = ∫₀^t_end e^{−σ_t t} [σ_s p_air(ω_s · e) E_s(x_t) e^{−τ_c(x_t)} + L_sky K(x_t, e)] dt + L_sky e^{−σ_t t_e} [no ground]

by the midpoint rule in ``n_steps`` steps. E_s(x) = E_s,0 e^{−σ_t ℓ(x, ω_s)}
is exact for the model; e^{−τ_c} is the cloud's shadow, from the deep shadow
map of :mod:`fastpath.beyond.sun_shadow` (``shadow``; none without it); K is the
sky's in-scattering, from the table of :mod:`fastpath.beyond.sky_light` (``table``;
the box's horizontal centre stands for every x). Not modelled, and measured
against the reference instead: the cloud's shadow on the sky's light, and
the ground's light in the air.
With the cloud's textures of the view pass (``cloud``; :mod:`fastpath.paper.cloud_view`)
the pass splits each ray where the glow splits it, at the cloud's mean
extinction depth t̄: the air nearer than t̄ arrives whole, the air beyond it
and the sky times the cloud's transmittance T_c along the pixel (a step that
straddles t̄ in proportion). At sunset the air between the eye and the cloud
is a large part of a cloud pixel's light (docs/method.md).

:func:`sky_oracle` is the same sum in NumPy at the pixel centres.
"""

from __future__ import annotations


import moderngl
import numpy as np

from scene import CameraSpec, Storm
from scene.atmosphere import air_box, exit_distance, ground_distance, sky_lit
from scene.optics import phase_hg, phase_rayleigh

from fastpath.core.gl_util import check, float_target, read_rgb, set_camera
from fastpath.core.programs import program
from fastpath.beyond.sky_light import SkyTable, sky_table
from fastpath.beyond.sun_shadow import SunShadowMap

N_STEPS = 64
"""Midpoint steps along each pixel's air segment."""


def has_sky_pass(storm: Storm) -> bool:
    """Whether the scene has a sun or a sky for this pass to render (:func:`scene.atmosphere.sky_lit`)."""
    return sky_lit(storm.scene)


def _segment_ends(storm: Storm, eye: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = air_box(storm.scene)
    return exit_distance(lo, hi, np.broadcast_to(eye, d.shape), d), ground_distance(storm.scene.ground, eye, d)


def air_radiance(storm: Storm, origin: np.ndarray, d: np.ndarray, n_steps: int = N_STEPS, sun_ms=None,
                 split: tuple[np.ndarray, np.ndarray] | None = None, table: SkyTable | None = None,
                 shadow: SunShadowMap | None = None) -> np.ndarray:
    """(..., 3) radiance arriving at ``origin`` from the unit directions ``d`` (..., 3) by the formula above,
    W km⁻² sr⁻¹, float64: the air's in-scattering along origin + t d to the ground or the air box, and the sky
    beyond. ``sun_ms`` (a :class:`fastpath.beyond.sky_transport.SunSource`) adds the air's higher orders to the
    in-scattering; ``split`` = (t̄, T_c), (...) each, splits each ray at the cloud as the GL pass with
    ``cloud`` does (t̄ ignored where T_c > 0.999999); ``table``: the sky's K (made here if None);
    ``shadow``: the cloud's shadow on the sunlight."""
    sc = storm.scene
    air = storm.air
    d = np.asarray(d, dtype=np.float64)
    origin = np.asarray(origin, dtype=np.float64)
    lo, hi = air_box(sc)
    te, tg = _segment_ends(storm, origin, d)
    tend = np.minimum(te, tg)
    sig = air.sigma_t
    sun_dir = np.asarray(sc.sun.direction())
    sun_E = np.asarray(sc.sun.irradiance) if sc.sun.enabled else np.zeros(3)
    sky = np.asarray(sc.atmosphere.sky_radiance)
    c = d @ sun_dir
    sp = (air.sigma_s_rayleigh * phase_rayleigh(c)[..., None] + air.sigma_s_haze * phase_hg(c, air.haze_g)[..., None])
    if table is None:
        table = sky_table(storm)
    dt = tend / n_steps
    Tc, tbar = np.ones(dt.shape), np.full(dt.shape, np.inf)
    if split is not None:
        cloudy = split[1] <= 0.999999
        Tc = np.where(cloudy, split[1], 1.0)
        tbar = np.where(cloudy, split[0], np.inf)
    acc = np.zeros(d.shape)
    for i in range(n_steps):
        t = (i + 0.5) * dt
        x = origin + t[..., None] * d
        E = sun_E * np.exp(-sig * exit_distance(lo, hi, x, sun_dir)[..., None])
        if shadow is not None:
            E = E * shadow.transmittance(x)[..., None]
        K = table.lookup(x[..., 2], np.broadcast_to(d[..., 2], x.shape[:-1]))
        ms = sun_ms(x[..., 2]) if sun_ms is not None else 0.0
        near = np.clip((tbar - i * dt) / dt, 0.0, 1.0)
        acc += (near + (1 - near) * Tc)[..., None] * np.exp(-sig * t[..., None]) * (sp * E + sky * K + ms)
    bg = np.where((tg >= te)[..., None], Tc[..., None] * sky * np.exp(-sig * te[..., None]), 0.0)
    return acc * dt[..., None] + bg


_TEXTURES: dict[tuple[int, int], tuple[object, moderngl.Texture | moderngl.Texture3D]] = {}
"""GL textures of sky tables and shadow maps, per (context, object): uploaded once, kept while the object is."""


def _texture(ctx: moderngl.Context, obj):
    """The texture of a :class:`SkyTable` (n_mu × n_z RGB32F, bilinear, clamped to its edges) or of a
    :class:`SunShadowMap` (n_u × n_v × n_w R32F, trilinear, clamped to its edges)."""
    key = (id(ctx), id(obj))
    hit = _TEXTURES.get(key)
    if hit is not None and hit[0] is obj:
        return hit[1]
    if isinstance(obj, SkyTable):
        K = np.ascontiguousarray(obj.K, dtype=np.float32)   # rows z, texels μ
        tex = ctx.texture((K.shape[1], K.shape[0]), 3, data=K.tobytes(), dtype="f4")
        tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
    else:
        n_w, n_v, n_u = obj.shape
        tex = ctx.texture3d((n_u, n_v, n_w), 1, data=np.ascontiguousarray(obj.tau, dtype=np.float32).tobytes(),
                            dtype="f4")
        tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
    tex.repeat_x = tex.repeat_y = False
    if hasattr(tex, "repeat_z"):
        tex.repeat_z = False
    for k in [k for k, (o, _) in _TEXTURES.items() if k[0] == id(ctx) and type(o) is type(obj)]:
        _TEXTURES.pop(k)[1].release()     # one of each kind per context: the renderer's current storm
    _TEXTURES[key] = (obj, tex)
    return tex


def render_sky(ctx: moderngl.Context, storm: Storm, cam: CameraSpec, width: int, height: int,
               n_steps: int = N_STEPS, sun_ms=None, cloud: tuple | None = None, table: SkyTable | None = None,
               shadow: SunShadowMap | None = None) -> np.ndarray:
    """The GL pass of :func:`sky_oracle`: (H, W, 3) float32 (``sun_ms``: its shells go to the shader as a uniform
    array, ``N_Z`` of them; ``cloud``: the (colour, depth) textures of the cloud's view pass at this
    resolution, :mod:`fastpath.paper.cloud_view`, split each ray at the cloud; ``table``, ``shadow``: as the oracle's,
    uploaded once per object)."""
    sc = storm.scene
    air = storm.air
    if table is None:
        table = sky_table(storm)
    defines = {"N_STEPS": int(n_steps), "SUN_MS": int(sun_ms is not None), "CLOUD_SPLIT": int(cloud is not None),
               "SUN_SHADOW": int(shadow is not None)}
    if sun_ms is not None:
        defines["N_Z"] = len(sun_ms.J)
    prog = program(ctx, vertex="fullscreen.vert", fragment="sky.frag", defines=defines)
    lo, hi = air_box(sc)
    g = sc.ground
    values = {"box_lo": lo, "box_hi": hi, "sigma_t": air.sigma_t, "sigma_s_r": air.sigma_s_rayleigh,
              "sigma_s_m": air.sigma_s_haze, "sun_dir": sc.sun.direction(),
              "sun_E": sc.sun.irradiance if sc.sun.enabled else (0.0, 0.0, 0.0),
              "sky": sc.atmosphere.sky_radiance}
    vao = ctx.vertex_array(prog, [])
    _, fbo = float_target(ctx, width, height, "sky")
    try:
        set_camera(prog, cam, width, height)
        for k, v in values.items():
            prog[k].value = tuple(float(x) for x in v)
        prog["haze_g"].value = float(air.haze_g)
        prog["has_ground"].value = int(g.enabled)
        prog["ground_h"].value = float(g.height)
        prog["ground_extent"].value = float(g.extent)
        prog["sky_K"].value = 3
        prog["sky_z"].value = (float(table.z[0]), float(table.z[-1]))
        _texture(ctx, table).use(3)
        if shadow is not None:
            prog["sun_tau"].value = 4
            for name, v in zip(("sh_u", "sh_v", "sh_w"), shadow.axes):
                prog[name].value = tuple(float(x) for x in v)
            prog["sh_origin"].value = tuple(float(x) for x in shadow.origin)
            prog["sh_h"].value = float(shadow.h)
            _texture(ctx, shadow).use(4)
        if cloud is not None:
            prog["cloud_colour"].value = 1
            prog["cloud_depth"].value = 2
            cloud[0].use(1)
            cloud[1].use(2)
        if sun_ms is not None:
            prog["ms_sun"].write(np.ascontiguousarray(sun_ms.J, dtype=np.float32).tobytes())
            prog["ms_z"].value = (float(sun_ms.z_edges[0]), float(sun_ms.z_edges[-1]))
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        ctx.disable(moderngl.BLEND)
        vao.render(moderngl.TRIANGLES, vertices=3)
        out = read_rgb(fbo, width, height)
        check(ctx, "sky pass")
        return out
    finally:
        vao.release()
