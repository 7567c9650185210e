"""``scene``: print a scene's summary and write a preview of its strokes and cloud."""

from __future__ import annotations

import time

import scene
from scene.atomic import write_json

from .. import cliargs as A
from ..provenance import provenance
from .common import out_dir, resolve, results_root, scene_arg


def run(args) -> int:
    from ..preview import write_preview

    s = resolve(args)
    t0 = time.perf_counter()
    storm = scene.build_storm(s)
    t_build = time.perf_counter() - t0
    out = out_dir(args, results_root() / "scene" / s.name)
    summary = storm.summary()
    print(f"scene {s.name} [{storm.hash}]")
    for k in ("strokes", "segments", "branch_levels", "stroke_length_km", "point_sources", "source_spacing_km",
              "grid", "voxel_km", "metaballs", "metaball_radius_km", "cloud_bounds_km", "image"):
        v = summary[k]
        if isinstance(v, float):
            v = f"{v:.4g}"
        print(f"  {k:20s} {v}")
    t0 = time.perf_counter()
    preview = write_preview(storm, out / "preview.png", width=args.preview_width)
    t_preview = time.perf_counter() - t0
    scene.save(s, out / "scene.toml")
    write_json(out / "summary.json", {
        "summary": summary,
        "timing_s": {"build": t_build, "preview": t_preview},
        "provenance": provenance(),
    })
    print(f"  build {t_build:.2f} s, preview {t_preview:.2f} s")
    print(f"wrote {preview}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    sp.add_argument("--out", help="output directory (default results/scene/NAME)")
    sp.add_argument("--preview-width", type=A.pixels, default=240, help="width of the preview's camera panel rays")
