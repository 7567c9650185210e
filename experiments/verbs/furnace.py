"""``furnace``: the white furnace (experiments.furnace): every estimator of the reference, and stock
``volpath``, in a closed conservative scene under a uniform sky, whose radiance must be the sky's."""

from __future__ import annotations

import sys

import scene
from scene.atomic import write_json

from .. import cliargs as A
from ..provenance import provenance
from .common import out_dir, resolve, results_root, scene_arg, user_errors

INTEGRATORS = {"volpath": ("volpath", "", None), "volpath-no-rr": ("volpath", "", 1_000_000),
               "product": ("equiangular", "product", None), "directed": ("equiangular", "directed", None),
               "hybrid": ("equiangular", "hybrid", None), "vpl": ("equiangular", "vpl", None)}
"""The furnace's estimators by name: (integrator, sampling, rr_depth; None: the integrator's own)."""


def run(args) -> int:
    from groundtruth.backend import use_variant

    from ..furnace import furnace_scene, render_furnace, summarise
    base = resolve(args)
    s = furnace_scene(base)
    out = out_dir(args, results_root() / "furnace" / s.name)
    w = args.width
    h = max(1, round(w * s.camera.height / s.camera.width))
    with user_errors():
        variant = use_variant(args.variant)
    storm = scene.build_storm(s)
    rows = []
    for name in args.integrator:
        integ, sampling, rr_depth = INTEGRATORS[name]
        images, var, seconds = render_furnace(storm, integ, sampling, width=w, height=h, spp=args.spp,
                                              passes=args.passes, seed=args.seed, rr_depth=rr_depth)
        row = {"estimator": name, "integrator": integ, "sampling": sampling, "rr_depth": rr_depth,
               "seconds": seconds,
               **summarise(images, var)}
        print(f"{name}: image mean / L_sky = " + ", ".join(f"{r:.4f} ± {e:.4f}" for r, e in
                                                          zip(row["ratio"], row["ratio_se"])), file=sys.stderr)
        rows.append(row)
    write_json(out / "furnace.json", {
        "what": "white furnace: image mean over the sky radiance per channel (1 is exact)",
        "scene": s.name, "scene_hash": scene.scene_hash(base),
        "furnace_scene_hash": storm.hash, "width": w, "height": h, "spp_per_pass": args.spp,
        "variant": variant, "rows": rows, "provenance": provenance()})
    scene.save(s, out / "scene.toml")
    print(f"wrote {out / 'furnace.json'}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    sp.add_argument("--integrator", nargs="+", choices=sorted(INTEGRATORS), default=sorted(INTEGRATORS))
    sp.add_argument("--width", type=A.pixels, default=32, help="image width (the height keeps the camera's aspect)")
    sp.add_argument("--spp", type=A.spp, default=16, help="samples per pixel of a pass")
    sp.add_argument("--passes", type=A.integer(2, 1000), default=16, help="passes (their spread is the error), in [2, 1000]")
    sp.add_argument("--seed", type=A.seed, default=0)
    sp.add_argument("--variant", default="auto", choices=scene.settings.VARIANTS, help="Mitsuba variant")
    sp.add_argument("--out", help="output directory (default results/furnace/NAME)")
