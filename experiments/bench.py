"""``bench``: the performance benchmark of the fast path, medians over repeated runs, as JSON.

Stages timed here (more join as the renderers grow):

* ``table``: precompute of the glow table at the scene's table size (NumPy);
* ``glow``: the GL glow pass at the scene's resolution for each source count
  (the scene's strokes resampled to n sources), in both forms: ``splat``
  (footprint quads, the default) and ``fullscreen`` (the paper's per-pixel
  loop; only up to ``fullscreen_max`` sources, it is slow); their ratio is
  measured in the same run;
* ``strokes``: the GL strokes pass;
* ``frame``: whole fast-path frames of the scene (:class:`fastpath.renderer.FastRenderer`) at its
  resolution for each cloud transmittance kernel, LOD on (the scene's ε) and off (ε = 0): the median of
  every stage (Eq. 12 cuts, transmittance, Eq. 9 gather, the view pass with the glow, strokes, total) and
  the LOD's speed-up of the cloud-lighting stage (cuts + transmittance + gather) in the same run. The
  precomputations cached per scene (glow table, octree, density volume) are timed once, apart;
* ``scaling`` (``--scaling``): the ray-march frame against the number of metaballs (the cloud grid
  scaled, 10³ to a few 10⁵ on this machine: the density volume of 10⁶ metaballs alone would need
  ~2·10⁸ texels) and against the number of point sources (5 to 5000).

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


LIGHTING = ("cloud_lod", "cloud_transmittance", "cloud_gather")


def bench_frames(storm, w: int, h: int, kernels: list[str], repeats: int, device: str, ctx) -> dict:
    """Median stage times of whole frames per kernel, LOD on and off (ε = 0; one repeat for a slow kernel)."""
    from fastpath.renderer import FastRenderer

    r = FastRenderer(ctx=ctx)
    first = r.render(scene.with_fastpath(storm, transmittance=kernels[0]), w, h)  # precomputations, shaders
    pre = {k: first.times.get(k, 0.0) for k in ("table", "octree")}
    out = {"precompute_s": pre, "kernels": {}}
    for kern in kernels:
        t0 = time.perf_counter()
        r.render(scene.with_fastpath(storm, transmittance=kern), w, h)  # warm: this kernel's volume / shaders
        pre_k = time.perf_counter() - t0
        rows = {}
        for lod in (True, False):
            n = repeats if lod else max(1, repeats // 3)
            st = scene.with_fastpath(storm, transmittance=kern, lod=lod)
            frames = [r.render(st, w, h) for _ in range(n)]
            stages = {k: statistics.median(f.times[k] for f in frames) for k in frames[0].times}
            stages["lighting"] = statistics.median(sum(f.times.get(k, 0.0) for k in LIGHTING) for f in frames)
            rows["lod" if lod else "no_lod"] = {"median_s": stages, "repeats": n, "cut_total": frames[0].info.get("cut_total"),
                                                "epsilon": frames[0].info.get("epsilon")}
            print(f"frame {kern:8s} {'LOD' if lod else 'no LOD'} {w}x{h}: "
                  + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in stages.items()) + f" (median of {n})", file=sys.stderr)
        rows["lod_speedup_lighting"] = rows["no_lod"]["median_s"]["lighting"] / rows["lod"]["median_s"]["lighting"]
        rows["lod_speedup_frame"] = rows["no_lod"]["median_s"]["total"] / rows["lod"]["median_s"]["total"]
        rows["first_frame_s"] = pre_k
        out["kernels"][kern] = rows
    return out


def bench_scaling(s: scene.Scene, w: int, h: int, grid_factors: list[float], source_counts: list[int],
                  repeats: int, ctx) -> dict:
    """Frame cost (ray march, LOD) against the number of metaballs (the cloud grid scaled by each factor,
    the metaball radius with it so the field keeps its shape) and against the number of point sources."""
    from fastpath.renderer import FastRenderer

    def frames(sc):
        storm = scene.with_fastpath(scene.build_storm(sc), transmittance="raymarch")
        r = FastRenderer(ctx=ctx)
        t0 = time.perf_counter()
        r.render(storm, w, h)  # precomputations (density volume) and shaders
        first = time.perf_counter() - t0
        fs = [r.render(storm, w, h) for _ in range(repeats)]
        med = {k: statistics.median(f.times[k] for f in fs) for k in fs[0].times}
        return {"metaballs": storm.n_metaballs, "point_sources": len(storm.sources), "first_frame_s": first,
                "median_s": med, "cut_total": fs[0].info.get("cut_total"), "repeats": repeats}

    out = {"metaballs": [], "sources": []}
    for f in grid_factors:
        res = [max(4, round(n * f)) for n in s.cloud.resolution]
        sc = scene.with_overrides(s, {"cloud.resolution": res, "cloud.metaball_radius": s.cloud.metaball_radius / f})
        row = {"grid_factor": f, "grid": res, **frames(sc)}
        out["metaballs"].append(row)
        print(f"scaling: {row['metaballs']:8d} metaballs: frame {row['median_s']['total'] * 1e3:.0f} ms "
              f"(first {row['first_frame_s']:.1f} s)", file=sys.stderr)
    for n in source_counts:
        row = {**frames(scene.with_overrides(s, {"sources.count": n}))}
        out["sources"].append(row)
        print(f"scaling: {n:5d} sources: frame {row['median_s']['total'] * 1e3:.0f} ms", file=sys.stderr)
    return out


def run(s: scene.Scene, out: Path, source_counts: list[int], repeats: int = 5, device: str = "auto",
        fullscreen_max: int = 500, frame_kernels: tuple[str, ...] = ("raymarch", "splat"), frame_repeats: int = 3,
        scaling: bool = False, grid_factors: tuple[float, ...] = (0.25, 0.5, 1.0, 1.5),
        scaling_sources: tuple[int, ...] = (5, 50, 500, 5000)) -> dict:
    from fastpath.core.context import create_context, renderer_info
    from fastpath.paper.glow import render_glow
    from fastpath.paper.glow_table import build_table
    from fastpath.paper.strokes import render_strokes

    storm = scene.build_storm(s)
    ctx = create_context(device)
    cam = s.camera
    w, h = cam.width, cam.height
    r = s.fastpath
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
    if frame_kernels:
        res["stages"]["frame"] = bench_frames(storm, w, h, frame_kernels, frame_repeats, device, ctx)
    if scaling:
        res["stages"]["scaling"] = bench_scaling(s, w, h, list(grid_factors), list(scaling_sources), frame_repeats, ctx)
    res["provenance"] = provenance()
    write_json(out / "bench.json", res)
    scene.save(s, out / "scene.toml")
    return res
