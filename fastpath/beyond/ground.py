"""The ground of Fig. 7 in the fast path: a full-screen pass over the Lambertian square of the scene model.

The paper brightens its terrain in proportion to the lightning's intensity.
Here each pixel that sees the ground (the square z = h, |x|, |y| ≤ extent of
:class:`scene.spec.GroundSpec`) gets its single-bounce radiance, W km⁻² sr⁻¹:

    L_g = e^{−σ_t t_g} (ρ_g / π) Σ_k I_k v_k max(cos θ_k, 0) e^{−σ_t r_k} / r_k²

with t_g the distance to the ground point, r_k, θ_k the distance and zenith
angle of source k seen from it, σ_t the air's extinction, and v_k the cloud's
transmittance from source k straight down to the ground: one number per
source stands for the cloud's shadow (the approximation; the reference
traces every shadow ray through the cloud). With a bounded atmosphere the sun
adds (ρ_g / π) cos θ_s E_s(x) (no cloud shadow: v_s = 1, the approximation)
and the sky ρ_g L_sky e^{−σ_t ℓ(x, +z)} (its irradiance π L_sky, with the
zenith's transmittance). The renderer multiplies L_g by the
cloud's transmittance in front of each pixel, and the glow's rays end at the
ground (:class:`fastpath.paper.glow.GlowSplat`'s ``ground``). Not modelled here, and
measured against the reference instead: the ground's light scattered by the air.

:func:`ground_oracle` is the same sum in NumPy at the pixel centres.
"""

from __future__ import annotations

from dataclasses import replace

import moderngl
import numpy as np

from scene import CameraSpec
from scene.atmosphere import ground_distance
from scene.camera import pixel_directions
from scene.spec import GroundSpec

from fastpath.core.gl_util import fullscreen_lights_pass
from fastpath.core.programs import program


def ground_hits(cam: CameraSpec, width: int, height: int, ground: GroundSpec) -> tuple[np.ndarray, np.ndarray]:
    """(t_g (H, W) with ∞ where the ray misses the square, the ground points (H, W, 3); the eye where it
    misses) at pixel centres."""
    d = pixel_directions(replace(cam, width=width, height=height))
    eye = np.asarray(cam.position, dtype=np.float64)
    t = ground_distance(ground, eye, d)
    return t, eye + np.where(np.isfinite(t), t, 0.0)[..., None] * d


def _atmosphere(scene) -> dict | None:
    """The sun's and the sky's parameters of the ground pass (None: no bounded atmosphere)."""
    if scene is None or not scene.atmosphere.bounded:
        return None
    lo, hi = scene.atmosphere.box()
    return {"box_lo": lo, "box_hi": hi, "sun_dir": scene.sun.direction(),
            "sun_E": scene.sun.irradiance if scene.sun.enabled else (0.0, 0.0, 0.0),
            "sky": scene.atmosphere.sky_radiance}


def render_ground(ctx: moderngl.Context, cam: CameraSpec, width: int, height: int, ground: GroundSpec,
                  sigma_t: np.ndarray, lights: np.ndarray, intensity: np.ndarray, scene=None) -> np.ndarray:
    """The GL pass of :func:`ground_oracle`: (H, W, 3) float32."""
    atm = _atmosphere(scene)
    prog = program(ctx, vertex="fullscreen.vert", fragment="ground.frag")

    def uniforms(p):
        p["ground_h"].value = float(ground.height)
        p["extent"].value = float(ground.extent)
        p["albedo"].value = tuple(float(x) for x in ground.albedo)
        p["sigma_t"].value = tuple(float(x) for x in sigma_t)
        p["has_atm"].value = int(atm is not None)
        for k, v in (atm or {}).items():
            p[k].value = tuple(float(x) for x in v)

    return fullscreen_lights_pass(ctx, prog, cam, width, height, lights, intensity, "ground pass", "ground",
                                  uniforms)
