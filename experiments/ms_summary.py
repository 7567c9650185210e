"""``ms-summary``: the cloud's octave setting chosen across scenes, from finished ``ms-study`` results.

Each ``--grid`` study holds, per cloud octave setting (N, a, b, c), the frame
with the air's radiative-transfer glow (and, under a sun, the sunlight's
higher orders) against that scene's multiple-scattering reference. This
verb lines the studies up, setting by setting, and picks the one with the
lowest mean over the scenes of the mean relative error (keeping the code's current one unless the best
beats it by more than :data:`MARGIN`): the rule behind :data:`scene.settings.CLOUD_OCTAVES`.
Each scene's floor (the mean relative error of the reference's own noise) is listed beside it.

It also lines up the named models (single scattering, ``transport``, ``diffusion``, ``diffusion-cloud``),
mean and 4×4-pooled mean relative error per scene: the measurement behind
:data:`scene.settings.DEFAULT_MS_MODEL`.

Writes ``results/ms-study/summary.json``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from scene.atomic import write_json

from .provenance import provenance

STUDIES = ("tiny-T15-32x24-32768spp-vpl", "fig5-T15-45x30-4096spp-vpl", "fig6e-T15-45x30-2048spp-vpl")
"""The default studies: the stored multiple-scattering reference of each of tiny, fig5 and the sunset
(:data:`experiments.regression.CASES`), all three with the glow table's T = 15 km (``min_truncation_km`` of
the ``ms-*`` fragments, as ``compare`` and ``figures`` render them), each by the default estimator
(:mod:`groundtruth.estimators.vpl`). Their floors are each study's ``reference_noise`` and the summary's
(results/ms-study/, docs/method.md). The fast path's frame depends on its size at the smallest sizes: the
``*-180x120-*`` studies measure the same models larger, to check a 45×30 row against."""


def _transport_rows(study: dict) -> dict[tuple, dict]:
    """Cloud setting → row, for the rows with the transport glow (and the sun's higher orders where the scene
    has them: the rows of the full model)."""
    has_sky = any(r.get("sky_ms") for r in study["rows"])
    out = {}
    for r in study["rows"]:
        if r.get("model"):  # a named model with more than the octaves (the cloud's diffusion)
            continue
        if r["octaves"] and r["glow_ms"] and r["glow_ms"]["model"] == "transport" and bool(r.get("sky_ms")) == has_sky:
            out[tuple(r["octaves"][k] for k in ("n", "a", "b", "c"))] = r
    return out


def model_rows(study: dict) -> dict[str, dict]:
    """The named models' rows of a study: 'single' (the paper), 'transport' (the full model's row of the
    grid), and the rows ``ms-study`` names ('diffusion', 'diffusion-cloud', and the ablations of
    :data:`scene.settings.ABLATIONS`)."""
    out = {}
    for r in study["rows"]:
        if r.get("model"):
            out[r["model"]] = r
        elif r["octaves"] is None and r["glow_ms"] is None:
            out.setdefault("single", r)
    t = _transport_rows(study)
    from scene.settings import CLOUD_OCTAVES
    if CLOUD_OCTAVES.key() in t:
        out["transport"] = t[CLOUD_OCTAVES.key()]
    return out


MARGIN = 0.005
"""A grid setting or a model replaces the code's current one (:data:`~scene.settings.CLOUD_OCTAVES`,
:data:`~scene.settings.DEFAULT_MS_MODEL`) only if its mean over the scenes is lower by more than
this: below it the references' noise can reorder them, and a default that flips on noise would
change every figure for nothing. The summary records the grid's best beside what it keeps."""


def _keep_current(best_name, best_mean: float, current_name, current_mean: float | None):
    """(name chosen, kept the current one?) by the :data:`MARGIN` rule."""
    if current_mean is not None and current_name != best_name and current_mean - best_mean <= MARGIN:
        return current_name, True
    return best_name, False


