"""``convergence``: the multiple-scattering estimators' time to a per-pixel error on one scene, measured from
their passes in one run (results/convergence/NAME)."""

from __future__ import annotations

import sys

import scene
from scene.atomic import write_json

from .. import cliargs as A
from ..errors import UserError
from ..provenance import provenance
from .common import out_dir, resolution, resolve, results_root, scene_arg, size_options, user_errors

ESTIMATORS = ("hybrid", "hybrid-lt1", "hybrid-lt0.25", "hybrid-lt0.03", "hybrid-rr0.95", "hybrid-lt1-rr0.95",
              "product", "product-rr0.95", "directed", "hybrid-kernel", "hybrid-lt0.03-kernel", "product-kernel",
              "directed-kernel", "vpl", "vpl-vpl1000", "vpl-vpl5000", "vpl-vpl10000", "vpl-lt0.3", "vpl-lt0.5",
              "vpl-kernel", "vpl-ww", "vpl-lt0.03-ww", "vpl-lt0.01-ww", "hybrid-ww", "vpl-tr0", "hybrid-tr0",
              "product-tr0", "vpl-lobe", "hybrid-lobe", "vpl-tl0", "vpl-tl4", "vpl-tl8", "vpl-tl32", "hybrid-tl0",
              "vpl-lt0.3-tl32")
"""The estimators by name: a sampling, ``-rr0.95`` for Mitsuba's survival cap, ``-ltX`` for the hybrid's X
photons per camera sample (the default is ``reference.photons_per_sample``; ``vpl``: the hybrid with virtual
point lights, ``reference.vpl_photons`` of them or ``-vplN``), ``-ww`` for the light tracer's weight
windows (``reference.weight_windows``), ``-tr0`` for ratio tracking without its Russian roulette
(:data:`groundtruth.estimators.shared.TR_ROULETTE`), ``-lobe`` for the light tracer's connection through
a lobe vertex instead of at the photon's own vertex (``eye_lobe``), ``-tlK`` for K track-length connections
per photon flight (``track_samples``; 0: at the collisions alone, as before them), ``-kernel`` for the
image-space kernel estimate made from it (:mod:`groundtruth.kernel_estimate`)."""


def _estimator(name: str, base: scene.ReferenceSettings):
    """The estimator ``name`` (:data:`ESTIMATORS`), its photons those of the scene's ``[reference]`` unless the
    name sets them."""
    from ..convergence import Estimator
    sampling, *parts = name.split("-")
    kw = {"photons_per_sample": base.photons_per_sample, "vpl_photons": base.vpl_photons}
    for part in parts:
        if part in ("kernel", "ww"):
            kw["kernel" if part == "kernel" else "weight_windows"] = True
        elif part == "lobe":
            kw["eye_lobe"] = True
        elif part.startswith("tl"):
            kw["track_samples"] = int(part[2:])
        elif part.startswith("vpl"):
            kw["vpl_photons"] = int(part[3:])
        elif part.startswith("tr"):
            kw["tr_roulette"] = float(part[2:])
        else:
            kw["rr_max" if part.startswith("rr") else "photons_per_sample"] = float(part[2:])
    return Estimator(sampling=sampling, **kw)


def _hours(seconds: float | None) -> str:
    return "out of reach at the chosen radii (bias)" if seconds is None else f"{seconds / 3600:.2f} h"


