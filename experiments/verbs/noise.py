"""``noise``: relative RMSE and time of the Mitsuba reference against spp."""

from __future__ import annotations

from .. import cliargs as A
from .common import out_dir, resolution, resolve, results_root, scene_arg


def run(args) -> int:
    from ..noise import run
    s = resolve(args)
    w, h = resolution(args, s)
    out = out_dir(args, results_root() / "groundtruth-noise" / s.name)
    run(s, args.probe_spp, {"single": args.spp_single, "multiple": args.spp_multiple}, w, h, args.scattering, out, passes=args.passes, integrator=args.integrator,
        ref_integrator=args.ref_integrator)
    print(f"wrote {out / 'noise.json'}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    sp.add_argument("--probe-spp", type=A.spp, nargs="+", default=[16, 64, 256], help="spp of the renders measured")
    sp.add_argument("--spp-single", type=A.spp, default=1024,
                    help="spp of the independent single-scattering comparison render")
    sp.add_argument("--spp-multiple", type=A.spp, default=1024,
                    help="spp of the independent multiple-scattering comparison render")
    A.former(sp, "--spp", "probe_spp", type=A.spp, nargs="+")
    A.former(sp, "--ref-spp", ("spp_single", "spp_multiple"), type=A.spp)
    sp.add_argument("--passes", type=A.passes, default=4, help="passes of the comparison render")
    sp.add_argument("--scattering", nargs="+", choices=("single", "multiple"), default=["single", "multiple"])
    sp.add_argument("--width", type=A.pixels, default=180)
    sp.add_argument("--height", type=A.pixels)
    sp.add_argument("--integrator", default="volpath", choices=("volpath", "equiangular"))
    sp.add_argument("--ref-integrator", choices=("volpath", "equiangular"),
                    help="integrator of the comparison render (default: the same)")
    sp.add_argument("--out", help="output directory (default results/groundtruth-noise/NAME)")
