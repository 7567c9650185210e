"""The resolved physical model of a scene: what both renderers consume.

:func:`build_storm` turns the declarative :class:`scene.spec.Scene` into arrays
(segments, point sources, the voxel grid and its metaball field) and optical
coefficients. It is deterministic in the spec, and cached per scene hash, so
the fast path and the reference see bit-identical inputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .cloud import density_grid
from .field import LatticeField
from .hashing import physical_hash, scene_hash
from .optics import AirOptics, CloudOptics, air_optics, cloud_optics
from .sources import PointSources, place_sources
from .errors import SceneError
from .settings import FastpathSettings, ReferenceSettings
from .spec import Scene
from .strokes import Segments, grow_strokes


@dataclass(frozen=True)
class Storm:
    """A scene resolved to arrays (units as in :mod:`scene.spec`)."""

    scene: Scene
    hash: str
    """:func:`scene.hashing.scene_hash` of ``scene``."""
    physical_hash: str
    """:func:`scene.hashing.physical_hash` of ``scene`` (keys reference renders)."""
    segments: Segments
    sources: PointSources
    grid: np.ndarray
    """(nx, ny, nz) float32 voxel densities."""
    field: LatticeField
    """The metaball density field ρ_c(x) of the grid (paper §4.2)."""
    air: AirOptics
    cloud: CloudOptics

    @property
    def n_metaballs(self) -> int:
        return int(np.count_nonzero(self.grid))

    def summary(self) -> dict:
        """Counts and extents, for printing and for result sidecars."""
        lengths = self.segments.lengths
        lo, hi = self.field.bounds()
        return {
            "name": self.scene.name,
            "hash": self.hash,
            "strokes": len(self.scene.strokes),
            "segments": len(self.segments),
            "branch_levels": int(self.segments.level.max()) if len(self.segments) else 0,
            "stroke_length_km": float(lengths.sum()),
            "point_sources": len(self.sources),
            "source_spacing_km": self.sources.spacing,
            "total_intensity_W_sr": self.sources.intensity.sum(axis=0).tolist(),
            "grid": list(self.grid.shape),
            "voxel_km": self.field.spacing.tolist(),
            "metaballs": self.n_metaballs,
            "metaball_radius_km": self.field.radius,
            "cloud_bounds_km": [lo.tolist(), hi.tolist()],
            "max_voxel_density": float(self.grid.max()) if self.grid.size else 0.0,
            "air_sigma_t_per_km": self.air.sigma_t.tolist(),
            "air_sigma_s_per_km": self.air.sigma_s.tolist(),
            "cloud_kappa_per_km": self.cloud.kappa,
            "image": [self.scene.camera.width, self.scene.camera.height],
        }


@lru_cache(maxsize=8)
def _build(h: str, scene: Scene) -> Storm:
    segments = grow_strokes(scene.strokes)
    _check_inside_air(scene, segments)
    sources = place_sources(segments, scene.sources)
    grid = density_grid(scene.cloud)
    lo = np.asarray(scene.cloud.box_min)
    hi = np.asarray(scene.cloud.box_max)
    field = LatticeField(q=grid, origin=lo, spacing=(hi - lo) / np.array(grid.shape),
                         radius=scene.cloud.metaball_radius)
    return Storm(scene=scene, hash=h, physical_hash=physical_hash(scene), segments=segments, sources=sources, grid=grid, field=field,
                 air=air_optics(scene.air), cloud=cloud_optics(scene.cloud))


def _check_inside_air(scene: Scene, segments: Segments) -> None:
    """A grown stroke may wander; with bounded air every channel point must stay inside it."""
    a = scene.atmosphere
    if not a.bounded or len(segments) == 0:
        return
    lo, hi = (np.asarray(v) for v in a.box())
    pts = np.concatenate([segments.p0, segments.p1])
    out = np.any((pts <= lo) | (pts >= hi), axis=1)
    if out.any():
        p = pts[np.argmax(out)]
        raise SceneError("atmosphere.extent", a.extent,
                         f"the strokes leave the air box (a channel point at {np.round(p, 3).tolist()} km): "
                         "enlarge atmosphere.extent / top or move the strokes")


def build_storm(scene: Scene) -> Storm:
    """Resolve ``scene`` (cached by content hash; arrays must be treated as read-only)."""
    return _build(scene_hash(scene), scene)


def with_settings(storm: Storm, fastpath: FastpathSettings | None = None,
                  reference: ReferenceSettings | None = None) -> Storm:
    """``storm`` with its scene's ``[fastpath]`` or ``[reference]`` settings replaced: the physics, its arrays
    and ``physical_hash`` are shared, only the scene and its hash change (no rebuild)."""
    from dataclasses import replace
    s = storm.scene
    s = replace(s, fastpath=fastpath or s.fastpath, reference=reference or s.reference)
    return replace(storm, scene=s, hash=scene_hash(s))


def with_fastpath(storm: Storm, **fields) -> Storm:
    """``storm`` with fields of its ``[fastpath]`` settings replaced (validated), e.g. ``epsilon=0.1``."""
    from dataclasses import replace
    return with_settings(storm, fastpath=replace(storm.scene.fastpath, **fields))


def unlit(storm: Storm) -> Storm:
    """``storm`` with no lightning: every point source and channel segment at zero intensity, the rest (air,
    cloud, ground, sky, sun) unchanged. Radiance is linear in the sources, so this is the storm's image between
    flashes (paper Fig. 7's flight). Its hashes carry ``+unlit``: no cache keyed on them mixes the two."""
    from dataclasses import replace
    dark = np.zeros_like(storm.sources.intensity)
    return replace(storm, hash=storm.hash + "+unlit", physical_hash=storm.physical_hash + "+unlit",
                   sources=replace(storm.sources, intensity=dark),
                   segments=replace(storm.segments, intensity=np.zeros_like(storm.segments.intensity)))
