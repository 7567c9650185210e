"""``executor-bench``: the speed-up of a reference render and of an ε sweep with 1 vs N local Ray workers.

Both runs of a pair render the same tasks from scratch (the reference into a
private, emptied cache; the sweep with ``force``), in one process, on an
in-process Ray instance started with that many CPUs (each task holds one CPU
and gives Dr.Jit one thread). The time is the driver's clock over the tasks
(``elapsed_s``: Ray's start-up is excluded, each worker's own set-up — scene,
medium grid, JIT — is included, as it is in any distributed run). The files of
the two runs are compared bitwise. Writes
``results/executors/<scene>/executor-bench.json``.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

import scene
from scene.atomic import write_json

from .provenance import provenance


def run(s: scene.Scene, out: Path, workers: list[int], ref_spp: int, ref_passes: int, width: int,
        sweep_values: list[float], sweep_ref_spp: int, scene_ref: str) -> dict:
    import ray

    from .references import ReferenceSettings, reference
    from scene.exr import read_exr

    from . import sweep
    from .executors import RayExecutor

    storm = scene.build_storm(s)
    height = max(1, round(width * s.camera.height / s.camera.width))
    rows = []
    images = {}
    for n in workers:
        ex = RayExecutor("local", workers=n)
        tmp = Path(tempfile.mkdtemp(prefix=f"executor-bench-{n}-"))
        old = os.environ.get("TESTBED_CACHE")
        try:
            os.environ["TESTBED_CACHE"] = str(tmp)
            ref = reference(storm, ReferenceSettings(scattering="single", spp=ref_spp, passes=ref_passes, width=width,
                                                     height=height, integrator="equiangular"),
                            progress=False, executor=ex)
            images[("ref", n)] = read_exr(ref.path / "mean.exr")
        finally:
            if old is None:
                os.environ.pop("TESTBED_CACHE", None)
            else:
                os.environ["TESTBED_CACHE"] = old
        sw = sweep.run(s, "epsilon", sweep_values, tmp / "sweep", width, height, sweep_ref_spp, 16, False, scene_ref,
                       force=True, executor=ex)
        rows.append({"workers": n, "reference_elapsed_s": ref.sidecar["elapsed_s"],
                     "reference_pass_seconds": ref.sidecar["wall_time_s"], "sweep_elapsed_s": sw["elapsed_s"],
                     "sweep_points": sw["points_rendered"]})
        images[("sweep", n)] = [p["metrics"]["rel_mse"] for p in sw["points"]]
        print(f"{n} worker(s): reference {ref.sidecar['elapsed_s']:.1f} s, sweep {sw['elapsed_s']:.1f} s",
              file=sys.stderr)
        shutil.rmtree(tmp, ignore_errors=True)
        ray.shutdown()
    base = rows[0]
    for r in rows:
        r["reference_speedup"] = base["reference_elapsed_s"] / r["reference_elapsed_s"]
        r["sweep_speedup"] = base["sweep_elapsed_s"] / r["sweep_elapsed_s"]
    n0 = workers[0]
    same = {f"workers_{n}": {
        "reference_bitwise": bool(np.array_equal(images[("ref", n)][0], images[("ref", n0)][0])
                                  and np.array_equal(images[("ref", n)][1]["variance"], images[("ref", n0)][1]["variance"])),
        "sweep_metrics_equal": images[("sweep", n)] == images[("sweep", n0)]} for n in workers[1:]}
    res = {"scene": s.name, "resolution": [width, height], "reference": {"spp": ref_spp, "passes": ref_passes,
                                                                          "integrator": "equiangular"},
           "sweep": {"param": "epsilon", "values": sweep_values}, "rows": rows, "same_results": same,
           "cores": os.cpu_count(), "command": "python -m " + " ".join(["experiments"] + sys.argv[1:]),
           "provenance": provenance()}
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "executor-bench.json", res)
    return res
