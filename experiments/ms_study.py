"""``ms-study``: the fast path's multiple-scattering approximation against the multiple-scattering reference.

For one scene: the Mitsuba multiple-scattering reference (``--ms-estimator``,
``reference.ms_estimator``: stock ``volpath`` or an equiangular estimator at all
orders; ``hybrid`` light-traces the paths through the cloud) and the
single-scattering one, at a reduced resolution; the fast path without the
approximation (the paper's single scattering); with the cloud's octave sum
(:mod:`fastpath.beyond.multiple_scattering`) at the default parameters; with the
glow's radiative-transfer table (:mod:`fastpath.beyond.glow_transport`), alone and
with the cloud's octaves (the ``transport`` model); with ``--grid`` the
cloud's octaves over a grid of (N, a, b, c), each with the transport glow;
with ``--glow-grid`` the octave sum applied to the air's glow instead
(:func:`fastpath.paper.glow_table.build_octave_table`); and the named models with
the cloud's diffusion (``diffusion``, ``diffusion-cloud``; rows with ``model``
and the solve's record, :mod:`fastpath.beyond.cloud_diffusion`) and their ablations
(:data:`scene.settings.ABLATIONS`: rows with ``ablation``). Both glow models are one
table, no per-frame cost; give the table a truncation T that covers the
scene, e.g. ``--set fastpath.truncation=15``. Per row (metrics of
:mod:`experiments.metrics`, ``(reference, test)``, radiance at the three
wavelength samples): relative MSE (raw and less the reference's noise),
mean relative error, the same on 4×4-pooled images (which divides the
reference's per-pixel noise by 4), the brightness ratio, the mean relative
error over the cloud's pixels and over the clear air apart (with the
reference's noise floor of each), and against the single-scattering
reference as well. The frame time with and without the
approximation is the median of ``--repeats`` warm frames at ``--timing-width``
(the paper's 720), measured in one run with the models in turn (round robin): the issue's budget is 1.5×; the
diffusion's solve, once per lighting, is timed apart.

Writes ``results/ms-study/SCENE/study.json`` (the resolved scene beside it);
``--grid`` rows are kept in the same file; a finished run is redone only
with ``--force``.
"""

from __future__ import annotations

import itertools
from dataclasses import replace
import sys
import time
from pathlib import Path

import numpy as np

import scene
from scene.integrity import read_json
from scene.atomic import write_json

from .metrics import (away_from_channel, mean_ratio, mean_rel_error, mean_rel_error_noise_floor, pool, region,
                      rel_mse, rel_mse_debiased)
from .provenance import provenance

GRID = {"n": (4, 8), "a": (0.05, 0.1, 0.2, 0.35, 0.5), "b": (0.5, 0.7, 0.85, 0.95), "c": (0.5,)}
GLOW_GRID = {"n": (2, 3, 4), "a": (0.15, 0.25, 0.35, 0.5), "b": (0.4, 0.5, 0.7), "c": (0.0, 0.5)}
"""The octave settings of ``--grid`` (the cloud's) and ``--glow-grid`` (the air's glow)."""


def _metrics(ref, var, test) -> dict:
    return {"rel_mse": rel_mse(ref, test), "rel_mse_debiased": rel_mse_debiased(ref, var, test),
            "mean_rel_error": mean_rel_error(ref, test), "mean_rel_error_pooled4": mean_rel_error(pool(ref), pool(test)),
            "mean_ratio": mean_ratio(ref, test)}


CLOUD_PIXEL_T = 0.5
"""A pixel is a cloud pixel where the fast path's cloud transmittance along its ray is below this (the same
mask for every row: the cloud's geometry does not depend on the scattering model)."""


def _by_region(ref, test, cloud) -> dict:
    """The mean relative error over the cloud's pixels and over the clear air (their pixel-weighted mean is the
    whole image's, :func:`experiments.metrics.mean_rel_error`)."""
    return {"cloud": mean_rel_error(ref, test, mask=cloud) if cloud.any() else None,
            "clear_air": mean_rel_error(ref, test, mask=~cloud) if (~cloud).any() else None,
            "cloud_pixels": int(cloud.sum()), "clear_air_pixels": int((~cloud).sum())}


