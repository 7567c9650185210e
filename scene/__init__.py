"""The renderer-independent physical model of a lightning storm.

Imports no renderer, no Mitsuba, no OpenGL. Both ``fastpath`` and
``groundtruth`` consume it:

* :mod:`scene.spec` — the frozen scene description (camera, air, cloud,
  strokes, sources, render settings), units km, km⁻¹, W sr⁻¹;
* :mod:`scene.tomlio` — strict TOML loading and saving;
* :mod:`scene.hashing` — the stable content hash that keys cached references;
* :mod:`scene.strokes`, :mod:`scene.sources` — Reed–Wyvill strokes and their
  point sources (paper §3, Eq. 6);
* :mod:`scene.cloud`, :mod:`scene.field` — voxel density and the metaball field
  ρ_c(x) (paper §4.2);
* :mod:`scene.optics`, :mod:`scene.colour_space` — air and cloud optics at
  675/520/460 nm and their display conversion;
* :mod:`scene.camera` — the one pinhole ray convention;
* :mod:`scene.storm` — everything above resolved into arrays.
"""

from .errors import SceneError
from .hashing import scene_hash
from .spec import AirSpec, AnimationSpec, AtmosphereSpec, SunSpec, CameraSpec, CloudSpec, GroundSpec, KeyframeSpec, RenderSpec, Scene, SourcesSpec, StrokeSpec
from .storm import Storm, build_storm, with_render
from .tomlio import dumps, load, loads, save, with_overrides

__all__ = [
    "AirSpec", "AnimationSpec", "AtmosphereSpec", "SunSpec", "CameraSpec", "KeyframeSpec", "CloudSpec", "GroundSpec", "RenderSpec", "Scene", "SceneError", "SourcesSpec", "Storm",
    "StrokeSpec", "build_storm", "with_render", "dumps", "load", "loads", "save", "scene_hash", "with_overrides",
]