def run(args) -> int:
    from groundtruth.backend import use_variant

    from ..convergence import measure
    if any(n.endswith("-kernel") for n in args.estimator) and args.passes < 3:
        raise UserError(f"--passes {args.passes}: a -kernel estimator needs at least 3 (its calibration "
                        "holds some out)")
    first = args.calibrate_with or max(1, args.passes // 4)
    if any(n.endswith("-kernel") for n in args.estimator) and first * args.spp < 2:
        raise UserError(f"--spp {args.spp}: the kernel's calibration estimate from {first} pass(es) needs at "
                        "least 2 samples per pixel (raise --spp, --passes or --calibrate-with)")
    if args.calibrate_with is not None and args.calibrate_with > args.passes - 2:
        raise UserError(f"--calibrate-with {args.calibrate_with}: must be at most --passes − 2 = {args.passes - 2}")
    if args.group_passes is not None and args.passes // args.group_passes < 4:
        raise UserError(f"--group-passes {args.group_passes}: --passes {args.passes} must make at least 4 groups "
                        f"(at least {4 * args.group_passes} passes)")
    s = resolve(args)
    out = out_dir(args, results_root() / "convergence" / s.name)
    w, h = resolution(args, s)
    with user_errors():
        variant = use_variant(args.variant)
    storm = scene.build_storm(s)

    def progress(name, p, n):
        print(f"\r{name}: pass {p}/{n}", end="", file=sys.stderr, flush=True)
    rows = measure(storm, [_estimator(n, s.reference) for n in args.estimator], width=w, height=h, spp=args.spp,
                   passes=args.passes, seed=args.seed, progress=progress, calibrate_with=args.calibrate_with,
                   group_passes=args.group_passes)
    print(file=sys.stderr)
    for r in rows:
        print(f"{r['name']}: {r['seconds']:.0f} s, per-pixel rel. error median {r['rel_std_error_median']:.3f} "
              f"p95 {r['rel_std_error_p95']:.3f}; to 3 % median {_hours(r['seconds_to_median_target'])}; "
              f"largest pass / median {r['largest_pass_over_median']:.2f}", file=sys.stderr)
        for k, v in r.get("parts", {}).items():
            print(f"  {k}: {v['seconds_per_pass_median']:.3g} s per pass, rel. error median "
                  f"{v['rel_std_error_median']:.3f} p95 {v['rel_std_error_p95']:.3f}, the largest in "
                  f"{100 * v['largest_error_in']:.0f} % of the pixels", file=sys.stderr)
        if "held_out" in r:
            ho = r["held_out"]
            print(f"  held out: {ho['group_passes']} passes report a median error of "
                  f"{ho['reported_rel_std_error_median']:.3f}, their means spread by "
                  f"{ho['actual_rel_std_error_median']:.3f} (x{ho['understatement']:.2f}; {ho['groups']} groups)",
                  file=sys.stderr)
        for other, a in r.get("agreement", {}).items():
            print(f"  against {other}: median |z| {a['median_abs_z']:.2f}, {100 * a['within_2']:.0f} % within 2, "
                  f"image sum x{a['image_sum_ratio']:.4f} (z {a['image_sum_z']:.1f})", file=sys.stderr)
    write_json(out / "convergence.json", {
        "what": "multiple-scattering estimators of all orders, equal passes in one run, errors from the passes' spread",
        "scene": s.name, "scene_hash": storm.hash, "variant": variant, "rows": rows, "provenance": provenance()})
    scene.save(s, out / "scene.toml")
    print(f"wrote {out / 'convergence.json'}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    size_options(sp)
    sp.add_argument("--estimator", nargs="+", choices=ESTIMATORS, default=["hybrid", "hybrid-lt1", "hybrid-lt1-rr0.95", "product"])
    sp.add_argument("--spp", type=A.spp, default=4, help="samples per pixel of a pass")
    sp.add_argument("--passes", type=A.integer(2, 1000), default=16, help="passes (their spread is the error), in [2, 1000]")
    sp.add_argument("--calibrate-with", type=A.integer(1, 998), default=None,
                    help="passes the kernel rows' calibration estimate is made from (default a quarter; the "
                         "rest are its truth), in [1, 998] and at most --passes − 2")
    sp.add_argument("--group-passes", type=A.integer(2, 250), default=None,
                    help="passes per group of the held-out check (how far a run of that many passes understates "
                         "its error), in [2, 250]; --passes must make at least 4 groups")
    sp.add_argument("--seed", type=A.seed, default=0)
    sp.add_argument("--variant", default="auto", choices=scene.settings.VARIANTS, help="Mitsuba variant")
    sp.add_argument("--out", help="output directory (default results/convergence/NAME)")
