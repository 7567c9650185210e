"""A :class:`scene.Storm` as a Mitsuba 3 scene dictionary (``mi.load_dict``).

* Air: a ``homogeneous`` medium with the scene's σ_t and albedo per channel
  and the exact air phase mixture; it is the sensor's medium (or the cloud
  box's, when the eye is inside the box).
* Cloud: a ``cube`` with a ``null`` BSDF whose ``interior`` is a
  ``heterogeneous`` medium holding cloud and air together and whose
  ``exterior`` is the air (Mitsuba has no medium stack; this box is the
  working arrangement). The grid volumes span [0, 1]³ mapped by ``to_world``
  onto the box [lo, hi]; the cube spans [−1, 1]³, so its ``to_world`` is
  translate(centre) · scale(half extent): the same box.
* Lights: one ``point`` emitter per point source, intensity I_k in W sr⁻¹.
  They are not visible to camera rays: the image is scattered light only.
* Bounded atmosphere (``atmosphere.bounded``): the air is the interior of a
  ``cube`` with a ``null`` BSDF (the air box), vacuum outside; the sky is a
  ``constant`` emitter of radiance L_sky (seen by every ray that leaves the
  box, and sampled by next-event estimation), the sun a ``directional``
  emitter of irradiance E_s,0 toward −ω_s, attenuated by the air box on its
  way in exactly as :mod:`scene.atmosphere` states.
* Integrator: ``volpath`` with ``max_depth`` = 2 (single scattering: one
  scattering vertex and its next-event estimate) or −1 (multiple), wrapped in
  ``channelmoments`` (:mod:`groundtruth.moments`) so every pass also returns
  the per-pixel, per-channel second moment.
* Sensor rays start at the eye: ``near_clip`` is 1 mm, not Mitsuba's default
  0.01 units (10 m), whose skipped attenuation biased the image by σ_t·0.01.
* Film: ``hdrfilm`` with a box filter (each sample counts once, in its own
  pixel: the pixel value is the mean over the pixel's footprint), the camera of
  :mod:`scene.camera` (vertical fov, same look-at frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import mitsuba as mi
import numpy as np

from scene import CameraSpec, Storm
from scene.optics import AirOptics, CloudOptics

from .volume import CloudVolume, medium_grids

SCATTERING = {"single": 2, "multiple": -1}


@dataclass(frozen=True)
class Lights:
    position: np.ndarray
    """(n, 3) km."""
    intensity: np.ndarray
    """(n, 3) W sr⁻¹."""


def _rgb(v) -> dict:
    return {"type": "rgb", "value": [float(x) for x in v]}


def _scaled_rgb(v) -> tuple[dict, float]:
    """An RGB value as (rgb in [0, 1], scale): Mitsuba's medium coefficients take reflectance-range RGB."""
    scale = float(max(np.max(v), 1e-30))
    return _rgb(np.asarray(v) / scale), scale


def air_phase(air: AirOptics, cloud: CloudOptics | None = None, weight_grid=None, to_world=None) -> dict:
    d = {"type": "mixturephase", "rayleigh_weight": [float(x) for x in air.rayleigh_fraction],
         "haze_g": float(air.haze_g)}
    if cloud is not None:
        d["cloud_g"] = float(cloud.g)
        d["cloud_weight"] = {"type": "gridvolume", "grid": weight_grid, "to_world": to_world}
    return d


