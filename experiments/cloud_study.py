"""``cloud-study``: the fast path's clouds against the Mitsuba single-scattering reference.

For one scene at a reduced resolution, every variant of the cloud stage —
transmittance kernel (``splat`` / ``raymarch``) × LOD (ε of the scene / ε = 0)
— and the diagnostic variants that isolate one approximation each:

* ``T=15`` — the glow table truncated at 15 km instead of the scene's T
  (what the table's truncation costs);
* ``splat face 64 / 256`` — the cube's face resolution;
* for every row, the composition of glow and cloud: split per pixel at the
  cloud's mean extinction depth (ours) against the glow wholly in front of or
  behind the cloud;

is rendered and compared with the reference (equiangular single scattering,
from the cache; ``--render-reference`` makes it): relative MSE, the same with
the reference's noise subtracted, mean relative error, mean HDR-FLIP, the
brightness ratio; each also inside and outside the cloud's silhouette
(fast-path transmittance < 0.5 / ≥ 0.5), which separates the cloud's
billboard approximation from the glow, and away from the channel's image
(:data:`experiments.metrics.AWAY_PX`). The LOD is measured in the same run:
image(ε) against image(ε = 0) and the speed-up of the cloud-lighting stage
(Eq. 12 cuts + transmittance + Eq. 9 gather).

Rows are written one file each as they finish (``rows/NAME.json``); a killed
run resumes, a finished one does nothing (``--force`` redoes it).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

import scene
from scene.integrity import read_json
from scene.atomic import write_json
from scene.exr import write_exr

from .metrics import all_metrics, away_from_channel, region, rel_mse
from .provenance import provenance

LIGHTING_STAGES = ("cloud_lod", "cloud_transmittance", "cloud_gather")



def variants(s: scene.Scene) -> list[tuple[str, dict]]:
    """(name, scene overrides) of every row."""
    eps = s.fastpath.epsilon
    rows = []
    for kern in ("raymarch", "splat"):
        rows.append((f"{kern} lod eps={eps:g}", {"fastpath.transmittance": kern, "fastpath.lod": True}))
        rows.append((f"{kern} no-lod", {"fastpath.transmittance": kern, "fastpath.lod": False}))
    rows.append(("raymarch lod T=15", {"fastpath.transmittance": "raymarch", "fastpath.truncation": 15.0}))
    for face in (64, 256):
        rows.append((f"splat lod face={face}", {"fastpath.transmittance": "splat",
                                                "fastpath.kernels.face_size": face}))
    return rows


def run(s: scene.Scene, out: Path, width: int, height: int, ref_spp: int, ref_passes: int,
        render_reference: bool, scene_ref: str, force: bool = False, device: str = "auto") -> dict:
    from fastpath.renderer import FastRenderer
    from .references import ReferenceSettings, reference

    storm = scene.build_storm(s)
    settings = ReferenceSettings(scattering="single", spp=ref_spp, passes=ref_passes, width=width, height=height,
                                 integrator="equiangular")
    ref = reference(storm, settings, scene_ref=scene_ref, allow_render=render_reference)
    m, var = ref.mean, ref.variance
    away = away_from_channel(s, storm, width, height)
    rows_dir = out / "rows"
    rows_dir.mkdir(parents=True, exist_ok=True)
    r = FastRenderer(device=device)
    warmed = set()
    rows = {}
    for name, overrides in variants(s):
        path = rows_dir / (name.replace(" ", "_").replace("=", "") + ".json")
        old = read_json(path) if not force else None
        if old is not None and old.get("reference_key") == ref.sidecar.get("key"):  # measured against this one
            rows[name] = old
            print(f"{name}: done before ({path.name})", file=sys.stderr)
            continue
        sv = scene.with_overrides(s, overrides)
        st = scene.build_storm(sv)
        f = st.scene.fastpath
        warm = (f.transmittance, f.truncation, f.kernels)
        if warm not in warmed:  # shader compilation, the density volume, the table
            r.render(st, width, height)
            warmed.add(warm)
        frame = r.render(st, width, height, extra_layers=True)
        v = frame.layers["view"]
        inside = frame.layers["transmittance"][..., 0] < 0.5
        row = {"variant": name, "overrides": overrides, "reference_key": ref.sidecar.get("key"),
               "metrics": all_metrics(m, v, var), "cloud_pixels": region(m, var, v, inside),
               "clear_pixels": region(m, var, v, ~inside),
               "away_from_channel": region(m, var, v, away),
               "cloud_away_from_channel": region(m, var, v, inside & away), "times_s": frame.times,
               "lighting_s": sum(frame.times.get(k, 0.0) for k in LIGHTING_STAGES), "info": frame.info}
        # the composition of glow and cloud: ours (split per pixel at the cloud's mean depth) against the two simple
        # alternatives, the glow in front of the cloud (never attenuated) and behind it (attenuated by all of it)
        g, c, T = frame.layers["glow"], frame.layers["cloud"], frame.layers["transmittance"]
        row["composition"] = {
            "glow_split_at_cloud_depth": {"rel_mse": row["metrics"]["rel_mse"], "cloud_pixels": row["cloud_pixels"]},
            "glow_in_front": {"rel_mse": rel_mse(m, g + c), "cloud_pixels": region(m, var, g + c, inside)},
            "glow_behind": {"rel_mse": rel_mse(m, g * T + c), "cloud_pixels": region(m, var, g * T + c, inside)}}
        if overrides.get("fastpath.lod", True) and sv.fastpath.epsilon > 0:
            t0 = time.perf_counter()
            full = r.render(scene.with_fastpath(st, lod=False), width, height)
            row["vs_no_lod"] = {"rel_mse": rel_mse(full.layers["view"], v),
                                "lighting_speedup": sum(full.times.get(k, 0.0) for k in LIGHTING_STAGES) / row["lighting_s"],
                                "no_lod_lighting_s": sum(full.times.get(k, 0.0) for k in LIGHTING_STAGES),
                                "wall_s": time.perf_counter() - t0}
        write_exr(rows_dir / (path.stem + ".exr"), v, metadata={"scene_hash": st.hash, "variant": name})
        write_json(path, row)
        rows[name] = row
        mm = row["metrics"]
        aw = row["away_from_channel"]
        print(f"{name:24s} rel MSE {mm['rel_mse']:.4f} (noise-free {mm['rel_mse_debiased']:.4f}; away from the channel "
              f"{aw.get('rel_mse_debiased', float('nan')):.4f}, in cloud {row['cloud_away_from_channel'].get('rel_mse_debiased', float('nan')):.4f}), FLIP {mm['flip_hdr']:.3f}, "
              f"ratio {np.round(mm['mean_ratio'], 3).tolist()}, frame {frame.times['total']:.2f} s"
              + (f", LOD ×{row['vs_no_lod']['lighting_speedup']:.1f} at rel MSE {row['vs_no_lod']['rel_mse']:.2e}"
                 if "vs_no_lod" in row else ""), file=sys.stderr)
    sweep = lod_sweep(s, width, height, out / "lod-sweep.json", r,
                      force=force)
    write_exr(out / "reference.exr", m, {"variance": var}, metadata={"key": ref.sidecar["key"]})
    summary = {"scene": s.name, "scene_hash": storm.hash, "resolution": [width, height],
               "reference": {k: ref.sidecar[k] for k in ("key", "spp", "integrator", "scattering") if k in ref.sidecar},
               "rows": rows, "lod_sweep": sweep, "command": "python -m " + " ".join(["experiments"] + sys.argv[1:]),
               "provenance": provenance()}
    write_json(out / "cloud-study.json", summary)
    scene.save(s, out / "scene.toml")
    _plot(out, m, rows_dir, rows)
    return summary


LOD_EPSILONS = (0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0)


def lod_sweep(s: scene.Scene, width: int, height: int, path: Path, renderer, force: bool = False,
              epsilons=LOD_EPSILONS, kernel: str = "raymarch") -> list[dict]:
    """ε against ε = 0 in one run: relative MSE of the view, cuts, and the cloud-lighting speed-up.

    Resumable: finished ε values are kept in ``path`` (rewritten atomically after each one)."""
    storm = scene.build_storm(scene.with_overrides(s, {"fastpath.transmittance": kernel}))
    prev = None if force else read_json(path)
    done = {e["epsilon"]: e for e in prev["points"]} if prev else {}
    no_lod = scene.with_fastpath(storm, lod=False)
    renderer.render(no_lod, width, height)  # warm
    ref = renderer.render(no_lod, width, height)
    t_ref = sum(ref.times.get(k, 0.0) for k in LIGHTING_STAGES)
    points = []
    for eps in epsilons:
        if eps in done:
            points.append(done[eps])
            continue
        f = renderer.render(scene.with_fastpath(storm, epsilon=eps, lod=True), width, height)
        t = sum(f.times.get(k, 0.0) for k in LIGHTING_STAGES)
        points.append({"epsilon": eps, "rel_mse_vs_no_lod": rel_mse(ref.layers["view"], f.layers["view"]),
                       "lighting_s": t, "no_lod_lighting_s": t_ref, "lighting_speedup": t_ref / t,
                       "cut_total": f.info["cut_total"], "no_lod_cut_total": ref.info["cut_total"]})
        write_json(path, {"kernel": kernel, "resolution": [width, height], "points": points})
        p = points[-1]
        print(f"LOD ε = {eps:g}: cuts {p['cut_total']} of {p['no_lod_cut_total']}, lighting ×{p['lighting_speedup']:.1f}, "
              f"rel MSE vs ε = 0 {p['rel_mse_vs_no_lod']:.2e}", file=sys.stderr)
    write_json(path, {"kernel": kernel, "resolution": [width, height], "points": points})
    return points


def _plot(out: Path, ref: np.ndarray, rows_dir: Path, rows: dict) -> None:
    """A panel per variant: log radiance and log₂ ratio against the reference."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from scene.exr import read_exr

    names = list(rows)
    fig, ax = plt.subplots(2, len(names) + 1, figsize=(3.2 * (len(names) + 1), 5.2))
    lum = lambda x: x.mean(axis=-1)  # noqa: E731
    lo, hi = np.log10(np.percentile(lum(ref), 1) + 1e-12), np.log10(lum(ref).max())
    ax[0, 0].imshow(np.log10(lum(ref) + 1e-12), vmin=lo, vmax=hi)
    ax[0, 0].set_title("Mitsuba single", fontsize=8)
    ax[1, 0].axis("off")
    for i, n in enumerate(names, 1):
        img = read_exr(rows_dir / (n.replace(" ", "_").replace("=", "") + ".exr"))[0]
        ax[0, i].imshow(np.log10(lum(img) + 1e-12), vmin=lo, vmax=hi)
        ax[0, i].set_title(n, fontsize=8)
        im = ax[1, i].imshow(np.log2(np.maximum(lum(img), 1e-12) / np.maximum(lum(ref), 1e-12)), vmin=-3, vmax=3,
                             cmap="RdBu_r")
        ax[1, i].set_title(f"log2 fast/ref, relMSE {rows[n]['metrics']['rel_mse']:.3f}", fontsize=7)
    for a in ax.ravel():
        a.set_xticks([])
        a.set_yticks([])
    fig.colorbar(im, ax=ax[1, :].tolist(), shrink=0.8)
    path = out / "cloud-study.png"
    fig.savefig(path.with_suffix(".tmp.png"), dpi=80)
    path.with_suffix(".tmp.png").replace(path)
    plt.close(fig)