def _floor(ref, halves, cloud=None) -> dict:
    """The mean relative error that the multiple-scattering reference's noise alone gives (split halves), whole
    and, with the (H, W) ``cloud`` mask, over the cloud's pixels and the clear air (None where a region has no
    pixels)."""
    if halves is None:
        return {}
    a, b = halves
    out = {"multiple_mean_rel_error_floor": mean_rel_error_noise_floor(ref, a, b),
           "multiple_mean_rel_error_floor_pooled4": mean_rel_error_noise_floor(pool(ref), pool(a), pool(b))}
    if cloud is not None:
        out["multiple_mean_rel_error_floor_by_region"] = {
            "cloud": mean_rel_error_noise_floor(ref, a, b, mask=cloud) if cloud.any() else None,
            "clear_air": mean_rel_error_noise_floor(ref, a, b, mask=~cloud) if (~cloud).any() else None}
    return out


def octave_row(octaves, glow, sky: bool):
    """The settings of a row of the grid: the cloud's ``octaves`` (None: none), the glow's ``glow``
    (:class:`scene.settings.OctaveSettings`, :class:`scene.settings.TransportSettings` or None) and the sky's
    higher orders, at the scene's T."""
    from scene.settings import MultipleScatteringSettings, OctaveSettings
    kw = {"cloud": "octaves" if octaves else "none", "sky": sky,
          "glow": "none" if glow is None else "octaves" if isinstance(glow, OctaveSettings) else "transport"}
    if octaves:
        kw["octaves"] = octaves
    if isinstance(glow, OctaveSettings):
        kw["glow_octaves"] = glow
    elif glow is not None:
        kw["transport"] = glow
    return MultipleScatteringSettings(**kw)


def study_model(name: str, sky: bool):
    """A named model (or ablation) as the study renders it: at the scene's T, the sky's higher orders only
    under a sun (``sky``)."""
    ms = scene.multiple_scattering_model(name)
    return replace(ms, min_truncation_km=0.0, sky=ms.sky and sky)


def describe(ms) -> dict:
    """A row's record of its settings (the keys ``ms-summary`` and the report read)."""
    from fastpath.beyond.multiple_scattering import describe_one
    glow = {"octaves": ms.glow_octaves, "transport": ms.transport}.get(ms.glow)
    out = {"octaves": vars(ms.octaves).copy() if ms.cloud == "octaves" else None, "glow_ms": describe_one(glow),
           "sky_ms": ms.sky}
    if ms.solves_diffusion:
        out["diffusion"] = describe_one(ms.diffusion, ms.cloud == "diffusion",
                                        ms.diffusion.air_sources if ms.cloud_lights_air else 0)
    return out


def _references(s: scene.Scene, storm, width: int, height: int, spp_multiple: int, spp_single: int,
                render_reference: bool, scene_ref: str) -> dict:
    """The multiple-scattering reference (``reference.ms_estimator``) and the equiangular single-scattering
    one, at this size (:func:`.references.settings_for`)."""
    from .references import reference, settings_for
    return {mode: reference(storm, settings_for(mode, s.reference, spp=spp, passes=min(16, spp), width=width,
                                                height=height), scene_ref=scene_ref, allow_render=render_reference)
            for mode, spp in (("multiple", spp_multiple), ("single", spp_single))}


def _grid_rows(s: scene.Scene, grid: bool, glow_grid: bool) -> tuple[list, list]:
    """(settings, name) of every row: no octaves and the default ones, the glow's grid, the cloud's grid with
    the transport glow, the transport glow alone and with the chosen octaves, then the named diffusion models
    and their ablations; and the glow's grid alone."""
    from scene.settings import ABLATIONS, CLOUD_OCTAVES, OctaveSettings, TransportSettings
    octaves = lambda table: [OctaveSettings(n=n, a=a, b=b, c=c)
                             for n, a, b, c in itertools.product(table["n"], table["a"], table["b"], table["c"])]
    cloud_grid = octaves(GRID) if grid else []  # the cloud's octaves, each with the transport glow
    glow = octaves(GLOW_GRID) if glow_grid else []
    transport = TransportSettings()
    sky = bool(s.sun.enabled and s.atmosphere.bounded)  # the sunlight's higher orders: only under a sun
    pairs = ([(o, None, False) for o in (None, OctaveSettings())] + [(None, g, False) for g in glow]
             + [(o, transport, sky) for o in cloud_grid if o.key() != CLOUD_OCTAVES.key()]
             + [(None, transport, False), (CLOUD_OCTAVES, transport, False)]
             + ([(CLOUD_OCTAVES, transport, True)] if sky else []))
    settings = [(octave_row(o, go, sk), None) for o, go, sk in pairs]
    # the models with the cloud's diffusion (fastpath.beyond.cloud_diffusion), by name
    settings += [(study_model(name, sky), name) for name in ("diffusion", "diffusion-cloud") + ABLATIONS]
    return settings, glow


