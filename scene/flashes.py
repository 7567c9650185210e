"""The flash schedule of an animation (paper Fig. 7: lightning at random places and times).

:func:`schedule` draws, from ``scene.flashes.seed`` alone, each flash's start
voxel, ground point, start time and duration (:class:`scene.spec.FlashesSpec`);
:func:`frame_scene` is the scene of one frame: its strokes are those of the
flashes lit at the frame's time t = frame / fps (lit on [start, start + duration)), and :func:`frame_storm`
its resolved storm: between flashes, the scene with no lightning, which a sky or a sun still lights.
All are deterministic, so a resumed or distributed animation renders the same frames.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .cloud import density_grid
from .spec import Scene, StrokeSpec


@dataclass(frozen=True)
class Flash:
    start_s: float
    """When it is lit, s from the first frame."""
    duration_s: float
    """How long, s."""
    stroke: StrokeSpec
    """Its channel: the scene's first stroke from a voxel centre to the ground."""

    def lit(self, t: float) -> bool:
        return self.start_s <= t < self.start_s + self.duration_s


def schedule(scene: Scene) -> list[Flash]:
    """The scene's flashes (empty when ``flashes.count`` is 0 or the cloud has no voxel dense enough)."""
    fs = scene.flashes
    if fs.count == 0:
        return []
    grid = density_grid(scene.cloud)
    if grid.max() <= 0:
        return []
    idx = np.argwhere(grid >= max(fs.min_density * grid.max(), 1e-12))
    lo, hi = np.asarray(scene.cloud.box_min), np.asarray(scene.cloud.box_max)
    cell = (hi - lo) / np.array(grid.shape)
    rng = np.random.default_rng(fs.seed)
    span = scene.animation.frames / fs.fps
    template = scene.strokes[0]
    out = []
    for _ in range(fs.count):
        start = lo + (idx[rng.integers(len(idx))] + 0.5) * cell
        ang, rad = rng.uniform(0.0, 2.0 * np.pi), fs.spread * np.sqrt(rng.uniform())
        target = (start[0] + rad * np.cos(ang), start[1] + rad * np.sin(ang), template.stop_z)
        stroke = replace(template, start=tuple(map(float, start)), target=tuple(map(float, target)),
                         direction=(0.0, 0.0, -1.0), seed=int(rng.integers(2**31)))
        out.append(Flash(float(rng.uniform(0.0, span)), float(rng.uniform(fs.duration_min_s, fs.duration_max_s)),
                         stroke))
    return out


def frame_scene(scene: Scene, frame: int, flashes: list[Flash] | None = None) -> Scene | None:
    """The scene at ``frame``: the lit flashes' strokes in place of the scene's; None if none is lit
    (a frame with no flash: no light at all at night). Without flashes, the scene itself."""
    if scene.flashes.count == 0:
        return scene
    flashes = schedule(scene) if flashes is None else flashes
    t = frame / scene.flashes.fps
    lit = [f.stroke for f in flashes if f.lit(t)]
    return replace(scene, strokes=tuple(lit)) if lit else None


def frame_storm(scene: Scene, frame: int, flashes: list[Flash] | None = None):
    """The storm at ``frame`` (:func:`frame_scene` resolved); with no flash lit, the scene's storm with no
    lightning (:func:`scene.storm.unlit`) where a sky or a sun lights it, else None: nothing emits."""
    from .atmosphere import sky_lit
    from .storm import build_storm, unlit
    fs = frame_scene(scene, frame, flashes)
    if fs is not None:
        return build_storm(fs)
    return unlit(build_storm(scene)) if sky_lit(scene) else None


def still_scene(scene: Scene, frame: int) -> Scene:
    """Frame ``frame`` of the scene's animation as a still: its camera on the path (:func:`scene.camera.camera_path`)
    and the strokes lit then, named ``NAME-frameNNNN`` (so that every verb renders it, e.g. ``compare``). A
    SceneError if the frame is off the path or has no flash lit (a still has at least one stroke)."""
    from .camera import camera_path
    from .errors import SceneError
    cams = camera_path(scene)
    if not 0 <= frame < len(cams):
        raise SceneError("frame", frame, f"must be in [0, {len(cams) - 1}] (the scene's animation.frames)")
    flashes = schedule(scene)
    fs = frame_scene(scene, frame, flashes)
    if fs is None:
        lit = [i for i in range(len(cams)) if frame_scene(scene, i, flashes) is not None]
        raise SceneError("frame", frame, f"has no flash lit; frames with one: {lit}")
    return replace(fs, name=f"{scene.name}-frame{frame:04d}", camera=cams[frame], flashes=replace(fs.flashes, count=0),
                   animation=replace(fs.animation, keyframes=()))
