"""``impostors``: the fly-through with and without hierarchical impostors (paper §4.3), and the popping.

For the scene's camera path (``[animation]``), every (C_dist, C_ang,
crossfade) point renders each frame twice with one warm renderer, alternating
per frame: without impostors (every leaf a billboard, the reference) and with
the impostors of :mod:`fastpath.paper.impostors` — so the two times of a point are
measured under the same load. The lightning does not move, so both use
the same cloud lighting, computed once (``reuse_lighting``: the cuts and
optical depths do not depend on the eye; the phase toward the eye, which
does, is gathered per frame for the leaves drawn or re-rendered).

Per point: the total render time of the frames, its ratio to the reference
run measured in the same invocation, the per-frame relative MSE and mean
HDR-FLIP of the composite against the frame without impostors, the textures
re-rendered per frame, and the temporal (popping) error

    P_f = ‖(I_f − I_{f−1}) − (R_f − R_{f−1})‖₂ / ‖R_f‖₂,   f ≥ 1,

the part of the frame-to-frame change of the impostor render that the
reference render does not have (I impostor frames, R reference frames,
linear radiance): a texture that jumps when it is replaced shows as a spike.
Reported as its mean and maximum over the frames.

Rows are files (``points/cdist=…_cang=…_fade=….json``): a killed sweep
resumes, a finished one does nothing (``--force`` redoes it).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

import scene
from scene.integrity import read_json
from scene.atomic import write_json, write_via
from scene.camera import camera_path

from .metrics import flip_hdr, rel_mse
from .provenance import provenance

PAPER = {"c_dist": 0.1, "c_ang": 5.0, "frames": 30, "time_without_s": 130.0, "time_with_s": 30.0}
"""The paper's fly-through (§4.3)."""


def popping(reference: list[np.ndarray], test: list[np.ndarray]) -> list[float]:
    """P_f for f ≥ 1 (module docstring): lists of (H, W, 3) linear frames, reference first."""
    out = []
    for f in range(1, len(reference)):
        d = (test[f] - test[f - 1]) - (reference[f] - reference[f - 1])
        out.append(float(np.sqrt(np.sum(d * d) / max(np.sum(reference[f] ** 2), 1e-300))))
    return out


def _grab(f) -> tuple:
    return (f.composite.astype(np.float64), f.cloud.astype(np.float64),
            f.layers["transmittance"][..., 0].astype(np.float64))


def _render_paths(r, storm, cams, width, height, impostors) -> tuple[list, list, list[dict], list[dict]]:
    """Both renders of every frame, alternating per frame (without, then with impostors), so that any change
    of the machine's load falls on both alike. Frames are (composite, cloud alone, transmittance)."""
    ref, test, ref_rows, test_rows = [], [], [], []
    for cam in cams:
        a = r.render(storm, width, height, camera=cam, reuse_lighting=True)
        b = r.render(storm, width, height, camera=cam, reuse_lighting=True, impostors=impostors)
        ref.append(_grab(a))
        test.append(_grab(b))
        ref_rows.append({"times_s": a.times})
        test_rows.append({"times_s": b.times, "impostors": b.info["impostors"]})
    return ref, test, ref_rows, test_rows


def _key(c_dist: float, c_ang: float, fade: int) -> str:
    return f"cdist={c_dist:g}_cang={c_ang:g}_fade={fade}"


