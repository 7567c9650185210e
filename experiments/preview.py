"""A quick look at a scene before any renderer: strokes, sources and cloud.

Three panels: the camera's view (the cloud's opacity 1 − exp(−τ) along each
pixel ray, τ by midpoint quadrature of κ_c ρ_c through the metaball field, with
the strokes and point sources projected by :func:`scene.camera.project`), and
side (x–z) and top (x–y) views of the cloud's column optical depth with the
strokes. This is a geometry preview, not a rendering: no light transport.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from scene import Storm  # noqa: E402
from scene.camera import directions_at, project  # noqa: E402
from scene.colour_space import to_display  # noqa: E402

from scene.atomic import write_via  # noqa: E402


def camera_opacity(storm: Storm, width: int, n_steps: int = 96) -> np.ndarray:
    """(h, w) opacity 1 − exp(−τ) of the cloud along the camera rays at a reduced resolution."""
    cam = storm.scene.camera
    height = max(1, round(width * cam.height / cam.width))
    sx, sy = cam.width / width, cam.height / height
    j, i = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    d = directions_at(cam, (i + 0.5) * sx, (j + 0.5) * sy)
    o = np.asarray(cam.position)
    lo, hi = storm.field.bounds()
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (lo - o) / d
        t1 = (hi - o) / d
    tn = np.nanmax(np.minimum(t0, t1), axis=-1).clip(0.0)
    tf = np.nanmin(np.maximum(t0, t1), axis=-1)
    hit = tf > tn
    tau = np.zeros(d.shape[:2])
    if hit.any():
        u = (np.arange(n_steps) + 0.5) / n_steps
        ts = tn[hit][:, None] + u[None, :] * (tf - tn)[hit][:, None]
        pts = o + ts[..., None] * d[hit][:, None, :]
        rho = storm.field.density(pts)
        tau[hit] = storm.cloud.kappa * rho.sum(axis=1) * (tf - tn)[hit] / n_steps
    return 1.0 - np.exp(-tau)


def write_preview(storm: Storm, path: str | Path, width: int = 240) -> Path:
    """Write the three-panel preview PNG atomically; returns its path."""
    cam = storm.scene.camera
    seg = storm.segments
    src = storm.sources
    colours = to_display(seg.intensity / seg.intensity.max())
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), gridspec_kw={"width_ratios": [1.5, 1, 1]})

    ax = axes[0]
    ax.imshow(camera_opacity(storm, width), cmap="gray", vmin=0, vmax=1,
              extent=(0, cam.width, cam.height, 0))
    (xy0, z0), (xy1, z1) = project(cam, seg.p0), project(cam, seg.p1)
    for k in np.flatnonzero((z0 > 0) & (z1 > 0)):
        ax.plot([xy0[k, 0], xy1[k, 0]], [xy0[k, 1], xy1[k, 1]], color=colours[k],
                lw=max(0.4, seg.width_px[k] * 0.6), solid_capstyle="round")
    sxy, sz = project(cam, src.position)
    ax.scatter(sxy[sz > 0, 0], sxy[sz > 0, 1], s=6, c="orange", zorder=3, label="point sources")
    ax.set_xlim(0, cam.width)
    ax.set_ylim(cam.height, 0)
    ax.set_facecolor("black")
    ax.set_title(f"camera view {cam.width}×{cam.height} (cloud opacity, strokes)")
    ax.legend(loc="lower right", fontsize=7)

    lo, hi = storm.scene.cloud.box_min, storm.scene.cloud.box_max
    h = storm.field.spacing
    for ax, (a, b), sum_axis, name in ((axes[1], (0, 2), 1, "side x–z"), (axes[2], (0, 1), 2, "top x–y")):
        col = storm.cloud.kappa * storm.grid.sum(axis=sum_axis) * h[sum_axis]
        ax.imshow(np.log1p(col).T, origin="lower", cmap="Blues_r", extent=(lo[a], hi[a], lo[b], hi[b]))
        for k in range(len(seg)):
            ax.plot([seg.p0[k, a], seg.p1[k, a]], [seg.p0[k, b], seg.p1[k, b]], color="yellow",
                    lw=max(0.4, seg.width_px[k] * 0.4))
        ax.scatter(src.position[:, a], src.position[:, b], s=4, c="orange", zorder=3)
        ax.set_xlabel("xyz"[a] + " (km)")
        ax.set_ylabel("xyz"[b] + " (km)")
        ax.set_title(f"{name}: log(1 + column τ), strokes")
        ax.set_aspect("equal")
        if b == 2:
            ax.set_ylim(min(0.0, lo[2]), hi[2])
            ax.set_facecolor("black")
    s = storm.summary()
    fig.suptitle(f"{s['name']}  [{s['hash']}]  {s['segments']} segments, {s['point_sources']} point sources, "
                 f"{s['metaballs']} metaballs on a {'×'.join(map(str, s['grid']))} grid", fontsize=10)
    fig.tight_layout()
    out = write_via(path, lambda p: fig.savefig(p, dpi=90, format="png"))
    plt.close(fig)
    return out
