"""``figures``: the paper's figures reproduced, each beside the Mitsuba images of the same scene.

* ``fig5`` — Fig. 5 (a) with and (b) without the octree (LOD ε = 0.2 vs every
  leaf for every source), and the time ratio of the two at the paper's
  720×480 (``--timing-width``; paper: 8 s vs 400 s, i.e. 50×), measured in
  one run (median of ``--repeats`` warm frames each).
* ``fig6`` — Fig. 6 (a)–(f): several strokes, pink lightning, and the
  sunset (``fig6e``, ``fig6f``: a bounded atmosphere, a low sun reddened by
  the scene's own air, a sky).
* ``fig7`` — the terrain (``fig7.toml``: a Lambertian ground lit by one
  stroke, beside the references) and the flight simulation: the scene's
  40-frame flight from take-off into the cloud with its random flashes,
  rendered by ``animate`` at ``--flight-width`` into ``fig7/flight/``
  (frames, ``animation.gif``, per-frame times).
* ``impostors`` — the §4.3 fly-through timing (paper: 130 s → 30 s) from the
  ``impostors`` experiment's row at the paper's C_dist = 0.1, C_ang = 5
  (``results/impostors/fig5-720/``; run there if it is missing).

Each scene row holds the fast path's image and the Mitsuba single-scattering
(equiangular) and multiple-scattering (``--ms-estimator``, the equiangular vpl
estimator by default) references at the figure's width, all tone-mapped with one exposure
(the single-scattering reference's). The multiple-scattering panel is the
image-space kernel estimate from the two (:mod:`groundtruth.kernel_estimate`:
single scattering as rendered, the higher orders filtered, its per-pixel error
in the caption). Each row has the metrics of :func:`experiments.metrics.all_metrics`, and
the fast path with the octave approximation of multiple scattering beside it
(``fastpath_ms``; beyond the paper, :mod:`fastpath.beyond.multiple_scattering`).
References come from the cache (or the stored test references); a missing one
is rendered with ``--render-reference``, otherwise its panel says which
command makes it. Rows are files (``rows/SCENE.json``): a killed run
resumes, a finished one does nothing (``--force`` redoes it). Writes
``figure.json`` (the paper's figures quoted beside ours), ``figure.pdf`` and a 2× ``figure.png``
into ``results/figures/FIG/``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

import scene
from scene.tomlio import to_dict
from scene.integrity import read_json
from scene.atomic import write_json
from scene.exr import write_exr

from .compare import exposure_of
from .references import kernel_panel
from .metrics import all_metrics, pool
from .presets import SCENES_DIR as SCENES
from .provenance import provenance

FIGURES = ("fig5", "fig6", "fig7", "impostors")
PAPER = {
    "fig5": {"what": "Fig. 5: one stroke, 50 point sources, ~10⁵ metaballs, 720×480",
             "time_with_octree_s": 8.0, "time_without_octree_s": 400.0, "speedup": 50.0,
             "machine": "Pentium 4 2 GHz, GeForce3 (2002)"},
    "fig6": {"what": "Fig. 6: (a, b) several strokes, (c, d) pink lightning, (e, f) sunset", "panels": 6},
    "fig7": {"what": "Fig. 7: terrain and flight simulation"},
    "impostors": {"what": "§4.3 fly-through, 30 frames, C_dist 0.1, C_ang 5", "time_without_s": 130.0,
                  "time_with_s": 30.0, "speedup": 130.0 / 30.0},
}
NOT_REPRODUCED: dict[str, str] = {}
ROWS = {"fig5": ("fig5",), "fig6": ("fig6a", "fig6b", "fig6c", "fig6d", "fig6e", "fig6f"), "fig7": ("fig7",)}
"""Each figure's rows: the presets it renders."""


def _reference(storm, mode: str, spp: int, width: int, height: int, render: bool, scene_ref: str, executor=None):
    from .references import MissingReference, reference, settings_for
    st = settings_for(mode, storm.scene.reference, spp=spp, passes=min(16, spp), width=width, height=height)
    try:
        return reference(storm, st, scene_ref=scene_ref, allow_render=render, executor=executor), None
    except MissingReference as e:
        return None, e.command


