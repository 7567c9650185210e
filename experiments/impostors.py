"""``impostors``: the fly-through with and without hierarchical impostors (paper §4.3), and the popping.

For the scene's camera path (``[animation]``), one run renders every frame
twice with one warm renderer: without impostors (every leaf a billboard, the
reference) and with the impostors of :mod:`fastpath.impostors` at each
(C_dist, C_ang, crossfade) point. The lightning does not move, so both use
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
resumes, a finished one does nothing (``--force`` redoes it). The reference
frames are rendered again by every invocation that has a point to do, so
the time ratio is always of one run.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

import scene
from scene.atomic import write_json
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


def _render_path(r, storm, cams, width, height, impostors=None) -> tuple[list, list[dict], float]:
    """Frames as (composite, cloud alone, transmittance), their stage times, and the total render time."""
    frames, rows = [], []
    t_all = 0.0
    for cam in cams:
        f = r.render(storm, width, height, camera=cam, reuse_lighting=True, impostors=impostors)
        t_all += f.times["total"]
        frames.append((f.composite.astype(np.float64), f.cloud.astype(np.float64),
                       f.layers["transmittance"][..., 0].astype(np.float64)))
        rows.append({"times_s": f.times, **({"impostors": f.info["impostors"]} if impostors is not None else {})})
    return frames, rows, t_all


def _key(c_dist: float, c_ang: float, fade: int) -> str:
    return f"cdist={c_dist:g}_cang={c_ang:g}_fade={fade}"


def run(s: scene.Scene, out: Path, width: int, height: int, c_dists: list[float], c_angs: list[float],
        fades: list[int], frames: int | None = None, force: bool = False, device: str = "auto") -> dict:
    from fastpath.impostors import ImpostorSettings
    from fastpath.renderer import FastRenderer

    if frames is not None:
        s = scene.with_overrides(s, {"animation.frames": frames})
    if not s.animation.keyframes:
        raise ValueError(f"scene {s.name!r} has no camera path: give [[animation.keyframes]] (at least two)")
    settings = [ImpostorSettings(c_dist=float(c), c_ang=float(a), crossfade_frames=int(k))
                for c in c_dists for a in c_angs for k in fades]  # validates every value first
    cams = camera_path(s)
    storm = scene.build_storm(s)
    pts = out / "points"
    pts.mkdir(parents=True, exist_ok=True)
    todo = [st for st in settings if force or not (pts / f"{_key(st.c_dist, st.c_ang, st.crossfade_frames)}.json").exists()]
    rows = []
    if todo:
        r = FastRenderer(device=device)
        r.render(storm, width, height, camera=cams[0], reuse_lighting=True)  # warm: tables, volume, lighting, shaders
        t0 = time.perf_counter()
        ref, ref_rows, t_ref = _render_path(r, storm, cams, width, height)
        print(f"without impostors: {len(cams)} frames, {t_ref:.2f} s ({time.perf_counter() - t0:.1f} s wall)",
              file=sys.stderr)
        for st in todo:
            cache = r.impostor_cache(st, cams[0], height)
            warm = r.impostor_cache(st, cams[0], height)
            r.render(storm, width, height, camera=cams[0], reuse_lighting=True, impostors=warm)  # warm its shaders
            warm.release()
            test, test_rows, t_imp = _render_path(r, storm, cams, width, height, impostors=cache)
            cache.release()
            err = [rel_mse(a[0], b[0]) for a, b in zip(ref, test)]
            err_cloud = [rel_mse(a[1], b[1]) for a, b in zip(ref, test)]
            err_t = [float(np.mean(np.abs(a[2] - b[2]))) for a, b in zip(ref, test)]
            flip = [flip_hdr(a[0], b[0])[0] for a, b in zip(ref, test)]
            pop = popping([a[0] for a in ref], [b[0] for b in test])
            pop_cloud = popping([a[1] for a in ref], [b[1] for b in test])
            row = {"c_dist": st.c_dist, "c_ang": st.c_ang, "crossfade_frames": st.crossfade_frames,
                   "texture_size": cache.size, "time_without_s": t_ref, "time_with_s": t_imp,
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
            write_json(pts / f"{_key(st.c_dist, st.c_ang, st.crossfade_frames)}.json", row)
            print(f"C_dist {st.c_dist:g}, C_ang {st.c_ang:g}, crossfade {st.crossfade_frames}: {t_imp:.2f} s "
                  f"(×{row['speedup']:.2f}), rel MSE mean {row['rel_mse_mean']:.2e} max {row['rel_mse_max']:.2e} "
                  f"(cloud alone {row['cloud_rel_mse_mean']:.2e}), popping mean {row['popping_mean']:.2e} "
                  f"(cloud alone {row['cloud_popping_mean']:.2e})", file=sys.stderr)
    for st in settings:
        rows.append(json.loads((pts / f"{_key(st.c_dist, st.c_ang, st.crossfade_frames)}.json").read_text()))
    res = {"scene": s.name, "resolution": [width, height], "frames": len(cams), "paper": PAPER, "points": rows,
           "note": "speedup = time without / with impostors, both measured in the invocation that made the row",
           "command": "python -m " + " ".join(["experiments"] + sys.argv[1:]), "provenance": provenance()}
    write_json(out / "impostors.json", res)
    scene.save(s, out / "scene.toml")
    _plot(out / "impostors.png", rows)
    return res


def _plot(path: Path, rows: list[dict]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(14, 3.8))
    for row in rows:
        lab = f"C_dist {row['c_dist']:g}, C_ang {row['c_ang']:g}, fade {row['crossfade_frames']}"
        pf = row["per_frame"]
        ax[0].plot(pf["rel_mse"], label=lab)
        ax[1].plot(pf["popping"], label=lab)
    for row in rows:
        mk = "*" if (row["c_dist"], row["c_ang"]) == (PAPER["c_dist"], PAPER["c_ang"]) else "o"
        ax[2].plot(row["speedup"], row["rel_mse_mean"], mk, ms=10 if mk == "*" else 5,
                   color="C3" if row["crossfade_frames"] else "C0")
        ax[2].annotate(f"{row['c_dist']:g}/{row['c_ang']:g}", (row["speedup"], row["rel_mse_mean"]), fontsize=6)
    ax[0].set_ylabel("rel MSE vs no impostors")
    ax[1].set_ylabel("popping P_f")
    for a in ax[:2]:
        a.set_xlabel("frame")
        a.set_yscale("log")
    ax[0].legend(fontsize=5)
    ax[2].set_xlabel("speed-up (time without / with)")
    ax[2].set_ylabel("mean rel MSE")
    ax[2].set_yscale("log")
    ax[2].axhline(0.01, color="k", ls=":", lw=0.8)
    ax[2].axvline(4.0, color="k", ls=":", lw=0.8)
    ax[2].set_title("C_dist/C_ang; star: paper's 0.1/5; red: crossfade", fontsize=8)
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=90)
    tmp.replace(path)
    plt.close(fig)
