"""The renderer's one precompute cache: everything a frame reuses from earlier frames of the same storm.

A lightning animation changes the flashes and the camera, not the air or the cloud, so what depends on the
air (the glow table of Eqs. 5–7 and its multiple-scattering variants), on the cloud (the octree of §4.2, the
density volume of the ray-marching kernel of Eq. 10) or on the storm's physics (the sky's tables, the
diffusion grid) is made once and kept here. Each entry lives in a named *slot*, keyed as the pass that makes
it says (:mod:`fastpath.passes.table`, :mod:`fastpath.passes.cloud`, …). A slot either keeps every key it is
given (tables of several settings and the octrees of several clouds alternate in one process) or only the
latest (the arrays of one storm's physics and lighting: the next storm's replace them rather than pile up).

The cache owns GL objects (the density volumes of :class:`fastpath.paper.transmittance.RaymarchKernel` and the
billboard texture of :func:`fastpath.paper.cloud_textures.chord_texture`); :meth:`PrecomputeCache.release` frees
them and drops every array, after which the next frame makes what it needs again. The kernels' shader
programs are not the cache's: :mod:`fastpath.core.programs` keeps one per context and source, shared by every
renderer on the context.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import moderngl

from fastpath.paper.cloud_textures import chord_texture

SLOTS: dict[str, bool] = {
    # slot: keep only the latest entry?
    "table": False,           # GlowTable per (air, T, nodes, spacing, multiple scattering): Eqs. (5)–(7)
    "buildup": False,         # AirBuildup of a transport table, made with it (same key)
    "rest_table": False,      # a table less its single scattering, per (table, single) pair
    "octree": False,          # Octree per cloud spec (§4.2)
    "volume": False,          # RaymarchKernel (a GL density volume) per (cloud, oversample, step): Eq. (10)
    "sun_ms": False,          # the sunlight's higher orders in the air, per physical scene
    "transport": True,        # cuts and optical depths of one lighting (Eqs. 10, 12), with reuse_lighting
    "sun_tau": True,          # the leaves' optical depths toward the sun and the zenith
    "air_light": True,        # the sunlit air's light on the leaves and their depths along its axes
    "sky_inputs": True,       # the sky pass's table and sun shadow map
    "diffusion_grid": True,   # the cloud's diffusion grid and matrices
    "leaf_optics": True,      # σ_t and the chord's reach at every leaf
    "diffusion": True,        # the diffusion solve of one lighting and its record
}


def _release_gl(value: Any) -> None:
    """Release ``value`` if it owns GL objects (a kernel's volume); tuples and lists are searched."""
    if isinstance(value, (tuple, list)):
        for v in value:
            _release_gl(v)
    elif callable(getattr(value, "release", None)):
        value.release()


class PrecomputeCache:
    """Per-storm precomputations of one GL context, in the named slots of :data:`SLOTS`."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._slots: dict[str, dict] = {name: {} for name in SLOTS}
        self._chord: moderngl.Texture | None = None

    def peek(self, slot: str, key, default=None):
        """The entry of ``slot`` under ``key``, else ``default`` (nothing is made)."""
        return self._slots[slot].get(key, default)

    def has(self, slot: str, key) -> bool:
        return key in self._slots[slot]

    def put(self, slot: str, key, value) -> None:
        """Store ``value``; a keep-latest slot forgets its other entries (their owner may still hold them,
        so nothing is released)."""
        if SLOTS[slot]:
            self._slots[slot] = {key: value}
        else:
            self._slots[slot][key] = value

    def get(self, slot: str, key, build: Callable[[], Any]) -> tuple[Any, float]:
        """The entry of ``slot`` under ``key``, made by ``build()`` when missing, and the seconds that took
        (0.0 when it was cached)."""
        entries = self._slots[slot]
        if key in entries:
            return entries[key], 0.0
        t0 = time.perf_counter()
        value = build()
        dt = time.perf_counter() - t0
        self.put(slot, key, value)
        return value, dt

    def chord_texture(self) -> moderngl.Texture:
        """The billboard texture C(β, s) of the metaballs (made once per cache)."""
        if self._chord is None:
            self._chord = chord_texture(self.ctx)
        return self._chord

    def sizes(self) -> dict[str, int]:
        """Entries per slot (and ``chord``: 1 while the billboard texture exists)."""
        return {**{name: len(e) for name, e in self._slots.items()}, "chord": int(self._chord is not None)}

    def release(self) -> None:
        """Free the GL objects the cache owns (density volumes, the billboard texture) and drop every entry.
        The cache stays usable: later frames make their precomputations again."""
        for name in SLOTS:
            for value in self._slots[name].values():
                _release_gl(value)
            self._slots[name] = {}
        if self._chord is not None:
            self._chord.release()
            self._chord = None