def _measure(r, storm, settings: list, refs: dict, away: np.ndarray, cloud: np.ndarray, width: int,
             height: int) -> list[dict]:
    """One row per setting: its frame against both references, whole and by region."""
    from scene.settings import ABLATIONS
    m_ref, m_var = refs["multiple"].mean.astype(np.float64), refs["multiple"].variance.astype(np.float64)
    s_ref, s_var = refs["single"].mean.astype(np.float64), refs["single"].variance.astype(np.float64)
    rows = []
    for ms, name in settings:
        frame = r.render(scene.with_fastpath(storm, multiple_scattering=ms), width, height)
        img = frame.layers["view"].astype(np.float64)
        row = {**describe(ms),
               "vs_multiple": _metrics(m_ref, m_var, img), "vs_single": _metrics(s_ref, s_var, img),
               "vs_multiple_away_from_channel": region(m_ref, m_var, img, away),
               "vs_multiple_mean_rel_error_by_region": _by_region(m_ref, img, cloud)}
        if name:
            row.update(model=name, diffusion_solve=frame.info.get("cloud_diffusion_solve"))
            if name in ABLATIONS:
                row["ablation"] = True
        rows.append(row)
    return rows


def _timing(r, s: scene.Scene, storm, timing_width: int, repeats: int) -> dict:
    """Median frame times of the paper's single scattering and of each model at ``timing_width`` (warm, round
    robin), the transport table's one-off precompute and the diffusion's solve."""
    from fastpath.beyond.glow_transport import build_transport_table, source_slab
    from fastpath.renderer import FastRenderer
    from scene.settings import OctaveSettings, TransportSettings
    th = max(1, round(timing_width * s.camera.height / s.camera.width))
    models = [(name, scene.with_fastpath(storm, multiple_scattering=ms)) for name, ms in
              (("single", octave_row(None, None, False)), ("octaves", octave_row(OctaveSettings(), None, False)),
               ("transport", study_model("transport", True)), ("diffusion", study_model("diffusion", True)))]
    for _, st in models:
        r.render(st, timing_width, th)  # warm (the tables and the diffusion's solve are cached per storm)
    # round robin: each repeat renders every model once, so a drift of the machine's speed falls on all of
    # them alike and not on the one timed last
    ts = {name: [] for name, _ in models}
    for _ in range(repeats):
        for name, st in models:
            t0 = time.perf_counter()
            r.render(st, timing_width, th)
            ts[name].append(time.perf_counter() - t0)
    timing = {name: float(np.median(v)) for name, v in ts.items()}
    # the transport table's one-off precompute (the photon Monte Carlo and the θ quadrature; cached per storm)
    t0 = time.perf_counter()
    f = s.fastpath
    build_transport_table(storm.air, f.truncation, f.table_size, f.table_size, "uniform", TransportSettings(),
                          slab=source_slab(storm))
    timing["transport_table_precompute_s"] = time.perf_counter() - t0
    for name in ("transport", "octaves", "diffusion"):
        timing[f"ratio_{name}_over_single"] = timing[name] / timing["single"]
    # the diffusion's solve (once per lighting: the cuts' reduced light, the captured power, the solve)
    r2 = FastRenderer(r.ctx)
    r2.render(models[2][1], timing_width, th)  # the tables and the cuts, not timed here
    t0 = time.perf_counter()
    frame = r2.render(models[3][1], timing_width, th)
    timing["diffusion_first_frame_s"] = time.perf_counter() - t0
    # (a scene without a cloud has no solve)
    timing["diffusion_solve_s"] = (frame.info.get("cloud_diffusion_solve") or {}).get("solve_s", 0.0)
    return timing


