"""``bench``: the performance benchmark of the fast path, medians over repeated runs, as JSON.

Stages timed here (more join as the renderers grow):

* ``table``: precompute of the glow table at the scene's table size (NumPy);
* ``glow``: the GL glow pass at the scene's resolution for each source count
  (the scene's strokes resampled to n sources), in both forms: ``splat``
  (footprint quads, the default) and ``fullscreen`` (the paper's per-pixel
  loop; only up to ``fullscreen_max`` sources, it is slow); their ratio is
  measured in the same run;
* ``strokes``: the GL strokes pass.

Every GL timing ends with ``ctx.finish()`` so that it measures the work, not
its submission. The JSON records the machine, the GL renderer, versions and
the command. The same command runs on a GPU machine (``--gl-device gpu``).
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import scene
from scene.atomic import write_json
from scene.sources import place_sources
from scene.spec import SourcesSpec

from .provenance import provenance


def _median_time(fn, repeats: int) -> dict:
    fn()  # warm-up: shader compilation, driver allocations
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return {"median_s": statistics.median(ts), "min_s": min(ts), "max_s": max(ts), "repeats": repeats}


def run(s: scene.Scene, out: Path, source_counts: list[int], repeats: int = 5, device: str = "auto",
        fullscreen_max: int = 500) -> dict:
    from fastpath.context import create_context, renderer_info
    from fastpath.glow import render_glow
    from fastpath.glow_table import build_table
    from fastpath.strokes import render_strokes

    storm = scene.build_storm(s)
    ctx = create_context(device)
    cam = s.camera
    w, h = cam.width, cam.height
    r = s.render
    res = {"scene": s.name, "scene_hash": storm.hash, "resolution": [w, h], "gl": renderer_info(ctx),
           "stages": {}}
    res["stages"]["table"] = {"table_size": r.table_size, "truncation_km": r.truncation,
                              **_median_time(lambda: build_table(storm.air, r.truncation, r.table_size,
                                                                 r.table_size), repeats)}
    tab = build_table(storm.air, r.truncation, r.table_size, r.table_size)
    glow = {"splat": {}, "fullscreen": {}}
    for n in source_counts:
        src = place_sources(storm.segments, SourcesSpec(count=n))
        for method in ("splat", "fullscreen"):
            if method == "fullscreen" and n > fullscreen_max:
                continue
            t = _median_time(lambda: (render_glow(ctx, tab, cam, src.position, src.intensity, w, h, method=method),
                                      ctx.finish()), repeats)
            glow[method][str(n)] = t
            print(f"glow {method:10s} {w}x{h}, {n:5d} sources: {t['median_s'] * 1e3:8.1f} ms "
                  f"(median of {repeats})", file=sys.stderr)
    glow["speedup_splat_over_fullscreen"] = {
        n: glow["fullscreen"][n]["median_s"] / glow["splat"][n]["median_s"] for n in glow["fullscreen"]}
    res["stages"]["glow"] = glow
    res["stages"]["strokes"] = {"segments": len(storm.segments), **_median_time(
        lambda: (render_strokes(ctx, storm.segments, cam, storm.air.sigma_t, w, h), ctx.finish()), repeats)}
    print(f"table {r.table_size}²: {res['stages']['table']['median_s'] * 1e3:.1f} ms; strokes "
          f"{res['stages']['strokes']['median_s'] * 1e3:.1f} ms", file=sys.stderr)
    res["provenance"] = provenance()
    write_json(out / "bench.json", res)
    scene.save(s, out / "scene.toml")
    return res