def run(s: scene.Scene, out: Path, width: int, height: int, c_dists: list[float], c_angs: list[float],
        fades: list[int], frames: int | None = None, force: bool = False, device: str = "auto") -> dict:
    from scene.settings import ImpostorSettings
    from fastpath.renderer import FastRenderer

    if frames is not None:
        s = scene.with_overrides(s, {"animation.frames": frames})
    if not s.animation.keyframes:
        raise ValueError(f"scene {s.name!r} has no camera path: give [[animation.keyframes]] (at least two)")
    settings = [ImpostorSettings(enabled=True, c_dist=float(c), c_ang_deg=float(a), crossfade_frames=int(k))
                for c in c_dists for a in c_angs for k in fades]  # validates every value first
    cams = camera_path(s)
    storm = scene.build_storm(s)
    pts = out / "points"
    pts.mkdir(parents=True, exist_ok=True)
    todo = [st for st in settings if force or not (pts / f"{_key(st.c_dist, st.c_ang_deg, st.crossfade_frames)}.json").exists()]
    rows = []
    if todo:
        r = FastRenderer(device=device)
        r.render(storm, width, height, camera=cams[0], reuse_lighting=True)  # warm: tables, volume, lighting, shaders
        for st in todo:
            cache = r.impostor_cache(st, cams[0], height)
            warm = r.impostor_cache(st, cams[0], height)
            r.render(storm, width, height, camera=cams[0], reuse_lighting=True, impostors=warm)  # warm its shaders
            warm.release()
            t0 = time.perf_counter()
            ref, test, ref_rows, test_rows = _render_paths(r, storm, cams, width, height, cache)
            cache.release()
            t_ref = float(sum(x["times_s"]["total"] for x in ref_rows))
            t_imp = float(sum(x["times_s"]["total"] for x in test_rows))
            wall = time.perf_counter() - t0
            err = [rel_mse(a[0], b[0]) for a, b in zip(ref, test)]
            err_cloud = [rel_mse(a[1], b[1]) for a, b in zip(ref, test)]
            err_t = [float(np.mean(np.abs(a[2] - b[2]))) for a, b in zip(ref, test)]
            flip = [flip_hdr(a[0], b[0])[0] for a, b in zip(ref, test)]
            pop = popping([a[0] for a in ref], [b[0] for b in test])
            pop_cloud = popping([a[1] for a in ref], [b[1] for b in test])
            row = {"c_dist": st.c_dist, "c_ang": st.c_ang_deg, "crossfade_frames": st.crossfade_frames,
                   "texture_size": cache.size, "time_without_s": t_ref, "time_with_s": t_imp, "wall_s": wall,
                   "speedup": t_ref / t_imp, "rel_mse_mean": float(np.mean(err)), "rel_mse_max": float(np.max(err)),
                   "cloud_rel_mse_mean": float(np.mean(err_cloud)), "cloud_rel_mse_max": float(np.max(err_cloud)),
                   "transmittance_mae_mean": float(np.mean(err_t)),
                   "flip_mean": float(np.mean(flip)), "popping_mean": float(np.mean(pop)),
                   "popping_max": float(np.max(pop)), "cloud_popping_mean": float(np.mean(pop_cloud)),
                   "cloud_popping_max": float(np.max(pop_cloud)), "per_frame": {
                       "rel_mse": err, "cloud_rel_mse": err_cloud, "transmittance_mae": err_t, "flip_hdr": flip,
                       "popping": [0.0] + pop, "cloud_popping": [0.0] + pop_cloud,
                       "rendered": [x["impostors"]["rendered"] for x in test_rows],
                       "impostors": [x["impostors"]["impostors"] for x in test_rows],
                       "leaves_direct": [x["impostors"]["leaves_direct"] for x in test_rows],
                       "time_with_s": [x["times_s"]["total"] for x in test_rows],
                       "time_without_s": [x["times_s"]["total"] for x in ref_rows]}}
            write_json(pts / f"{_key(st.c_dist, st.c_ang_deg, st.crossfade_frames)}.json", row)
            print(f"C_dist {st.c_dist:g}, C_ang {st.c_ang_deg:g}, crossfade {st.crossfade_frames}: {t_imp:.2f} s "
                  f"(×{row['speedup']:.2f}), rel MSE mean {row['rel_mse_mean']:.2e} max {row['rel_mse_max']:.2e} "
                  f"(cloud alone {row['cloud_rel_mse_mean']:.2e}), popping mean {row['popping_mean']:.2e} "
                  f"(cloud alone {row['cloud_popping_mean']:.2e})", file=sys.stderr)
    # the summary holds every point of the directory (earlier invocations' too: each row carries its own times)
    for f in sorted(pts.glob("*.json")):
        row = read_json(f)
        if row is not None:
            rows.append(row)
    rows.sort(key=lambda p: (p["c_dist"], p["c_ang"], p["crossfade_frames"]))
    res = {"scene": s.name, "resolution": [width, height], "frames": len(cams), "paper": PAPER, "points": rows,
           "note": "speedup = time without / with impostors, the frames of both rendered alternately in one run",
           "command": "python -m " + " ".join(["experiments"] + sys.argv[1:]), "provenance": provenance()}
    write_json(out / "impostors.json", res)
    scene.save(s, out / "scene.toml")
    _plot(out / "impostors.png", rows)
    return res


def _plot(path: Path, rows: list[dict]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 4, figsize=(18, 3.8))
    for row in rows:
        lab = f"C_dist {row['c_dist']:g}, C_ang {row['c_ang']:g}, fade {row['crossfade_frames']}"
        pf = row["per_frame"]
        ax[0].plot(pf["rel_mse"], label=lab)
        ax[1].plot(pf["cloud_rel_mse"], label=lab)
        ax[2].plot(pf["cloud_popping"], label=lab)
    for row in rows:
        paper = (row["c_dist"], row["c_ang"]) == (PAPER["c_dist"], PAPER["c_ang"])
        col = "C3" if row["crossfade_frames"] else "C0"
        for y, mk in ((row["rel_mse_mean"], "o"), (row["cloud_rel_mse_mean"], "s")):
            ax[3].plot(row["speedup"], y, mk, ms=9 if paper else 4, color=col, mfc=col if paper else "none")
        ax[3].annotate(f"{row['c_dist']:g}/{row['c_ang']:g}", (row["speedup"], row["cloud_rel_mse_mean"]), fontsize=6)
    for a, t in zip(ax[:3], ("composite: rel MSE vs no impostors", "cloud alone: rel MSE vs no impostors",
                             "cloud alone: popping P_f")):
        a.set_xlabel("frame")
        a.set_yscale("log")
        a.set_title(t, fontsize=8)
    ax[0].legend(fontsize=5)
    ax[3].set_xlabel("speed-up (time without / with)")
    ax[3].set_ylabel("mean per-frame rel MSE")
    ax[3].set_yscale("log")
    ax[3].axhline(0.01, color="k", ls=":", lw=0.8)
    ax[3].axvline(4.0, color="k", ls=":", lw=0.8)
    ax[3].set_title("o composite, □ cloud alone; C_dist/C_ang; filled: paper's 0.1/5; red: crossfade", fontsize=7)
    fig.tight_layout()
    write_via(path, lambda p: fig.savefig(p, dpi=90, format="png"))
    plt.close(fig)