def ms_factor(width: int, height: int, ms_width: int | None) -> int:
    """The integer factor k = width / ms_width by which the fast path's ``width`` × ``height`` images are
    box-filtered to be measured against a multiple-scattering reference ``ms_width`` pixels wide (1 without
    one). The references' box reconstruction filter makes a k×k block's mean the pixel that covers it."""
    if ms_width is None or ms_width == width:
        return 1
    k = width // ms_width
    if ms_width > width or k * ms_width != width or height % k:
        raise ValueError(f"--ms-width {ms_width}: must divide --width {width} and its height {height} by the "
                         f"same integer (e.g. {width // 2} or {width // 4})")
    return k


def _height(s: scene.Scene, width: int) -> int:
    """The panels' height at ``width``: the camera's aspect."""
    return round(width * s.camera.height / s.camera.width)


def _scene_row(name: str, out: Path, width: int, spp: dict, render_reference: bool, renderer, lod_off: bool,
               executor=None, overrides: dict | None = None, ms_width: int | None = None) -> dict:
    s = scene.load(SCENES / f"{name}.toml")
    s = scene.with_overrides(s, overrides) if overrides else s
    height = _height(s, width)
    k = ms_factor(width, height, ms_width)
    storm = scene.build_storm(s)
    renderer.render(storm, width, height)  # warm
    frame = renderer.render(storm, width, height)
    images = {"fastpath": frame.composite.astype(np.float64)}
    row = {"scene": name, "scene_hash": storm.hash, "resolution": [width, height],
           "fastpath": {"times_s": frame.times, "info": frame.info}, "references": {}}
    # beyond the paper: the fast path's multiple-scattering approximation (cloud and glow), one more column
    from scene.settings import DEFAULT_MS_MODEL
    ms = scene.multiple_scattering_model(DEFAULT_MS_MODEL)
    ms_storm = scene.with_fastpath(storm, multiple_scattering=ms)  # same physics, same reference
    ms_T = ms_storm.scene.fastpath.table_truncation
    renderer.render(ms_storm, width, height)  # warm: its table
    fms = renderer.render(ms_storm, width, height)
    images["fastpath_ms"] = fms.composite.astype(np.float64)
    row["fastpath_ms"] = {"times_s": fms.times, "model": DEFAULT_MS_MODEL, "settings": to_dict(ms), "truncation_km": ms_T}
    if lod_off:
        f2 = renderer.render(scene.with_fastpath(storm, lod=False), width, height)
        images["fastpath_no_lod"] = f2.composite.astype(np.float64)
        row["fastpath_no_lod"] = {"times_s": f2.times}
    refs = {}
    for mode in ("single", "multiple"):
        f = k if mode == "multiple" else 1  # the multiple-scattering reference at width / k
        w, h = width // f, height // f
        ref, missing = _reference(storm, mode, spp[mode], w, h, render_reference, name, executor)
        if ref is None:
            row["references"][mode] = {"missing": True, "command": missing}
            continue
        refs[mode] = ref
        m, var, kernel = ref.mean.astype(np.float64), ref.variance, None
        single = refs.get("single") if f == 1 else _reference(storm, "single", spp["single"], w, h,
                                                               render_reference, name, executor)[0]
        if mode == "multiple" and single is not None:
            m, var, kernel = kernel_panel(single, ref, s.reference.image_kernel)
        images[f"mitsuba_{mode}"] = m
        # the comparison is of the radiance Mitsuba sees: the fast path's view layer (strokes are not in it)
        view, view_ms = (pool(fr.layers["view"].astype(np.float64), f) for fr in (frame, fms))
        row["references"][mode] = {
            "reference": ref.summary(), "resolution": [w, h], **({"kernel": kernel} if kernel else {}),
            "metrics": all_metrics(m, view, var), "metrics_ms_approximation": all_metrics(m, view_ms, var)}
    exp_src = images.get("mitsuba_single", images["fastpath"])
    row["exposure"] = exposure_of(exp_src)
    for k, img in images.items():
        write_exr(out / "images" / f"{name}.{k}.exr", img.astype(np.float32), metadata={"scene_hash": storm.hash})
    return row


