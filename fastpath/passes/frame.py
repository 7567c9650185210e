"""What the passes of one frame share: :class:`FrameContext`, and the :class:`Pass` interface.

:meth:`fastpath.renderer.FastRenderer.render` makes one context per frame and hands it to each pass in
turn. A pass reads the storm, the settings (``storm.scene.fastpath``, resolved once here), the camera, the
size and what earlier passes left (the glow table, the octree and kernel, the source terms, the cloud's
transmittance), and writes its layers (radiance, W km⁻² sr⁻¹ at 675/520/460 nm, (H, W, 3), row 0 at the top),
its stage times (seconds) and its sidecar info. Per-storm precomputations go through ``cache``
(:class:`fastpath.passes.cache.PrecomputeCache`), never the context: a context lives for one frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import moderngl
import numpy as np

from scene import Storm
from scene.settings import FastpathSettings
from scene.spec import CameraSpec

from fastpath.core.context import renderer_info
from fastpath.paper.glow_table import resolve_spacing
from fastpath.beyond.multiple_scattering import describe_one
from .cache import PrecomputeCache


def ground_end(sc) -> tuple[float, float] | None:
    """(height, extent) of the scene's ground, where the glow's rays end (:class:`fastpath.paper.glow.GlowSplat`), or
    None without one."""
    return (float(sc.ground.height), float(sc.ground.extent)) if sc.ground.enabled else None


@dataclass
class FrameContext:
    """One frame's inputs, its settings resolved, and what its passes have made so far."""

    gl: moderngl.Context
    storm: Storm
    cache: PrecomputeCache
    cam: CameraSpec
    width: int
    height: int
    extra_layers: bool = False
    reuse_lighting: bool = False
    """Keep the cuts and optical depths of Eqs. (10), (12) across frames (they do not depend on the eye)."""
    impostors: object = None
    """A :class:`fastpath.paper.impostors.ImpostorCache` (§4.3), or None: every billboard is drawn."""
    times: dict[str, float] = field(default_factory=dict)
    """Seconds per stage (the keys of :attr:`fastpath.renderer.Frame.times`)."""
    info: dict = field(default_factory=dict)
    layers: dict[str, np.ndarray] = field(default_factory=dict)
    pass_times: dict[str, float] = field(default_factory=dict)
    """Seconds per pass run, in the order run."""

    # the settings, resolved once per frame (from storm.scene.fastpath)
    fs: FastpathSettings = field(init=False)
    spacing: str = field(init=False)
    """The glow table's node spacing, 'auto' resolved for this air."""
    octaves: object = field(init=False)
    """The cloud's octave sum (:class:`scene.settings.OctaveSettings`), or None."""
    glow_ms: object = field(init=False)
    """The glow's multiple scattering (octaves or :class:`scene.settings.TransportSettings`), or None."""
    sky_ms: bool = field(init=False)
    diffusion: object = field(init=False)
    """The cloud diffusion's :class:`scene.settings.DiffusionSettings` when it is solved, else None."""
    eye_emission: bool = field(init=False)
    """Whether the diffusion adds to the cloud's look (S_j^ms)."""
    air_sources: int = field(init=False)
    """Virtual sources of the light leaving the cloud (0: the cloud lights no air)."""
    epsilon: float = field(init=False)
    """Eq. (12)'s tolerance, 0 without LOD."""
    eye: np.ndarray = field(init=False)

    # products of the passes (None until a pass makes them)
    table: object = None
    """The glow table (:class:`fastpath.paper.glow_table.GlowTable`, or a :class:`fastpath.beyond.glow_sun.SunTable`)."""
    tree: object = None
    """The cloud's :class:`fastpath.paper.octree.Octree`."""
    kernel: object = None
    """The transmittance kernel of Eq. (10) (:mod:`fastpath.paper.transmittance`)."""
    lighting_key: tuple | None = None
    """What the cloud's lighting depends on (the impostors and the reused transport are kept per key)."""
    plan: object = None
    """The impostors' :class:`fastpath.paper.impostors.ViewPlan` of this frame."""
    light: object = None
    """The cloud's :class:`fastpath.paper.cloud_light.CloudLight` (Eqs. 9–12)."""
    source_term: np.ndarray | None = None
    """(M, 3) S_j per leaf toward the eye, W km⁻² sr⁻¹: the sources', the sun's and sky's, the diffusion's."""
    diffusion_solution: object = None
    """The cloud diffusion's :class:`fastpath.beyond.cloud_diffusion.DiffusionSolution` of this lighting."""
    cloud_transmittance: np.ndarray | None = None
    """(H, W) the cloud's transmittance along each pixel ray (ones without a cloud)."""
    cloud: np.ndarray | None = None
    """(H, W, 3) the billboards (or impostors) alone."""
    split_sky: np.ndarray | None = None
    """(H, W, 3) the sky pass split at the cloud's mean depth (made inside the view pass)."""

    def __post_init__(self):
        fs: FastpathSettings = self.storm.scene.fastpath
        ms = fs.multiple_scattering
        self.fs = fs
        self.spacing = resolve_spacing(fs.table_spacing, self.storm.air, fs.table_truncation)
        self.octaves = ms.octaves if ms.cloud == "octaves" else None
        self.glow_ms = {"octaves": ms.glow_octaves, "transport": ms.transport}.get(ms.glow)
        self.sky_ms = ms.sky
        self.diffusion = ms.diffusion if ms.solves_diffusion else None
        self.eye_emission = ms.cloud == "diffusion"
        self.air_sources = ms.diffusion.air_sources if ms.cloud_lights_air else 0
        self.epsilon = fs.epsilon if fs.lod else 0.0
        self.eye = np.asarray(self.cam.position, dtype=np.float64)
        self.info.update({"gl": renderer_info(self.gl), "glow_model": fs.glow,
                          "resolution": [self.width, self.height], "point_sources": len(self.storm.sources),
                          "multiple_scattering": vars(self.octaves).copy() if self.octaves else None,
                          "glow_multiple_scattering": describe_one(self.glow_ms),
                          "sky_multiple_scattering": bool(self.sky_ms),
                          "cloud_diffusion": describe_one(self.diffusion, self.eye_emission, self.air_sources)})

    @property
    def has_cloud(self) -> bool:
        return self.storm.n_metaballs > 0


class Pass(Protocol):
    """One job of the frame: :meth:`applies` says whether this frame needs it, :meth:`run` does it."""

    name: str

    def applies(self, fc: FrameContext) -> bool: ...

    def run(self, fc: FrameContext) -> None: ...
