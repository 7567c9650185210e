"""``infinite-medium``: the multiple-scattering references against the exact fluence around a point source
in grey air (Case & Zweifel), for every albedo and distance asked (results/infinite-medium)."""

from __future__ import annotations

import sys
from dataclasses import replace

import scene
from scene.atomic import write_json

from .. import cliargs as A
from ..provenance import provenance
from .common import out_dir, resolve, results_root, scene_arg, user_errors


def estimators() -> dict:
    """The probe's estimators by name: the reference's own (today's survival cap and Mitsuba's 0.95) and stock
    ``volpath``."""
    from ..infinite_medium import Estimator
    return {"product": Estimator(), "product-rr0.95": Estimator(rr_max=0.95),
            "directed": Estimator(sampling="directed"),
            "vpl": Estimator(sampling="vpl"), "volpath": Estimator(integrator="volpath")}


def run(args) -> int:
    from groundtruth.backend import use_variant

    from ..infinite_medium import grey_air, measure
    base = resolve(args)
    out = out_dir(args, results_root() / "infinite-medium")
    # the photons of the estimators that trace them are the scene's [reference] settings
    table = {k: replace(e, photons_per_sample=base.reference.photons_per_sample,
                        vpl_photons=base.reference.vpl_photons) for k, e in estimators().items()}
    with user_errors():
        variant = use_variant(args.variant)
    rows = []
    for albedo in args.albedo:
        for r in args.distance:
            for name in args.estimator:
                def progress(p, n, tag=f"albedo {albedo}, {r} mfp, {name}"):
                    print(f"\r{tag}: pass {p}/{n}", end="", file=sys.stderr, flush=True)
                row = measure(base, albedo, r, table[name], face=args.face, spp=args.spp, passes=args.passes,
                              seed=args.seed, progress=progress)
                row["estimator_name"] = name
                row["scene_hash"] = scene.scene_hash(grey_air(base, albedo))
                print(f"\r{row['name']}: albedo {albedo}, {r} mfp: {row['ratio']:.4f} ± {row['ratio_se']:.4f} of "
                      f"exact (median pass {row['median_ratio']:.4f}, largest/median {row['max_over_median']:.3f}, "
                      f"{row['seconds']:.0f} s)", file=sys.stderr)
                rows.append(row)
    result = {"what": "collided fluence around a unit point source in grey isotropic air, sigma_t = 1 km^-1, "
                      "per estimator, against Case & Zweifel's exact solution (groundtruth.infinite_medium)",
              "units": "fluence W km^-2 per W of source power; distance in mean free paths",
              "scene": base.name, "scene_hash": scene.scene_hash(base), "variant": variant, "rows": rows,
              "provenance": provenance()}
    write_json(out / "infinite-medium.json", result)
    scene.save(base, out / "scene.toml")
    print(f"wrote {out / 'infinite-medium.json'}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    sp.add_argument("--albedo", type=A.number(0.0, 1.0, hi_open=True), nargs="+", default=[0.9, 0.99, 0.999],
                    help="single-scattering albedos of the grey air, each in [0, 1)")
    sp.add_argument("--distance", type=A.number(0.0, 50.0, lo_open=True), nargs="+", default=[1.0, 3.0, 5.0],
                    help="the probe's distance from the source, mean free paths, each in (0, 50]")
    sp.add_argument("--estimator", nargs="+", choices=sorted(estimators()), default=["product", "product-rr0.95", "volpath"])
    sp.add_argument("--face", type=A.integer(2, 256), default=16, help="pixels along a cube face's side, in [2, 256]")
    sp.add_argument("--spp", type=A.spp, default=32, help="samples per pixel of a pass")
    sp.add_argument("--passes", type=A.integer(2, 1000), default=16, help="passes (their spread is the error), in [2, 1000]")
    sp.add_argument("--seed", type=A.seed, default=0)
    sp.add_argument("--variant", default="auto", choices=scene.settings.VARIANTS, help="Mitsuba variant")
    sp.add_argument("--out", help="output directory (default results/infinite-medium)")
