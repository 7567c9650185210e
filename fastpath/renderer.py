"""The fast path's frame: the layers of a storm image and their timings.

Layers (radiance W km⁻² sr⁻¹ at 675/520/460 nm, (H, W, 3), row 0 at the top):
``glow`` (paper §4.1), ``strokes`` (§3); the composite is their sum (the
clouds of §4.2 join with their issue).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import moderngl
import numpy as np

from scene import Storm

from .context import create_context, renderer_info
from .glow import render_glow, render_glow_sun
from .glow_sun import build_sun_table
from .glow_table import GlowTable, build_table

GLOW_MODELS = ("table", "sun2005")
from .strokes import render_strokes


@dataclass
class Frame:
    layers: dict[str, np.ndarray]
    """Named (H, W, 3) float32 radiance layers."""
    composite: np.ndarray
    """The final image."""
    times: dict[str, float] = field(default_factory=dict)
    """Seconds per stage (table precompute, glow, strokes, total)."""
    info: dict = field(default_factory=dict)
    """GL renderer, table settings: for the sidecar."""


class FastRenderer:
    """Owns one GL context; renders frames of storms."""

    def __init__(self, ctx: moderngl.Context | None = None, device: str = "auto"):
        self.ctx = ctx or create_context(device)
        self._tables: dict[tuple, GlowTable] = {}

    def table(self, storm: Storm, spacing: str = "uniform") -> tuple[GlowTable, float]:
        """The glow table for the storm's air and settings (cached), and its precompute time."""
        r = storm.scene.render
        key = (tuple(storm.air.sigma_t), tuple(storm.air.sigma_s_rayleigh), tuple(storm.air.sigma_s_haze),
               storm.air.haze_g, r.truncation, r.table_size, spacing)
        if key in self._tables:
            return self._tables[key], 0.0
        t0 = time.perf_counter()
        tab = build_table(storm.air, r.truncation, r.table_size, r.table_size, spacing)
        dt = time.perf_counter() - t0
        self._tables[key] = tab
        return tab, dt

    def render(self, storm: Storm, width: int | None = None, height: int | None = None,
               spacing: str = "uniform", glow_model: str = "table") -> Frame:
        """One frame. ``glow_model``: 'table' (the paper's, truncated at T) or 'sun2005' (density-independent,
        whole rays; :mod:`fastpath.glow_sun`)."""
        if glow_model not in GLOW_MODELS:
            raise ValueError(f"glow_model = {glow_model!r}: must be one of {GLOW_MODELS}")
        cam = storm.scene.camera
        w, h = width or cam.width, height or cam.height
        times = {}
        t_all = time.perf_counter()
        t0 = time.perf_counter()
        if glow_model == "sun2005":
            tab = build_sun_table(storm.air)
            times["table"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            glow = render_glow_sun(self.ctx, tab, cam, storm.sources.position, storm.sources.intensity, w, h)
        else:
            tab, times["table"] = self.table(storm, spacing)
            t0 = time.perf_counter()
            glow = render_glow(self.ctx, tab, cam, storm.sources.position, storm.sources.intensity, w, h)
        self.ctx.finish()
        times["glow"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        strokes = render_strokes(self.ctx, storm.segments, cam, storm.air.sigma_t, w, h)
        self.ctx.finish()
        times["strokes"] = time.perf_counter() - t0
        times["total"] = time.perf_counter() - t_all
        layers = {"glow": glow, "strokes": strokes}
        info = {"gl": renderer_info(self.ctx), "glow_model": glow_model, "resolution": [w, h],
                "point_sources": len(storm.sources)}
        if glow_model == "table":
            info.update(table_size=tab.n_u, truncation_km=tab.T, table_spacing=tab.spacing)
        else:
            info.update(sun_table=list(tab.G.shape), phase_degree=tab.K)
        return Frame(layers=layers, composite=glow + strokes, times=times, info=info)