def _fig5_timing(renderer, repeats: int, width: int) -> dict:
    """Frame time with and without the octree LOD (the paper's is at 720×480), medians of warm frames."""
    s = scene.load(SCENES / "fig5.toml")
    storm = scene.build_storm(s)
    w, h = width, round(width * s.camera.height / s.camera.width)
    out = {}
    for label, lod in (("with_octree", True), ("without_octree", False)):
        st = scene.with_fastpath(storm, lod=lod)
        renderer.render(st, w, h)  # warm
        ts = [renderer.render(st, w, h).times for _ in range(repeats)]
        tot = sorted(t["total"] for t in ts)
        out[label] = {"median_s": tot[len(tot) // 2], "all_s": tot,
                      "lighting_median_s": float(np.median([t.get("cloud_lod", 0) + t.get("cloud_transmittance", 0)
                                                            + t.get("cloud_gather", 0) for t in ts]))}
    out["speedup"] = out["without_octree"]["median_s"] / out["with_octree"]["median_s"]
    out["resolution"] = [w, h]
    return out


def run(which: list[str], out_root: Path, width: int, spp: dict, render_reference: bool, repeats: int = 3,
        force: bool = False, device: str = "auto", timing_width: int = 720, flight_width: int = 360,
        executor=None, overrides: dict | None = None, ms_width: int | None = None) -> dict:
    """``ms_width``: the multiple-scattering reference's width (None: the panels'; it must divide ``width``:
    :func:`ms_factor`). ``overrides``: scene fields set in every row's preset (the flags that alias them, e.g.
    ``--ms-estimator``: ``reference.ms_estimator``). ``executor`` (:mod:`experiments.executors`) renders missing references' passes as tasks (None: here);
    the fast-path frames stay in this process, where they are timed."""
    from fastpath.renderer import FastRenderer

    figs = list(FIGURES) if "all" in which else which
    for f in figs:
        if f not in FIGURES:
            raise ValueError(f"figure {f!r}: must be one of {', '.join(FIGURES)} or all")
    for name in (n for f in figs for n in ROWS.get(f, ())):  # before any work
        ms_factor(width, _height(scene.load(SCENES / f"{name}.toml"), width), ms_width)
    renderer = None
    done = {}
    for fig in figs:
        out = out_root / fig
        (out / "rows").mkdir(parents=True, exist_ok=True)
        res = {"figure": fig, "paper": PAPER[fig], "rows": [], "not_reproduced": {}}
        if fig == "fig7":
            res["flight"] = _flight(out / "flight", flight_width, force, device)
        if fig == "impostors":
            res["impostors"] = _impostor_row(out_root.parent / "impostors" / "fig5-720", force, device)
        names = ROWS.get(fig, ())
        if fig == "fig6":
            res["not_reproduced"].update({k: v for k, v in NOT_REPRODUCED.items() if k.startswith("fig6")})
        for name in names:
            path = out / "rows" / f"{name}.json"
            row = read_json(path) if not force else None
            if row is not None:
                res["rows"].append(row)
                continue
            if renderer is None:
                renderer = FastRenderer(device=device)
            t0 = time.perf_counter()
            row = _scene_row(name, out, width, spp, render_reference, renderer, lod_off=(fig == "fig5"),
                             executor=executor, overrides=overrides, ms_width=ms_width)
            write_json(path, row)
            res["rows"].append(row)
            print(f"{fig}: {name} done in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
        if fig == "fig5":
            tpath = out / "rows" / f"timing-{timing_width}.json"
            timing = read_json(tpath) if not force else None
            if timing is not None:
                res["timing"] = timing
            else:
                if renderer is None:
                    renderer = FastRenderer(device=device)
                res["timing"] = _fig5_timing(renderer, repeats, timing_width)
                write_json(tpath, res["timing"])
            t = res["timing"]
            print(f"fig5 at {t['resolution'][0]}×{t['resolution'][1]}: {t['with_octree']['median_s']:.2f} s with the octree, "
                  f"{t['without_octree']['median_s']:.2f} s without (×{t['speedup']:.1f}; paper 8 s vs 400 s)",
                  file=sys.stderr)
        res["table"] = _quote_table(fig, res)
        res["command"] = "python -m " + " ".join(["experiments"] + sys.argv[1:])
        res["provenance"] = provenance()
        if res["rows"]:
            _plot(out / "figure.png", out, res["rows"])
            res["viewers"] = _viewers(out, res["rows"])
        write_json(out / "figure.json", res)
        done[fig] = res
    return done


def _flight(path: Path, width: int, force: bool, device: str) -> dict:
    """Fig. 7's flight simulation: ``animate`` on fig7.toml (resumable; it keeps finished frames)."""
    from .animate import run as run_animate
    s = scene.load(SCENES / "fig7.toml")
    res = run_animate(s, path, force=force, device=device, width=width,
                      height=max(1, round(width * s.camera.height / s.camera.width)))
    lit = [f for f in res["frames"] if f.get("flashes_lit")]
    rel = path.name  # paths relative to the figure's folder, which moves with the results
    return {"source": f"{rel}/frames.json", "gif": f"{rel}/{res['gif']}", "mp4": f"{rel}/{res['mp4']}",
            "frames": res["n_frames"],
            "fps": res["fps"], "flashes": len(res["flashes"]), "frames_with_light": len(lit),
            "width": width, "total_render_s": res["total_render_s"],
            "mean_lit_frame_s": float(np.mean([f["times_s"]["total"] for f in lit])) if lit else None}


def _impostor_row(path: Path, force: bool, device: str) -> dict:
    """The §4.3 fly-through's row from the ``impostors`` result in ``path`` (run there if missing); its
    ``source`` relative to the results folder."""
    from .impostors import run as run_impostors
    f = path / "impostors.json"
    if not f.exists():
        s = scene.load(SCENES / "fig5.toml")
        run_impostors(s, path, s.camera.width, s.camera.height, [0.1], [5.0], [0], force=force, device=device)
    res = json.loads(f.read_text())
    paper = [p for p in res["points"] if (p["c_dist"], p["c_ang"], p["crossfade_frames"]) == (0.1, 5.0, 0)]
    keep = ("c_dist", "c_ang", "crossfade_frames", "time_without_s", "time_with_s", "speedup", "rel_mse_mean",
            "cloud_rel_mse_mean", "popping_mean", "flip_mean")
    return {"source": str(f.relative_to(path.parent.parent)), "resolution": res["resolution"], "frames": res["frames"],
            "paper_settings": {k: paper[0][k] for k in keep} if paper else None,
            "all": [{k: p[k] for k in keep} for p in res["points"]]}


def _quote_table(fig: str, res: dict) -> list[dict]:
    """The paper's figure beside ours: rows of {quantity, paper, ours}."""
    rows = []
    if fig == "fig5" and "timing" in res:
        t = res["timing"]
        rows += [{"quantity": "frame with octree, s", "paper": 8.0, "ours": t["with_octree"]["median_s"]},
                 {"quantity": "frame without octree, s", "paper": 400.0, "ours": t["without_octree"]["median_s"]},
                 {"quantity": "speed-up", "paper": 50.0, "ours": t["speedup"]}]
    if fig == "impostors" and res.get("impostors", {}).get("paper_settings"):
        p = res["impostors"]["paper_settings"]
        rows += [{"quantity": "30 frames without impostors, s", "paper": 130.0, "ours": p["time_without_s"]},
                 {"quantity": "30 frames with impostors, s", "paper": 30.0, "ours": p["time_with_s"]},
                 {"quantity": "speed-up", "paper": 130.0 / 30.0, "ours": p["speedup"]},
                 {"quantity": "mean per-frame rel MSE (composite / cloud alone)", "paper": None,
                  "ours": [p["rel_mse_mean"], p["cloud_rel_mse_mean"]]}]
    if fig == "fig7" and res.get("flight"):
        f = res["flight"]
        rows += [{"quantity": f"flight: frames ({f['fps']:g} fps) / flashes / frames with light", "paper": "shown",
                  "ours": [f["frames"], f["flashes"], f["frames_with_light"]]},
                 {"quantity": f"flight: mean lit frame at {f['width']} px wide, s", "paper": None,
                  "ours": f["mean_lit_frame_s"]}]
    for row in res["rows"]:
        for mode, r in row["references"].items():
            if "metrics" in r:
                rows.append({"quantity": f"{row['scene']}: rel MSE vs Mitsuba {mode}", "paper": None,
                             "ours": r["metrics"]["rel_mse"]})
            if "metrics_ms_approximation" in r:
                rows.append({"quantity": f"{row['scene']}: rel MSE vs Mitsuba {mode}, with the multiple-scattering "
                                         "approximation (beyond the paper)", "paper": None,
                             "ours": r["metrics_ms_approximation"]["rel_mse"]})
    for k, why in res["not_reproduced"].items():
        rows.append({"quantity": k, "paper": "shown", "ours": f"not reproduced: {why}"})
    return rows


COLUMNS = {"fastpath": "fast path (the paper's method)", "fastpath_no_lod": "fast path, no octree LOD",
           "fastpath_ms": "fast path + multiple-scattering approx.", "mitsuba_single": "Mitsuba single scattering",
           "mitsuba_multiple": "Mitsuba multiple scattering"}
"""The figure's panels by image name, in their order."""


def _estimated_by(ref: dict) -> str:
    """Where a multiple-scattering reference's error estimate comes from, and its caveat: a few passes'
    estimate reads low where the estimator's tail is heavy (``convergence --group-passes``,
    docs/multiple-scattering.md)."""
    n = ref.get("passes")
    if ref.get("scattering") != "multiple" or not n:
        return ""
    return f"; estimated from {n} passes, low where their tail is heavy"


def _panel_caption(row: dict, col: str) -> str:
    """The panel's caption line (:func:`experiments.figure_style.caption`) from its row's record."""
    from .figure_style import caption
    refs, res = row["references"], row["resolution"]
    if col.startswith("mitsuba_"):
        rec = refs[col.removeprefix("mitsuba_")]
        r, k, res = rec["reference"], rec.get("kernel"), rec.get("resolution", res)
        e = (r.get("rel_std_error") or {}).get("median")
        name = "Mitsuba " + (f"equiangular {r['sampling']}" if r.get("integrator") == "equiangular" else "volpath")
        if k:
            noise_from = " from the passes' spread" if "spread" in k.get("variance_from", "") else ""
            return caption(name + " + image-space kernel", None, r.get("spp"), res, r.get("wall_time_s"),
                           f"per-pixel rel. error {k['median']:.2g} (median; noise{noise_from} and est. bias"
                           f"{_estimated_by(r)}), "
                           f"kernel σ {k['radius_median']:g} px (median)")
        return caption(name, None, r.get("spp"), res, r.get("wall_time_s"), None if e is None else
                       f"per-pixel rel. std. error {e:.2g} (median{_estimated_by(r)})")
    if col == "fastpath_ms":
        mult = refs.get("multiple") or {}
        m, at = mult.get("metrics_ms_approximation"), mult.get("resolution", res)
        where = "" if list(at) == list(res) else f" (box-filtered to its {at[0]}×{at[1]})"
        return caption("fast path", row["fastpath_ms"]["model"], None, res, row["fastpath_ms"]["times_s"]["total"],
                       f"rel. MSE {m['rel_mse']:.3g} vs Mitsuba multiple{where}" if m else None)
    m = (refs.get("single") or {}).get("metrics")
    t = row[col]["times_s"]["total"]
    return caption("fast path", "single scattering", None, res, t,
                   f"rel. MSE {m['rel_mse']:.3g} vs Mitsuba single" if m and col == "fastpath" else None)


def _plot(path: Path, out: Path, rows: list[dict]) -> None:
    """``figure.pdf`` and a 2× ``figure.png``: a row per scene at the row's exposure (its reference's), and
    under it the panels that would clip there, auto-exposed (:mod:`experiments.figure_style`)."""
    from scene.exr import read_exr

    from . import figure_style as fs
    used = [c for c in COLUMNS if c.startswith("mitsuba_")
            or any((out / "images" / f"{r['scene']}.{c}.exr").exists() for r in rows)]
    images = [_panels(out, r, used) for r in rows]
    lines = []  # (row, images, exposure per panel or None for the row's, label)
    for row, imgs in zip(rows, images):
        exp = row["exposure"]
        lines.append((row, imgs, None, f"{row['scene']}: one exposure, {fs.exposure_label(exp)}"))
        clipped = {c for c, im in imgs.items() if fs.clips(im, exp)}
        if clipped:
            lines.append((row, {c: imgs[c] for c in clipped}, "auto", f"{row['scene']}: panels that clip above, "
                                                                      "each auto-exposed"))
    with fs.style() as plt:
        fig, ax = plt.subplots(len(lines), len(used), figsize=(2.9 * len(used), 2.6 * len(lines)), squeeze=False)
        for i, (row, imgs, mode, label) in enumerate(lines):
            for j, c in enumerate(used):
                a = ax[i, j]
                if c in imgs:
                    exp = fs.auto_exposure(imgs[c]) if mode == "auto" else row["exposure"]
                    cap = _panel_caption(row, c) if mode is None else fs.exposure_label(exp)
                    fs.show(a, imgs[c], exp, COLUMNS[c], "\n".join(_wrap(cap)))
                elif mode is None and c.startswith("mitsuba_"):
                    cmd = row["references"].get(c.removeprefix("mitsuba_"), {}).get("command", "")
                    a.text(0.5, 0.5, "missing; make it with:\n" + cmd.replace(" --", "\n--"), ha="center",
                           va="center", fontsize=fs.FONT_PT, wrap=True, transform=a.transAxes)
                    a.set_title(COLUMNS[c])
                    a.set_xticks([])
                    a.set_yticks([])
                else:
                    a.axis("off")
            first = next(j for j, c in enumerate(used) if c in imgs or mode is None)
            ax[i, first].set_ylabel("\n".join(_wrap(label, 34)), fontsize=fs.FONT_PT)
        fig.tight_layout()
        fs.save(fig, path.with_suffix(""))
        plt.close(fig)


def _panels(out: Path, row: dict, columns) -> dict[str, np.ndarray]:
    """The row's images that exist, each at the row's resolution: a multiple-scattering reference rendered
    smaller (``--ms-width``) is shown with each of its pixels repeated over the block it covers."""
    from scene.exr import read_exr
    w, _ = row["resolution"]
    imgs = {}
    for c in columns:
        if (p := out / "images" / f"{row['scene']}.{c}.exr").exists():
            im = read_exr(p)[0]
            f = w // im.shape[1]
            imgs[c] = np.repeat(np.repeat(im, f, axis=0), f, axis=1) if f > 1 else im
    return imgs


def _wrap(text: str, width: int = 44) -> list[str]:
    import textwrap
    return textwrap.wrap(text, width) or [""]


def _viewers(out: Path, rows: list[dict]) -> list[str]:
    """An HDR comparison page per row (:mod:`experiments.viewer`), ``viewer/SCENE.html``: its images at the
    row's exposure, flips, the error map against the single-scattering reference where there is one."""
    from scene.exr import read_exr

    from .viewer import write_row_viewer
    pages = []
    for row in rows:
        imgs = _panels(out, row, COLUMNS)
        ref = "mitsuba_single" if "mitsuba_single" in imgs else next(iter(imgs))
        captions = {c: f"{COLUMNS[c]}: {_panel_caption(row, c)}" for c in imgs}
        p = write_row_viewer(out / "viewer" / f"{row['scene']}.html", f"{row['scene']}: the renderers compared",
                             imgs, {c: COLUMNS[c] for c in imgs}, row["exposure"], ref, captions)
        pages.append(str(p.relative_to(out)))
    return pages
