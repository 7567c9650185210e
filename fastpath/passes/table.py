"""The glow table pass: the precomputed I_l of the air's single scattering (paper §4.1, Eqs. 5–7), or a
table with the air's multiple scattering in it, or the whole-ray table of ``--glow sun2005``.

    J(u_eye, v, λ) = v · I_l(u_eye, v, λ),    I_p(λ) = Σ_k I_k I_l(u_p,k, v_p,k, λ)     # Eqs. (5), (6)

The table depends on the air and the table's settings only, so it is cached (:func:`glow_table`) and a
later frame of the same air reports a table time of 0. The view pass looks it up per pixel and source
(Eq. 7; :mod:`fastpath.paper.glow`).
"""

from __future__ import annotations

import time

from scene import Storm
from scene.settings import OctaveSettings, TransportSettings

from fastpath.beyond.glow_sun import build_sun_table
from fastpath.paper.glow_table import GlowTable, build_octave_table, build_table, resolve_spacing
from fastpath.beyond.glow_transport import AirBuildup, cached_transport, source_slab
from .cache import PrecomputeCache
from .frame import FrameContext


def table_key(storm: Storm, spacing: str, ms) -> tuple:
    """What a glow table depends on: the air's optics, T, the node count and spacing, the multiple scattering
    (and for the transport table the slab of the sources)."""
    f, air = storm.scene.fastpath, storm.air
    return (tuple(air.sigma_t), tuple(air.sigma_s_rayleigh), tuple(air.sigma_s_haze), air.haze_g,
            f.table_truncation, f.table_size, spacing, type(ms).__name__, ms.key() if ms else None,
            source_slab(storm) if isinstance(ms, TransportSettings) else None)


def glow_table(cache: PrecomputeCache, storm: Storm, spacing: str = "auto",
               ms: OctaveSettings | TransportSettings | None = None) -> tuple[GlowTable, float]:
    """The glow table for the storm's air and settings (cached), and its precompute time in seconds. ``ms``:
    :class:`OctaveSettings`, the octave sum (:func:`fastpath.paper.glow_table.build_octave_table`), or
    :class:`TransportSettings`, the point source's radiative transfer
    (:func:`fastpath.beyond.glow_transport.build_transport_table`, whose air buildup is cached beside it); None:
    single scattering (Eq. 5)."""
    f = storm.scene.fastpath
    T, n = f.table_truncation, f.table_size
    spacing = resolve_spacing(spacing, storm.air, T)
    key = table_key(storm, spacing, ms)

    def build() -> GlowTable:
        if isinstance(ms, TransportSettings):
            tab, bup, _ = cached_transport(storm.air, T, n, n, spacing, ms, source_slab(storm))
            cache.put("buildup", key, bup)
            return tab
        if ms is not None:
            return build_octave_table(storm.air, T, ms, n, n, spacing)
        return build_table(storm.air, T, n, n, spacing)

    return cache.get("table", key, build)


def buildup(cache: PrecomputeCache, storm: Storm, spacing: str, ms: TransportSettings) -> tuple[AirBuildup, float]:
    """The air's buildup factor from the photons of the transport table (made with it), and the seconds it
    took to make (the table's, when it was not made yet)."""
    spacing = resolve_spacing(spacing, storm.air, storm.scene.fastpath.table_truncation)
    key = table_key(storm, spacing, ms)
    dt = 0.0
    if not cache.has("buildup", key):
        _, dt = glow_table(cache, storm, spacing, ms)
    return cache.peek("buildup", key), dt


def rest_table(cache: PrecomputeCache, table: GlowTable, single: GlowTable) -> GlowTable:
    """``table`` less its single scattering ``single`` (same T, nodes and spacing): the glow's higher orders
    (cached per pair of tables)."""
    key = (id(table), id(single))
    hit = cache.peek("rest_table", key)
    if hit is not None and hit[0] is table and hit[1] is single:
        return hit[2]
    if (table.T, table.n_u, table.n_v, table.spacing) != (single.T, single.n_u, single.n_v, single.spacing):
        raise ValueError("a glow table and its single scattering must share T, nodes and spacing")
    rest = GlowTable(J=table.plain() - single.plain(), T=table.T, spacing=table.spacing, sigma_t=table.sigma_t)
    cache.put("rest_table", key, (table, single, rest))
    return rest


class TablePass:
    """Makes (or finds) the frame's glow table: ``fc.table``, ``times["table"]``, its size in ``info``."""

    name = "table"

    def applies(self, fc: FrameContext) -> bool:
        return True

    def run(self, fc: FrameContext) -> None:
        if fc.fs.glow == "sun2005":
            t0 = time.perf_counter()
            fc.table = build_sun_table(fc.storm.air)     # made per frame, not cached
            fc.times["table"] = time.perf_counter() - t0
            fc.info.update(sun_table=list(fc.table.G.shape))
        else:
            fc.table, fc.times["table"] = glow_table(fc.cache, fc.storm, fc.spacing, fc.glow_ms)
            fc.info.update(table_size=fc.table.n_u, truncation_km=fc.table.T, table_spacing=fc.table.spacing)
