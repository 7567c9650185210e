"""``glow-study``: how accurate is the glow table, and how much light does the truncation T drop?

1. Table accuracy: the fast path's lookup (the NumPy oracle of the GL pass,
   :func:`fastpath.paper.glow_table.glow_lookup`) against direct quadrature of the
   same truncated integral (:func:`scene.quadrature.single_scattering_point_lights`
   with ``truncation=T``) per pixel, for table sizes 32…512 and both v
   spacings; pixels within 1 px of a source's projection excluded. Writes the
   error-vs-size plot and the relative-error map at the scene's table size.
2. The density-independent whole-ray table (:mod:`fastpath.beyond.glow_sun`, beyond
   the paper) against the *uncut* quadrature, for its resolution n_xi in ξ.
3. Truncation: the fraction of the uncut single-scattering glow (what the
   Mitsuba reference computes) that the window |u| ≤ T, v ≤ T keeps, for
   several T — the part of the fast path's error that T explains — and the
   T that keeps 99 % of it for the scene at hand.

Output: ``results/glow-study/<scene>/study.json`` and PNG plots.
"""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import scene  # noqa: E402
from scene.atomic import write_json, write_via  # noqa: E402
from scene.camera import far_from_points, pixel_directions  # noqa: E402
from scene.quadrature import single_scattering_point_lights  # noqa: E402

from .provenance import provenance  # noqa: E402

SIZES = (32, 64, 128, 256, 512)
KEEP = 0.99
"""The share of the uncut glow whose truncation T the study reports (:func:`experiments.truncation.truncation_keeping`)."""
SPACINGS = ("uniform", "quadratic", "geometric")


def _save(fig, path):
    write_via(path, lambda p: fig.savefig(p, dpi=90, format="png"))
    plt.close(fig)


def run(s: scene.Scene, out: Path, width: int, truncations=(0.5, 1.5, 5.0, 15.0, 50.0)) -> dict:
    from fastpath.paper.glow_table import build_table, glow_lookup

    storm = scene.build_storm(s)
    h = max(1, round(width * s.camera.height / s.camera.width))
    cam = scene.CameraSpec(**{**s.camera.__dict__, "width": width, "height": h})
    d, o = pixel_directions(cam), np.asarray(cam.position)
    src = storm.sources
    T = s.fastpath.truncation
    t0 = time.perf_counter()
    direct = single_scattering_point_lights(o, d, src.position, src.intensity, storm.air, truncation=T)
    t_direct = time.perf_counter() - t0
    mask = far_from_points(cam, src.position, 1.0) & np.all(direct > 1e-12 * direct.max(), axis=-1)
    rows = []
    maps = {}
    for spacing in SPACINGS:
        for n in SIZES:
            t0 = time.perf_counter()
            tab = build_table(storm.air, T, n, n, spacing)
            t_tab = time.perf_counter() - t0
            got = glow_lookup(tab, o, d, src.position, src.intensity)
            rel = np.abs(got - direct).max(axis=-1) / direct.max(axis=-1).clip(1e-300)
            rows.append({"spacing": spacing, "size": n, "precompute_s": t_tab,
                         "mean_rel_error": float(rel[mask].mean()), "max_rel_error": float(rel[mask].max()),
                         "p99_rel_error": float(np.percentile(rel[mask], 99))})
            if n == s.fastpath.table_size:
                maps[spacing] = np.where(mask, rel, np.nan)
    uncut = single_scattering_point_lights(o, d, src.position, src.intensity, storm.air)
    from fastpath.beyond.glow_sun import MAX_XI_NODES, build_sun_table, sun_lookup, xi_nodes
    sun_rows = []
    n_default = xi_nodes(storm.air.haze_g)
    for n_xi in sorted({128, n_default, min(2 * n_default, MAX_XI_NODES)}):
        t0 = time.perf_counter()
        st = build_sun_table(storm.air, n_xi=n_xi)
        t_tab = time.perf_counter() - t0
        got = sun_lookup(st, o, d, src.position, src.intensity)
        rel = np.abs(got - uncut).max(axis=-1) / uncut.max(axis=-1).clip(1e-300)
        sun_rows.append({"n_xi": n_xi, "default": n_xi == n_default, "size": list(st.G.shape[1:]),
                         "precompute_s": t_tab, "mean_rel_error_vs_uncut": float(rel[mask].mean()),
                         "max_rel_error_vs_uncut": float(rel[mask].max())})
    from .truncation import truncation_keeping
    T_99 = truncation_keeping(storm, KEEP)
    trunc_rows = []
    for Tt in truncations:
        cut = direct if Tt == T else single_scattering_point_lights(o, d, src.position, src.intensity, storm.air,
                                                                     truncation=Tt)
        trunc_rows.append({"T_km": Tt, "kept_fraction": (cut.sum(axis=(0, 1)) / uncut.sum(axis=(0, 1))).tolist()})

    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6, 4))
    for spacing, mk in zip(SPACINGS, ("o-", "s--", "^:")):
        rr = [r for r in rows if r["spacing"] == spacing]
        ax.loglog([r["size"] for r in rr], [r["max_rel_error"] for r in rr], mk, label=f"{spacing}: max")
        ax.loglog([r["size"] for r in rr], [r["mean_rel_error"] for r in rr], mk, alpha=0.5, label=f"{spacing}: mean")
    ax.axhline(5e-3, color="r", lw=0.8, label="0.5 % target")
    ax.axvline(s.fastpath.table_size, color="k", lw=0.8, ls=":", label="paper: 128")
    ax.set_xlabel("table size n (n × n)")
    ax.set_ylabel("relative error vs direct quadrature")
    ax.set_title(f"{s.name}: glow table lookup error ({width}×{h})")
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, out / "table_error.png")
    fig, axes = plt.subplots(1, len(maps), figsize=(5 * len(maps), 3.4))
    for ax, (spacing, m) in zip(np.atleast_1d(axes), maps.items()):
        im = ax.imshow(np.log10(m), cmap="magma")
        ax.set_title(f"log10 rel. error, {spacing}, n = {s.fastpath.table_size}")
        fig.colorbar(im, ax=ax)
    fig.tight_layout()
    _save(fig, out / "error_map.png")
    fig, ax = plt.subplots(figsize=(6, 4))
    for c, name in enumerate(("675 nm", "520 nm", "460 nm")):
        ax.semilogx([r["T_km"] for r in trunc_rows], [r["kept_fraction"][c] for r in trunc_rows], "o-", label=name)
    ax.axvline(T, color="k", ls=":", lw=0.8, label=f"scene T = {T:g} km")
    ax.set_xlabel("truncation T (km)")
    ax.set_ylabel("glow kept / uncut single scattering")
    ax.set_title(f"{s.name}: what the truncation keeps")
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, out / "truncation.png")
    result = {"scene": s.name, "scene_hash": storm.hash, "resolution": [width, h], "truncation_km": T,
              "direct_quadrature_s": t_direct, "pixels_compared": int(mask.sum()), "table": rows, "sun2005": sun_rows,
              "truncation": trunc_rows, f"T_keeping_{round(KEEP * 100)}_percent_km": T_99,
              "provenance": provenance()}
    write_json(out / "study.json", result)
    return result
