"""``report``: one static HTML page over everything in ``results/`` (viewable offline).

Scans the result files the experiment verbs write — ``figures/*/figure.json``
(and the default job's ``default/figures/*/figure.json``),
``compare/*/compare.json``, ``impostors/*/impostors.json``,
``sweep/*/*/sweep.json``, ``cloud-study/*/cloud-study.json``,
``bench/*/bench.json``, ``bench/*/equal-error.json``, ``scene/*/summary.json`` and the EXRs of ``render/`` —
and writes ``results/index.html``: the images side by side, the tables, links
to the EXRs and JSONs, and under each section the command that regenerated
it (read from the result itself). Renders without a PNG of their own get a
tone-mapped preview (exposure 1 / the 99th-percentile luminance, the sRGB
transfer function of :func:`scene.colour_space.to_display`, built on
colour-science) under ``results/report/``. Nothing is rendered or recomputed:
the page shows what the results hold, and says which sections are absent.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np

from scene.atomic import write_text

from .provenance import provenance

CSS = """body{font-family:system-ui,sans-serif;max-width:1400px;margin:2em auto;padding:0 1em;color:#222}
h1{font-size:1.5em}h2{border-bottom:1px solid #ccc;margin-top:2em}h3{font-size:1.05em}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}td,th{border:1px solid #ccc;padding:.2em .5em;text-align:right}
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}img{max-width:100%;border:1px solid #ddd}
code{background:#f5f5f5;padding:0 .25em;font-size:.85em}.cmd{color:#555;font-size:.8em}.missing{color:#a00}
nav a{margin-right:1em}.caption{color:#333;max-width:60em}"""


def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return ", ".join(_fmt(x) for x in v)
    return html.escape(str(v))


def _table(header: list[str], rows: list[list]) -> str:
    h = "".join(f"<th>{html.escape(x)}</th>" for x in header)
    body = "".join("<tr>" + "".join(f"<td>{_fmt(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{h}</tr>{body}</table>"


def _cmd(data: dict) -> str:
    c = data.get("command") or (data.get("provenance") or {}).get("command")
    return f'<p class="cmd">regenerate: <code>{html.escape(str(c))}</code></p>' if c else ""


def _img(results: Path, p: Path) -> str:
    return f'<p><a href="{p.relative_to(results)}"><img src="{p.relative_to(results)}" loading="lazy"></a></p>'


def _link(results: Path, p: Path) -> str:
    return f'<a href="{p.relative_to(results)}">{html.escape(p.name)}</a>'


def _load(p: Path) -> dict | None:
    try:
        return json.loads(p.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def _preview(results: Path, exr: Path) -> Path:
    """A tone-mapped PNG of an EXR under results/report/ (kept while it is newer than the EXR)."""
    from scene.colour_space import to_display
    from scene.exr import read_exr

    from .animate import _write_png
    out = results / "report" / exr.relative_to(results).with_suffix(".png")
    if out.exists() and out.stat().st_mtime >= exr.stat().st_mtime:
        return out
    img = read_exr(exr)[0]
    p = float(np.percentile(img.mean(axis=-1), 99))
    out.parent.mkdir(parents=True, exist_ok=True)
    _write_png(out, to_display(img, 1.0 / p if p > 0 else 1.0))
    return out


def _figures(results: Path) -> str:
    parts = []
    for f in sorted(results.glob("**/figures*/*/figure.json")):
        d = _load(f)
        if not d:
            continue
        parts.append(f"<h3>{html.escape(d['figure'])}: {html.escape(d['paper'].get('what', ''))} "
                     f"({html.escape(str(f.parent.relative_to(results)))})</h3>")
        png = f.parent / "figure.png"
        if png.exists():
            parts.append(_img(results, png))
        if (f.parent / "figure.pdf").exists():
            parts.append(f"<p>vector: {_link(results, f.parent / 'figure.pdf')}</p>")
        for movie in (f.parent / "flight" / "animation.mp4", f.parent / "flight" / "animation.gif"):
            if movie.exists():
                parts.append(f"<p>flight: {_link(results, movie)}</p>")
        viewers = sorted((f.parent / "viewer").glob("*.html"))
        if viewers:
            parts.append("<p>HDR comparison (flip, exposure, error map, zoom): "
                         + " · ".join(_link(results, v) for v in viewers) + "</p>")
        parts.append(_table(["quantity", "paper", "ours"], [[r["quantity"], r["paper"], r["ours"]] for r in d["table"]]))
        rows = []
        header = ["scene", "vs", "integrator", "spp", "measured at", "rel MSE", "noise-free", "mean rel err",
                  "HDR-FLIP", "Σt/Σr (RGB)", "with the MS approx.: rel MSE", "mean rel err", "fast frame s"]
        for row in d["rows"]:
            for mode, r in row["references"].items():
                if "metrics" in r:
                    m, ms = r["metrics"], r.get("metrics_ms_approximation") or {}
                    size = "×".join(str(v) for v in r.get("resolution", row["resolution"]))
                    rows.append([row["scene"], mode, r["reference"]["integrator"], r["reference"]["spp"], size,
                                 m["rel_mse"], m.get("rel_mse_debiased"), m["mean_rel_error"], m["flip_hdr"],
                                 m["mean_ratio"], ms.get("rel_mse"), ms.get("mean_rel_error"),
                                 row["fastpath"]["times_s"]["total"]])
                else:
                    rows.append([row["scene"], mode, "missing", r.get("command")] + [None] * (len(header) - 4))
        if rows:
            parts.append(_table(header, rows))
        exrs = sorted((f.parent / "images").glob("*.exr"))
        if exrs:
            parts.append("<p>EXRs: " + " · ".join(_link(results, e) for e in exrs) + "</p>")
        parts.append(_cmd(d))
    return "".join(parts)


def _compare(results: Path) -> str:
    parts = []
    for f in sorted(results.glob("compare/*/compare.json")):
        d = _load(f)
        if not d:
            continue
        parts.append(f"<h3>{html.escape(d['scene'])} at {_fmt(d['resolution'])}</h3>")
        if (f.parent / "compare.png").exists():
            parts.append(_img(results, f.parent / "compare.png"))
        rows = []
        for mode, r in d["modes"].items():
            m = r["metrics"]
            rows.append([mode, r["reference"]["integrator"], r["reference"]["spp"], m["rel_mse"], m.get("rel_mse_debiased"),
                         m["rmse"], m["mean_rel_error"], m["flip_hdr"], r["ssim_tonemapped"], m["mean_ratio"],
                         r["reference_noise_dominates"], d["fastpath"]["times_s"]["total"], r["reference"].get("wall_time_s")])
        parts.append(_table(["vs", "integrator", "spp", "rel MSE", "noise-free", "RMSE", "mean rel err", "HDR-FLIP",
                             "SSIM", "Σt/Σr", "ref noise dominates", "fast s", "reference s"], rows))
        parts.append(_cmd(d))
    return "".join(parts)


def _impostors(results: Path) -> str:
    parts = []
    for f in sorted(results.glob("impostors/*/impostors.json")):
        d = _load(f)
        if not d:
            continue
        parts.append(f"<h3>{html.escape(d['scene'])}, {d['frames']} frames at {_fmt(d['resolution'])} "
                     f"({html.escape(f.parent.name)})</h3>")
        if (f.parent / "impostors.png").exists():
            parts.append(_img(results, f.parent / "impostors.png"))
        rows = [[p["c_dist"], p["c_ang"], p["crossfade_frames"], p["time_without_s"], p["time_with_s"], p["speedup"],
                 p["rel_mse_mean"], p.get("cloud_rel_mse_mean"), p["flip_mean"], p["popping_mean"],
                 p.get("cloud_popping_mean"), p.get("cloud_popping_max")] for p in d["points"]]
        parts.append(_table(["C_dist", "C_ang °", "crossfade", "without s", "with s", "speed-up", "rel MSE",
                             "rel MSE cloud alone", "FLIP", "popping", "popping cloud", "popping cloud max"], rows))
        parts.append(f"<p>paper: {d['paper']['time_without_s']} s → {d['paper']['time_with_s']} s "
                     f"(C_dist {d['paper']['c_dist']}, C_ang {d['paper']['c_ang']})</p>")
        parts.append(_cmd(d))
    return "".join(parts)


def _sweeps(results: Path) -> str:
    parts = []
    for f in sorted(results.glob("sweep/*/*/sweep.json")):
        d = _load(f)
        if not d:
            continue
        parts.append(f"<h3>{html.escape(d['scene'])}: {html.escape(d['param'])} (paper {d['paper_value']})</h3>")
        if (f.parent / "sweep.png").exists():
            parts.append(_img(results, f.parent / "sweep.png"))
        parts.append(_table([d["param"], "rel MSE", "rel MSE away", "FLIP", "frame s"],
                            [[p["value"], p["metrics"]["rel_mse"], p["rel_mse_away"], p["metrics"]["flip_hdr"],
                              p["times_s"]["total"]] for p in d["points"]]))
        parts.append(_cmd(d))
    return "".join(parts)


def _cloud_study(results: Path) -> str:
    parts = []
    for f in sorted(results.glob("cloud-study/*/cloud-study.json")):
        d = _load(f) or {}
        parts.append(f"<h3>{html.escape(f.parent.name)}</h3>")
        if (f.parent / "cloud-study.png").exists():
            parts.append(_img(results, f.parent / "cloud-study.png"))
        parts.append(f"<p>{_link(results, f)}</p>" + _cmd(d))
    return "".join(parts)


def _bench(results: Path) -> str:
    parts = []
    for f in sorted(results.glob("bench/*/bench.json")):
        d = _load(f)
        if not d:
            continue
        prov = d.get("provenance", {})
        mach = prov.get("machine", {})
        parts.append(f"<h3>{html.escape(f.parent.name)}</h3><p>machine: {_fmt(mach.get('cpu'))}, "
                     f"{_fmt(mach.get('cores'))} cores; GL: {_fmt((d.get('gl') or {}).get('GL_RENDERER'))}; "
                     f"versions: {_fmt(', '.join(f'{k} {v}' for k, v in (prov.get('versions') or {}).items()))}</p>")
        kernels = ((d.get("stages") or {}).get("frame") or {}).get("kernels") or {}
        rows = []
        for kname, k in kernels.items():
            for mode in ("lod", "no_lod"):
                if mode in k:
                    m = k[mode]["median_s"]
                    rows.append([kname, mode, k[mode].get("epsilon"), k[mode].get("cut_total"), m.get("cloud_lod"),
                                 m.get("cloud_transmittance"), m.get("cloud_gather"), m.get("view"), m.get("strokes"),
                                 m.get("total")])
        if rows:
            parts.append(f"<p>frame at {_fmt(d.get('resolution'))}, stage medians (s):</p>")
            parts.append(_table(["kernel", "LOD", "ε", "cut total", "cuts", "transmittance", "gather", "view",
                                 "strokes", "total"], rows))
        parts.append(f"<p>{_link(results, f)}</p>" + _cmd(d))
    return "".join(parts)


def _scenes_and_renders(results: Path) -> str:
    parts = []
    for png in sorted(results.glob("scene/*/preview.png")):
        parts.append(f"<h3>scene {html.escape(png.parent.name)}</h3>" + _img(results, png))
    for exr in sorted(results.glob("render/*/*.exr")):
        parts.append(f"<h3>{html.escape(str(exr.relative_to(results)))}</h3>" + _img(results, _preview(results, exr))
                     + f"<p>{_link(results, exr)}</p>")
    for j in sorted(results.glob("render/*/*.json")):
        d = _load(j)
        if d:
            parts.append(_cmd(d))
    return "".join(parts)


def _stale(results: Path) -> str:
    """The results whose scene changed since they were made (:mod:`experiments.staleness`), each with the
    command that regenerates it."""
    from .staleness import stale_results
    rows = [[r["path"], r["recorded"], r["current"], r["command"]] for r in stale_results(results)]  # _fmt escapes
    if not rows:
        return "<p>none: every result's scene hash is that of the scene its command makes today</p>"
    return ("<p class='missing'>these results were made from a scene that has changed since; their numbers "
            "describe the old scene until their command is run again</p>"
            + _table(["result", "scene hash recorded", "scene hash today", "command"], rows))


def _equal_error(results: Path) -> str:
    parts = []
    for f in sorted(results.glob("bench/*/equal-error.json")):
        d = _load(f)
        if not d:
            continue
        fp = d["fastpath"]
        parts.append(f"<h3>{html.escape(d['scene'])} at {_fmt(d['resolution'])}: Mitsuba's time to the fast path's "
                     f"error</h3><p>fast path: {_fmt(fp['frame_s'])} s a frame, rel MSE {_fmt(fp['rel_mse_vs_single'])} "
                     f"against single scattering. {html.escape(d['caveat'])}.</p>")
        rows = []
        for mode, r in d["modes"].items():
            for integ in ("equiangular", "equiangular-kulla", "volpath"):
                x = r.get(integ)
                if x is None:  # results from before the product sampler had no first-estimator probe
                    continue
                rows.append([mode, integ, x["probe_spp"], x["c"], x["s_per_spp"], x.get("time_to_fastpath_error_s"),
                             x["time_to_1pct_rmse_s"], x["rel_rmse_in_fastpath_time"], x.get("firefly_dominated")])
        parts.append(_table(["scattering", "integrator", "probe spp", "c", "s / spp", "to fast-path error, s",
                             "to 1 % RMSE, s", "RMSE in fast-path time", "firefly-dominated (c ≈ n)"], rows))
        parts.append(_cmd(d))
    return "".join(parts)


def _ms_study(results: Path) -> str:
    """Per study: the reference's floor, and the mean relative error and brightness of the paper's single
    scattering and of the multiple-scattering models (the rows ``ms-study`` writes for every study)."""
    parts = []
    studies = sorted(results.glob("ms-study/*/study.json"))
    rows = []
    for f in studies:
        d = _load(f)
        if not d:
            continue
        found = {}
        for r in d["rows"]:
            glow = (r.get("glow_ms") or {}).get("model")
            if r.get("model"):
                found[r["model"]] = r  # a named model (the cloud's diffusion)
            elif r["octaves"] is None and glow is None:
                found.setdefault("single (paper)", r)
            elif glow == "transport" and r["octaves"] is not None:
                found["transport"] = r  # the last such row is the full model (CLOUD_OCTAVES, and the sky's)
        n = d.get("reference_noise", {})
        ref = d["references"]["multiple"]
        for name in ("single (paper)", "transport", "diffusion", "diffusion-cloud", "diffusion-unshadowed"):
            if name in found:
                v = found[name]["vs_multiple"]
                est = ref.get("sampling") or ref.get("integrator") or ""
                rows.append([f.parent.name, f"{ref['spp']} spp {_fmt(d['resolution'])} {est}", name, v["mean_rel_error"],
                             v["mean_rel_error_pooled4"], n.get("multiple_mean_rel_error_floor"), v["rel_mse_debiased"],
                             v["mean_ratio"]])
    if rows:
        parts.append(_table(["study", "reference", "fast path", "mean rel err", "4×4-pooled", "floor (ref noise)",
                             "rel MSE less noise", "Σt/Σr"], rows))
        parts.append("<p>Each row's command is in its <code>study.json</code> (<code>command</code>); docs/results.md "
                     "lists them.</p>")
    parts.append(_time_to_error(studies))
    summary = _load(results / "ms-study" / "summary.json")
    if summary:
        c = summary["chosen"]
        parts.append(f"<p>The cloud's octaves chosen across {', '.join(map(html.escape, summary['studies']))}: "
                     f"{_fmt(c['octaves'])}, mean relative error {_fmt(c['mean_over_scenes'])}.</p>" + _cmd(summary))
    return "".join(parts)


def _time_to_error(studies: list[Path]) -> str:
    """Per study with a ``time_to_error``: the default model's first frame at its error against the time the
    multiple-scattering reference needs for its own noise to give that error."""
    rows = []
    for f in studies:
        d = _load(f)
        t = (d or {}).get("time_to_error")
        if t:
            rows.append([f.parent.name, t["model"], t["mean_rel_error"], f"{_fmt(d['timing']['width'])} px",
                         t["fast_path_first_frame_s"], t["reference_seconds_to_error"],
                         t["reference_over_fast_path_first_frame"]])
    if not rows:
        return ""
    return ("<p>Time to the fast path's error: its first frame (the diffusion's solve included) at the study's "
            "timing width, against the seconds the reference needs for its noise alone to give the same mean "
            "relative error (1/√t from its floor). Compare like sizes: a study timed at its own width.</p>"
            + _table(["study", "model", "mean rel err", "timed at", "fast path first frame, s",
                      "reference to that error, s", "ratio"], rows))


def _calibration(c: dict | None) -> str:
    """A kernel row's calibration: median |z| per pixel / on blocks."""
    return "" if not c else f"{c['median_abs_z']:.2f} / {c['blocks']['median_abs_z']:.2f}"


def _parts(parts: dict | None) -> str:
    """A row's parts: each one's seconds per pass and the share of lit pixels where its error is the largest."""
    return "; ".join(f"{k} {v['seconds_per_pass_median']:.3g} s, {100 * v['largest_error_in']:.0f} %"
                     for k, v in (parts or {}).items())


def _held_out(r: dict) -> str:
    """A row's held-out check: the error a short run reports against its actual error, and its agreement
    with the rows before it."""
    ho = r.get("held_out")
    if not ho:
        return ""
    agree = "; ".join(f"vs {k}: |z| {a['median_abs_z']:.2f}, sum ×{a['image_sum_ratio']:.3f} (z {a['image_sum_z']:.1f})"
                      for k, a in r.get("agreement", {}).items())
    return (f"{ho['group_passes']} passes report {ho['reported_rel_std_error_median']:.3f}, are off by "
            f"{ho['actual_rel_std_error_median']:.3f} (×{ho['understatement']:.2f})" + (f"; {agree}" if agree else ""))


def _reference_checks(results: Path) -> str:
    """The multiple-scattering reference against exact answers (docs/multiple-scattering.md): the fluence
    around a point source in grey air, the white furnace, and the estimators' convergence."""
    parts = []
    for f in sorted(results.glob("infinite-medium/**/infinite-medium.json")):
        d = _load(f)
        if not d:
            continue
        rows = [[r["name"], r["albedo"], r["distance_mfp"], r["ratio"], r["ratio_se"], r["z"], r["median_ratio"],
                 r["max_over_median"], r["seconds"]] for r in d["rows"]]
        parts.append("<h3>Point source in grey air: collided fluence against Case &amp; Zweifel's exact value, "
                     "one run</h3><p>1 is exact; the error is the spread of the passes.</p>"
                     + _table(["estimator", "albedo", "distance (mfp)", "mean / exact", "± (1σ)", "z",
                               "median pass / exact", "largest / median pass", "s"], rows) + _cmd(d))
    for f in sorted((results / "furnace").glob("*/furnace.json")):
        d = _load(f)
        if d:
            rows = [[r["estimator"], r["ratio"], r["ratio_se"], r["z"], r["seconds"]] for r in d["rows"]]
            parts.append(f"<h3>White furnace ({html.escape(d['scene'])}): image mean over L_sky per channel</h3>"
                         + _table(["estimator", "mean / L_sky (R, G, B)", "± (1σ)", "z", "s"], rows) + _cmd(d))
    for f in sorted((results / "convergence").glob("*/convergence.json")):
        d = _load(f)
        if d:
            rows = [[r["name"], f"{r['width']}×{r['height']}", r["passes"] * r["spp_per_pass"], r["seconds"],
                     r["rel_std_error_median"], r["rel_std_error_p95"],
                     None if r["seconds_to_median_target"] is None else r["seconds_to_median_target"] / 3600,
                     r["largest_pass_over_median"], _calibration(r.get("calibration")), _parts(r.get("parts")),
                     _held_out(r)]
                    for r in d["rows"]]
            parts.append(f"<h3>Convergence of all orders ({html.escape(d['scene'])}), one run</h3>"
                         "<p>A <code>-kernel</code> row is the image-space kernel estimate made from the row above "
                         "its name's estimator (consistent: its error is its noise and its estimated bias). Its "
                         "calibration is the median |z| of its own error against held-out passes, per pixel and "
                         "on 3×3 blocks (0.67 for an honest Gaussian error). The parts are the estimator's "
                         "(the path tracer, the light tracer, the virtual lights' gather): each one's seconds per "
                         "pass, and the share of lit pixels where its error is the largest. The held-out check "
                         "splits the passes into groups: the median per-pixel error one group reports from its own "
                         "spread, against the spread of the groups' means (its actual error), and the row's "
                         "agreement with the rows above it.</p>"
                         + _table(["estimator", "size", "spp", "s", "per-pixel rel. error median", "p95",
                                   "h to 3 % median", "largest / median pass", "kernel calibration |z|",
                                   "parts: s per pass, largest error in", "held out"], rows)
                         + _cmd(d))
    return "".join(parts)


SECTIONS = [("figures", "The paper's figures", _figures), ("compare", "Fast path against Mitsuba", _compare),
            ("impostors", "Hierarchical impostors (§4.3)", _impostors), ("sweep", "Parameter sweeps", _sweeps),
            ("cloud-study", "Cloud studies", _cloud_study),
            ("ms-study", "Multiple scattering in the fast path (beyond the paper)", _ms_study),
            ("reference-checks", "The multiple-scattering reference against exact answers", _reference_checks),
            ("bench", "Benchmarks", _bench),
            ("equal-error", "Equal-error time against Mitsuba", _equal_error),
            ("renders", "Scenes and renders", _scenes_and_renders),
            ("stale", "Stale results", _stale)]


CAPTIONS = {
    "figures": "The paper's Fig. 5, 6 and 7 and the §4.3 fly-through, rendered by the fast path (the paper's "
               "method) beside the Mitsuba references of the same scene. Each row has one exposure, taken from "
               "its reference; panels that would clip there are shown again, auto-exposed. The tables put the "
               "paper's numbers (its 2002 timings) beside ours.",
    "compare": "The fast path's image against the single- and multiple-scattering references: relative MSE, "
               "HDR-FLIP, SSIM and brightness, with the reference's own noise floor. The paper reports no error "
               "numbers; its comparison is visual.",
    "impostors": "§4.3's hierarchical impostors on a camera path: time with and without them, error and popping, "
                 "over the tolerances C_dist and C_ang (paper: 130 s → 30 s for 30 frames).",
    "sweep": "The fast path's error and time as one parameter varies (ε of Eq. 12, the table size, the truncation "
             "T), against one reference.",
    "cloud-study": "The cloud's kernels (splat, ray march), the octree LOD and their error against the reference.",
    "ms-study": "Beyond the paper: the fast path's approximations of multiple scattering against the "
                "multiple-scattering reference.",
    "reference-checks": "The multiple-scattering reference against exact answers: Case & Zweifel's fluence around "
                        "a point source in grey air, the white furnace, and each estimator's time to a per-pixel "
                        "error (docs/multiple-scattering.md).",
    "bench": "Stage timings of the fast path (medians of warm frames) on the machine named in each JSON.",
    "equal-error": "The time each reference integrator needs to reach the fast path's error.",
    "renders": "Single renders and scene previews.",
    "stale": "Results whose scene changed after they were made, with the command that makes them again.",
}
"""What each section shows, under its heading."""


def run(results: Path) -> Path:
    """Write ``results/index.html``; returns its path."""
    body, nav = [], []
    for key, title, fn in SECTIONS:
        content = fn(results)
        nav.append(f'<a href="#{key}">{html.escape(title)}</a>')
        body.append(f'<h2 id="{key}">{html.escape(title)}</h2>'
                    + (f'<p class="caption">{html.escape(CAPTIONS[key])}</p>' if key in CAPTIONS else "")
                    + (content or '<p class="missing">nothing here yet: run the verb that makes it</p>'))
    prov = provenance()
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>Lightning testbed results</title>"
            f"<style>{CSS}</style></head><body><h1>Lightning testbed: results</h1>"
            f"<p>Dobashi, Yamamoto &amp; Nishita's fast path against Mitsuba 3 on one scene description. "
            f"Page written by <code>python -m experiments report</code> at commit {_fmt(prov.get('git_commit'))}; "
            f"every section names the command that regenerated it.</p><nav>{''.join(nav)}</nav>"
            + "".join(body) + "</body></html>")
    out = results / "index.html"
    write_text(out, page)
    return out