def reference_machine_seconds(ref) -> float | None:
    """The reference's render time with its executor fully occupied: the sum of its pass clocks over the
    executor's workers, which run their passes side by side on cores of their own (s; None where the sidecar
    lacks it)."""
    wall = ref.sidecar.get("wall_time_s")
    workers = int((ref.sidecar.get("executor") or {}).get("workers", 1))
    return None if wall is None else float(wall) / max(1, workers)


def time_to_error(rows: list[dict], noise: dict, ref_seconds: float | None, timing: dict) -> dict | None:
    """What a user of the fast path asks: its frame time at its error against the multiple-scattering
    reference, beside the time the reference itself needs for its noise alone to give that mean relative
    error, T_ref · (floor / e)² by the 1/√t law (floor: the reference's own noise-only mean relative error,
    split halves). The model is :data:`scene.settings.DEFAULT_MS_MODEL`; e is measured against the noisy
    reference, so it is high by up to the floor, which shortens the reference's time (in its favour).
    Times in s; the fast path's at the study's ``--timing-width``, cold (its solve included) and warm."""
    from scene.settings import DEFAULT_MS_MODEL
    row = next((r for r in rows if r.get("model") == DEFAULT_MS_MODEL), None)
    floor = noise.get("multiple_mean_rel_error_floor")
    if row is None or floor is None or ref_seconds is None:
        return None
    e = row["vs_multiple"]["mean_rel_error"]
    t_ref = ref_seconds * (floor / e) ** 2
    return {"model": DEFAULT_MS_MODEL, "mean_rel_error": e, "reference_floor": floor,
            "reference_seconds": ref_seconds, "reference_seconds_to_error": t_ref,
            "fast_path_first_frame_s": timing["diffusion_first_frame_s"], "fast_path_frame_s": timing["diffusion"],
            "reference_over_fast_path_first_frame": t_ref / timing["diffusion_first_frame_s"]}


def run(s: scene.Scene, out: Path, width: int, height: int, spp_multiple: int, spp_single: int,
        render_reference: bool, scene_ref: str, grid: bool, timing_width: int, repeats: int, force: bool,
        device: str = "auto", glow_grid: bool = False) -> dict:
    """The study (``study.json`` in ``out``; a finished one is returned unless ``force``)."""
    from fastpath.renderer import FastRenderer
    from groundtruth.reference import split_halves
    from scene.settings import OctaveSettings

    path = out / "study.json"
    done = read_json(path) if not force else None
    if done is not None:
        print(f"{path} exists (--force redoes it)", file=sys.stderr)
        return done
    storm = scene.build_storm(s)
    refs = _references(s, storm, width, height, spp_multiple, spp_single, render_reference,
                       scene_ref)
    m_ref, m_var = refs["multiple"].mean.astype(np.float64), refs["multiple"].variance.astype(np.float64)
    s_ref, s_var = refs["single"].mean.astype(np.float64), refs["single"].variance.astype(np.float64)
    r = FastRenderer(device=device)
    cloud = r.render(storm, width, height).layers["transmittance"][..., 0] < CLOUD_PIXEL_T  # (and warm)
    settings, glow = _grid_rows(s, grid, glow_grid)
    rows = _measure(r, storm, settings, refs, away_from_channel(s, storm, width, height), cloud, width, height)
    timing = _timing(r, s, storm, timing_width, repeats)
    best = min(rows[1:], key=lambda row: row["vs_multiple"]["rel_mse_debiased"]) if len(rows) > 1 else None
    best_glow = (min((row for row in rows if row["glow_ms"] and row["glow_ms"]["model"] == "octaves"),
                     key=lambda row: row["vs_multiple"]["mean_rel_error"]) if glow else None)
    noise = {**_floor(m_ref, split_halves(refs["multiple"]), cloud),
             "multiple_rel_mse": float(m_var.sum() / (m_ref ** 2).sum()),
             "multiple_median_rel_std_error": float(np.median(np.sqrt(m_var.mean(-1)) /
                                                              np.maximum(m_ref.mean(-1), 1e-30))),
             "single_rel_mse": float(s_var.sum() / (s_ref ** 2).sum())}
    timing["width"], timing["repeats"] = timing_width, repeats
    res = {"scene": s.name, "physical_hash": storm.physical_hash, "resolution": [width, height],
           "references": {k: v.summary() for k, v in refs.items()}, "reference_noise": noise,
           "multiple_over_single_brightness": (m_ref.sum(axis=(0, 1)) / s_ref.sum(axis=(0, 1))).tolist(),
           "default": vars(OctaveSettings()).copy(), "rows": rows, "best_by_rel_mse_debiased": best,
           "best_by_mean_rel_error": min(rows, key=lambda row: row["vs_multiple"]["mean_rel_error"]),
           "best_glow_by_mean_rel_error": best_glow, "truncation_km": s.fastpath.truncation,
           "timing": timing,
           "time_to_error": time_to_error(rows, noise, reference_machine_seconds(refs["multiple"]), timing),
           "command": "python -m " + " ".join(["experiments"] + sys.argv[1:]), "provenance": provenance()}
    out.mkdir(parents=True, exist_ok=True)
    write_json(path, res)
    scene.save(s, out / "scene.toml")
    _print_summary(s, res, rows, best_glow, timing_width)
    return res


