"""``compare``: the fast path against the Mitsuba reference (single and multiple scattering)."""

from __future__ import annotations

from .. import cliargs as A
from .common import executor_args, executor_of, out_dir, resolution, resolve, results_root, scene_arg, user_errors


def run(args) -> int:
    from ..compare import run
    s = resolve(args)
    w, h = resolution(args, s)
    out = out_dir(args, results_root() / "compare" / s.name)
    spp = {"single": args.spp_single, "multiple": args.spp_multiple}
    with user_errors(ValueError):  # ReferenceSettings: spp and passes
        with executor_of(args) as ex:
            run(s, out, w, h, args.scattering, spp, args.passes, args.render_reference, args.scene,
                device=args.gl_device, executor=ex)
    print(f"wrote {out / 'compare.json'}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    sp.add_argument("--width", type=A.pixels, default=180)
    sp.add_argument("--height", type=A.pixels)
    sp.add_argument("--scattering", nargs="+", choices=("single", "multiple"), default=["single", "multiple"])
    sp.add_argument("--spp-single", type=A.spp, default=1024, help="spp of the single-scattering reference (equiangular)")
    sp.add_argument("--spp-multiple", type=A.spp, default=64, help="spp of the multiple-scattering reference (volpath)")
    sp.add_argument("--passes", type=A.passes, default=16, help="reference passes (a divisor of both spp)")
    sp.add_argument("--render-reference", action="store_true", help="render a reference that is not cached")
    sp.add_argument("--gl-device", default="auto", choices=("auto", "gpu", "cpu"))
    sp.add_argument("--out", help="output directory (default results/compare/NAME)")
    executor_args(sp)
