"""``sweep``: the fast path's error and time against one fixed reference, over one parameter.

Parameters of the scene's ``[fastpath]`` block only (``epsilon``, ``table_size``,
``truncation``): they leave the physical scene, and so the reference, as it
is (equiangular single scattering, from the cache or ``--render-reference``).
Every value is rendered after a warm-up of its own settings (the table and
the shaders are precomputed once per value and timed apart); the row holds
the metrics of :func:`experiments.metrics.all_metrics`, the relative MSE away
from the channel and in the cloud (masks of :mod:`experiments.cloud_study`),
the frame's stage times and the cloud-lighting time. Each point is a task of an
executor (``--executor local|ray``, :mod:`experiments.executors`); the driver
writes its row when it completes. Rows are files
(``points/PARAM=VALUE.json``): a killed sweep resumes, a finished one does
nothing. Plots: error and time against the parameter and the time–error
Pareto front, the paper's value marked.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

import scene
from scene.integrity import read_json
from scene.atomic import write_json, write_via

from .cloud_study import LIGHTING_STAGES
from .executors import InlineExecutor, Task
from .metrics import all_metrics, away_from_channel, region
from .provenance import provenance
from .tasks import fastpath_point

PARAMS = {"epsilon": ("fastpath.epsilon", float, 0.2), "table_size": ("fastpath.table_size", int, 128),
          "truncation": ("fastpath.truncation", float, 1.5)}
"""Sweepable parameter → (scene field, type, the paper's value)."""
ELSEWHERE = {"c_dist": "the impostor tolerances act along a camera path: python -m experiments impostors SCENE "
                       "--c-dist ... --c-ang ...",
             "c_ang": "the impostor tolerances act along a camera path: python -m experiments impostors SCENE "
                      "--c-dist ... --c-ang ...",
             "n_sources": "not sweepable against one reference: the sources are the physical lights "
                          "(python -m experiments bench SCENE --sources ... times the fast path over their number)"}


def run(s: scene.Scene, param: str, values: list, out: Path, width: int, height: int, ref_spp: int, passes: int,
        render_reference: bool, scene_ref: str, force: bool = False, device: str = "auto", executor=None) -> dict:
    """``executor`` (:mod:`experiments.executors`) renders the points as tasks (None: in this process); the
    reference's passes too, when it is rendered here."""
    from .references import ReferenceSettings, reference

    if param in ELSEWHERE:
        raise ValueError(f"--param {param}: {ELSEWHERE[param]}; allowed here: {', '.join(PARAMS)}")
    if param not in PARAMS:
        raise ValueError(f"--param {param}: must be one of {', '.join(PARAMS)}")
    field, kind, paper = PARAMS[param]
    scenes = [_with_value(s, param, field, kind, value) for value in values]  # all checked before any work
    storm0 = scene.build_storm(s)
    ref = reference(storm0, ReferenceSettings(scattering="single", spp=ref_spp, passes=passes, width=width,
                                              height=height, integrator="equiangular"),
                    scene_ref=scene_ref, allow_render=render_reference, executor=executor)
    m, var = ref.mean.astype(np.float64), ref.variance
    pts = out / "points"
    rows = []
    tasks, value_of = [], {}
    t_start = time.perf_counter()
    for value, sv in scenes:
        path = pts / f"{param}={value:g}.json"
        row = read_json(path) if not force else None
        if row is not None:
            rows.append(row)
            continue
        tasks.append(Task(f"{param}={value:g}", fastpath_point, (sv, width, height, device)))
        value_of[tasks[-1].key] = value
    ex = executor if executor is not None else InlineExecutor()
    for task, f in ex.run(tasks):
        sv = task.args[0]
        value = value_of[task.key]
        st = scene.build_storm(sv)
        v = f["view"].astype(np.float64)
        away = away_from_channel(sv, st, width, height)
        cloud = (f["transmittance"][..., 0] < 0.5) & away
        row = {"param": param, "value": value, "metrics": all_metrics(m, v, var),
               "rel_mse_away": region(m, var, v, away)["rel_mse_debiased"],
               "rel_mse_cloud": region(m, var, v, cloud)["rel_mse_debiased"], "times_s": f["times"],
               "lighting_s": sum(f["times"].get(k, 0.0) for k in LIGHTING_STAGES), "info": f["info"]}
        write_json(pts / f"{task.key}.json", row)
        rows.append(row)
        print(f"{param} = {value:g}: rel MSE {row['metrics']['rel_mse']:.4f} (away {row['rel_mse_away']:.4f}), "
              f"FLIP {row['metrics']['flip_hdr']:.3f}, frame {f['times']['total'] * 1e3:.0f} ms", file=sys.stderr)
    rows.sort(key=lambda x: x["value"])
    res = {"scene": s.name, "param": param, "paper_value": paper, "resolution": [width, height],
           "executor": (executor or InlineExecutor()).describe(), "points_rendered": len(tasks),
           "elapsed_s": time.perf_counter() - t_start,
           "reference": ref.summary(), "points": rows,
           "command": "python -m " + " ".join(["experiments"] + sys.argv[1:]), "provenance": provenance()}
    write_json(out / "sweep.json", res)
    scene.save(s, out / "scene.toml")
    _plot(out / "sweep.png", param, paper, rows)
    return res


def _with_value(s: scene.Scene, param: str, field: str, kind: type, value: float) -> tuple[float, scene.Scene]:
    """(value, the scene with it), checked as its field is (an integer field takes no fraction)."""
    if kind is int:
        if value != int(value):
            raise ValueError(f"--values {value:g}: {param} ({field}) must be an integer")
        value = int(value)
    try:
        return value, scene.with_overrides(s, {field: value})
    except scene.SceneError as e:
        raise ValueError(f"--values {value:g}: {e}") from None


def pareto(times: list[float], errors: list[float]) -> list[int]:
    """Indices of the points no other point beats in both time and error, by increasing time."""
    order = np.argsort(times, kind="stable")
    front, best = [], np.inf
    for i in order:
        if errors[i] < best:
            front.append(int(i))
            best = errors[i]
    return front


def _plot(path: Path, param: str, paper, rows: list[dict]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [p["value"] for p in rows]
    err = [p["metrics"]["rel_mse"] for p in rows]
    away = [p["rel_mse_away"] for p in rows]
    t = [p["times_s"]["total"] for p in rows]
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    ax[0].plot(x, err, "o-", label="rel MSE")
    ax[0].plot(x, away, "s--", label="rel MSE away from the channel")
    ax[1].plot(x, t, "o-")
    front = pareto(t, err)
    ax[2].plot(t, err, "o", color="0.6")
    ax[2].plot([t[i] for i in front], [err[i] for i in front], "o-", color="C3", label="Pareto front")
    for a in ax[:2]:
        a.axvline(paper, color="k", ls=":", label=f"paper: {paper:g}")
        a.set_xlabel(param)
    if param in ("epsilon",):
        for a in ax[:2]:
            a.set_xscale("symlog", linthresh=0.01)
    ax[0].set_ylabel("relative MSE vs reference")
    ax[1].set_ylabel("frame time, s")
    ax[2].set_xlabel("frame time, s")
    ax[2].set_ylabel("relative MSE")
    if paper in x:
        i = x.index(paper)
        ax[2].plot([t[i]], [err[i]], "k*", ms=12, label="paper's value")
    for a in ax:
        a.legend(fontsize=7)
    fig.tight_layout()
    write_via(path, lambda p: fig.savefig(p, dpi=90, format="png"))
    plt.close(fig)
