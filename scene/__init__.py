"""The renderer-independent physical model of a lightning storm.

Imports no renderer, no Mitsuba, no OpenGL. Both ``fastpath`` and
``groundtruth`` consume it:

* :mod:`scene.spec` — the frozen scene description (camera, air, cloud,
  strokes, sources), units km, km⁻¹, W sr⁻¹;
* :mod:`scene.settings` — the ``[fastpath]`` and ``[reference]`` blocks: every setting that shapes a
  result, and the named fragments (``scene/fragments/``);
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
from .hashing import physical_hash, scene_hash
from .settings import (FastpathSettings, ImpostorSettings, KernelSettings, MultipleScatteringSettings,
                       ReferenceSettings)
from .spec import (AirSpec, AnimationSpec, AtmosphereSpec, CameraSpec, CloudSpec, GroundSpec, KeyframeSpec, Scene,
                   SourcesSpec, StrokeSpec, SunSpec)
from .storm import Storm, build_storm, unlit, with_fastpath, with_settings
from .tomlio import (dumps, load, loads, multiple_scattering_model, save, with_fragment, with_overrides)

__all__ = [
    "AirSpec", "AnimationSpec", "AtmosphereSpec", "CameraSpec", "CloudSpec", "FastpathSettings", "GroundSpec",
    "ImpostorSettings", "KernelSettings", "KeyframeSpec", "MultipleScatteringSettings", "ReferenceSettings",
    "Scene", "SceneError", "SourcesSpec", "Storm", "StrokeSpec", "SunSpec", "build_storm", "dumps", "load",
    "loads", "multiple_scattering_model", "physical_hash", "save", "scene_hash", "with_fastpath",
    "unlit", "with_fragment", "with_overrides", "with_settings",
]