def _print_summary(s: scene.Scene, res: dict, rows: list, best_glow: dict | None, timing_width: int) -> None:
    """The study's headline rows, on stderr."""
    timing = res["timing"]
    sky = bool(s.sun.enabled and s.atmosphere.bounded)
    plain = [row for row in rows if not row.get("model")]  # the last: the transport glow, alone and with octaves
    named = [row for row in rows if row.get("model")]       # the named models and the ablations
    for row in rows[:2] + plain[-(3 if sky else 2):] + named:
        m = row["vs_multiple"]
        parts = ([f"octaves {row['octaves']}"] if row["octaves"] else []) + \
            ([f"glow {row['glow_ms']['model']}"] if row["glow_ms"] else []) + (["sky transport"] if row["sky_ms"] else [])
        name = row.get("model") or ", ".join(parts) or "single (paper)"
        print(f"{s.name} {name}: vs multiple "
              f"rel MSE {m['rel_mse']:.3f} (less noise {m['rel_mse_debiased']:.3f}), mean rel. error "
              f"{m['mean_rel_error']:.3f} (4×4-pooled {m['mean_rel_error_pooled4']:.3f}), brightness "
              f"{np.round(m['mean_ratio'], 3).tolist()}", file=sys.stderr)
    if best_glow is not None:
        m = best_glow["vs_multiple"]
        print(f"best glow octaves {best_glow['glow_ms']}: mean rel. error {m['mean_rel_error']:.3f}, rel MSE away "
              f"from the channel {best_glow['vs_multiple_away_from_channel']['rel_mse']:.3f}, brightness "
              f"{np.round(m['mean_ratio'], 3).tolist()}", file=sys.stderr)
    if "multiple_mean_rel_error_floor" in res["reference_noise"]:
        n = res["reference_noise"]
        print(f"the reference's noise alone: mean rel. error {n['multiple_mean_rel_error_floor']:.3f} "
              f"(4×4-pooled {n['multiple_mean_rel_error_floor_pooled4']:.3f})", file=sys.stderr)
    print(f"frame at {timing_width} px: {timing['single']:.3f} s single, {timing['octaves']:.3f} s octaves "
          f"(×{timing['ratio_octaves_over_single']:.2f}), {timing['transport']:.3f} s transport "
          f"(×{timing['ratio_transport_over_single']:.2f}; its table once: "
          f"{timing['transport_table_precompute_s']:.1f} s), {timing['diffusion']:.3f} s diffusion "
          f"(×{timing['ratio_diffusion_over_single']:.2f}; its solve once per lighting: "
          f"{timing['diffusion_solve_s']:.2f} s)", file=sys.stderr)
    if res.get("time_to_error"):
        t = res["time_to_error"]
        print(f"{t['model']} at mean rel. error {t['mean_rel_error']:.3f}: first frame "
              f"{t['fast_path_first_frame_s']:.2f} s at {timing_width} px; the reference needs "
              f"{t['reference_seconds_to_error']:.1f} s for its noise alone to give that error "
              f"(×{t['reference_over_fast_path_first_frame']:.0f})", file=sys.stderr)