def scene_dict(camera: CameraSpec, air: AirOptics, lights: Lights, *, scattering: str = "single",
               cloud: CloudOptics | None = None, volume: CloudVolume | None = None, storm: Storm | None = None,
               width: int | None = None, height: int | None = None, spp: int = 16, seed: int = 0,
               max_depth: int | None = None, ground=None, scene=None) -> dict:
    """The Mitsuba scene. ``volume`` (with ``storm`` for the optics) adds the cloud box, even if empty;
    ``ground`` (an enabled :class:`scene.spec.GroundSpec`) the Lambertian ground square, air above it;
    ``scene`` (a :class:`scene.spec.Scene`) its bounded atmosphere, sky and sun, if it has them."""
    if scattering not in SCATTERING:
        raise ValueError(f"scattering must be one of {tuple(SCATTERING)}, not {scattering!r}")
    depth = SCATTERING[scattering] if max_depth is None else max_depth
    sigma_t = air.sigma_t
    albedo = np.divide(air.sigma_s, sigma_t, out=np.zeros(3), where=sigma_t > 0)
    d = {
        "type": "scene",
        "integrator": {"type": "channelmoments", "nested": {"type": "volpath", "max_depth": depth}},
        "air": {"type": "homogeneous", "sigma_t": _scaled_rgb(sigma_t)[0], "scale": _scaled_rgb(sigma_t)[1],
                "albedo": _rgb(albedo), "phase": air_phase(air)},
    }
    sensor_medium = "air"
    if volume is not None:
        if storm is None:
            raise ValueError("a cloud volume needs the storm for its optics")
        grids = medium_grids(storm, volume)
        lo, hi = volume.lo, volume.hi
        grid_to_world = mi.ScalarTransform4f().translate(lo.tolist()).scale((hi - lo).tolist())
        cube_to_world = mi.ScalarTransform4f().translate(((lo + hi) / 2).tolist()).scale(((hi - lo) / 2).tolist())
        d["cloudmedium"] = {
            "type": "heterogeneous",
            "sigma_t": {"type": "gridvolume", "grid": mi.VolumeGrid(grids["sigma_t"]), "to_world": grid_to_world},
            "albedo": {"type": "gridvolume", "grid": mi.VolumeGrid(grids["albedo"]), "to_world": grid_to_world},
            "scale": 1.0,
            "phase": air_phase(air, storm.cloud, mi.VolumeGrid(grids["cloud_weight"]), grid_to_world),
        }
        d["cloudbox"] = {"type": "cube", "to_world": cube_to_world, "bsdf": {"type": "null"},
                         "interior": {"type": "ref", "id": "cloudmedium"},
                         "exterior": {"type": "ref", "id": "air"}}
        eye = np.asarray(camera.position)
        if np.all(eye > lo) and np.all(eye < hi):
            sensor_medium = "cloudmedium"
    if ground is not None and ground.enabled:
        # Mitsuba's rectangle: [−1, 1]² at z = 0, normal +z, which is the side its exterior medium lies on
        d["ground"] = {"type": "rectangle",
                       "to_world": mi.ScalarTransform4f().translate([0.0, 0.0, float(ground.height)])
                       .scale([float(ground.extent), float(ground.extent), 1.0]),
                       "bsdf": {"type": "diffuse", "reflectance": _rgb(ground.albedo)},
                       "exterior": {"type": "ref", "id": "air"}}
    if scene is not None and scene.atmosphere.bounded:
        a = scene.atmosphere
        lo, hi = (np.asarray(v, dtype=np.float64) for v in a.box())
        d["airbox"] = {"type": "cube", "bsdf": {"type": "null"},
                       "to_world": mi.ScalarTransform4f().translate(((lo + hi) / 2).tolist())
                       .scale(((hi - lo) / 2).tolist()),
                       "interior": {"type": "ref", "id": "air"}}
        if max(a.sky_radiance) > 0.0:
            d["sky"] = {"type": "constant", "radiance": _rgb(a.sky_radiance)}
        if scene.sun.enabled:
            d["sun"] = {"type": "directional", "direction": [-x for x in scene.sun.direction()],
                        "irradiance": _rgb(scene.sun.irradiance)}
    w = width or camera.width
    h = height or camera.height
    d["sensor"] = {
        "type": "perspective", "fov": float(camera.fov_deg), "fov_axis": "y",
        # Camera rays start at near_clip: Mitsuba's default 0.01 (10 m here) would skip the first
        # 10 m of air attenuation, a bias of σ_t · 0.01 (0.5 % at σ_t = 0.5 km⁻¹).
        "near_clip": 1e-6, "far_clip": 1e7,
        "to_world": mi.ScalarTransform4f().look_at(origin=list(camera.position), target=list(camera.look_at),
                                                   up=list(camera.up)),
        "medium": {"type": "ref", "id": sensor_medium},
        "film": {"type": "hdrfilm", "width": int(w), "height": int(h), "rfilter": {"type": "box"},
                 "pixel_format": "rgb", "component_format": "float32"},
        "sampler": {"type": "independent", "sample_count": int(spp), "seed": int(seed)},
    }
    for k, (p, i) in enumerate(zip(lights.position, lights.intensity)):
        d[f"light{k:05d}"] = {"type": "point", "position": [float(x) for x in p], "intensity": _rgb(i)}
    return d


def storm_scene_dict(storm: Storm, volume: CloudVolume | None, **kw) -> dict:
    """:func:`scene_dict` for a whole storm (``volume`` None: a cloud-free scene)."""
    return scene_dict(storm.scene.camera, storm.air, Lights(storm.sources.position, storm.sources.intensity),
                      cloud=storm.cloud, volume=volume, storm=storm, ground=storm.scene.ground, scene=storm.scene,
                      **kw)


def render_moments(scene: "mi.Scene", spp: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """One pass: (mean, second moment) images (H, W, 3) of ``spp`` samples per pixel."""
    img = np.asarray(mi.render(scene, spp=spp, seed=seed), dtype=np.float64)
    # Channels: R, G, B (the film's own), then the AOVs m1.R … m2.B of channelmoments.
    return img[..., 3:6], img[..., 6:9]