def run(root: Path, studies: list[str], out: Path) -> dict:
    data = {}
    for name in studies:
        path = root / name / "study.json"
        if not path.is_file():
            raise FileNotFoundError(f"{path} is missing: run the ms-study of its row in docs/results.md with --grid first")
        data[name] = json.loads(path.read_text())
    rows = {name: _transport_rows(d) for name, d in data.items()}
    common = set.intersection(*(set(r) for r in rows.values()))
    if not common:
        raise ValueError(f"the studies {studies} share no cloud octave setting: run them with --grid")
    table = []
    for key in sorted(common):
        mre = {name: rows[name][key]["vs_multiple"]["mean_rel_error"] for name in studies}
        table.append({"octaves": dict(zip(("n", "a", "b", "c"), key)), "mean_rel_error": mre,
                      "mean_over_scenes": sum(mre.values()) / len(mre)})
    table.sort(key=lambda t: t["mean_over_scenes"])
    from scene.settings import ABLATIONS, CLOUD_OCTAVES, DEFAULT_MS_MODEL
    per = {name: model_rows(d) for name, d in data.items()}

    def summarise(names) -> dict:
        out = {}
        for m in names:
            if all(m in per[n] for n in studies):
                v = {n: per[n][m]["vs_multiple"] for n in studies}
                pooled = {n: x.get("mean_rel_error_pooled4") for n, x in v.items()}
                out[m] = {"mean_rel_error": {n: x["mean_rel_error"] for n, x in v.items()},
                          "mean_rel_error_pooled4": pooled,
                          "brightness": {n: x.get("mean_ratio") for n, x in v.items()},
                          # the cloud's pixels and the clear air apart (studies run before it lack it: None)
                          "mean_rel_error_by_region": {n: per[n][m].get("vs_multiple_mean_rel_error_by_region")
                                                       for n in studies},
                          "mean_over_scenes": sum(x["mean_rel_error"] for x in v.values()) / len(v),
                          "pooled4_mean_over_scenes": (sum(pooled.values()) / len(v)
                                                       if None not in pooled.values() else None)}
        return out

    models = summarise(("single", "transport", "diffusion", "diffusion-cloud"))
    ablations = summarise(ABLATIONS)  # measured beside the models, never chosen
    by_key = {tuple(t["octaves"][k] for k in ("n", "a", "b", "c")): t for t in table}
    best_key = next(k for k, t in by_key.items() if t is table[0])
    current = by_key.get(CLOUD_OCTAVES.key())
    key, kept = _keep_current(best_key, table[0]["mean_over_scenes"], CLOUD_OCTAVES.key(),
                              current["mean_over_scenes"] if current else None)
    chosen = by_key[key]
    best_model = min(models, key=lambda m: models[m]["mean_over_scenes"]) if models else None
    model_kept = False
    if best_model is not None:
        best_model, model_kept = _keep_current(
            best_model, models[best_model]["mean_over_scenes"], DEFAULT_MS_MODEL,
            models[DEFAULT_MS_MODEL]["mean_over_scenes"] if DEFAULT_MS_MODEL in models else None)
    res = {"studies": list(studies),
           "floors": {n: d["reference_noise"].get("multiple_mean_rel_error_floor") for n, d in data.items()},
           "references": {n: d["references"]["multiple"]["key"] for n, d in data.items()},
           "floors_pooled4": {n: d["reference_noise"].get("multiple_mean_rel_error_floor_pooled4")
                              for n, d in data.items()},
           "floors_by_region": {n: d["reference_noise"].get("multiple_mean_rel_error_floor_by_region")
                                for n, d in data.items()},
           "chosen": chosen, "grid_best": table[0], "kept_current_octaves": kept, "margin": MARGIN,
           "rows": table, "models": models, "ablations": ablations, "best_model": best_model,
           "kept_current_model": model_kept,
           "command": "python -m " + " ".join(["experiments"] + sys.argv[1:]), "provenance": provenance()}
    write_json(out, res)
    for t in table[:5]:
        print(f"{t['octaves']}: " + ", ".join(f"{n} {v:.3f}" for n, v in t["mean_rel_error"].items())
              + f"; mean {t['mean_over_scenes']:.3f}", file=sys.stderr)
    for m, v in (*models.items(), *((f"{a} (ablation)", x) for a, x in ablations.items())):
        print(f"model {m}: " + ", ".join(f"{n} {x:.3f}" for n, x in v["mean_rel_error"].items())
              + f"; mean {v['mean_over_scenes']:.3f} (4×4-pooled {v['pooled4_mean_over_scenes']})", file=sys.stderr)
    print(f"best model: {res['best_model']}" + (" (kept: the grid's best wins by ≤ the margin)" if model_kept else ""),
          file=sys.stderr)
    print(f"chosen cloud octaves: {chosen['octaves']}" + (f" (kept; the grid's best {table[0]['octaves']} wins by "
          f"{chosen['mean_over_scenes'] - table[0]['mean_over_scenes']:.4f} ≤ {MARGIN})" if kept else ""),
          file=sys.stderr)
    print("floors: " + ", ".join(f"{n} {v:.3f}" for n, v in res["floors"].items() if v is not None), file=sys.stderr)
    d = models.get(DEFAULT_MS_MODEL, {}).get("mean_rel_error_by_region") or {}
    for n, reg in d.items():
        fl = res["floors_by_region"].get(n)
        if reg and fl:
            print(f"{DEFAULT_MS_MODEL} on {n}: cloud pixels {reg['cloud']:.3f} (floor {fl['cloud']:.3f}, "
                  f"{reg['cloud_pixels']} px), clear air {reg['clear_air']:.3f} (floor {fl['clear_air']:.3f})",
                  file=sys.stderr)
    return res
