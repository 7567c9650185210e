"""``bench``: time the fast path's stages (medians) and write JSON."""

from __future__ import annotations

from .. import cliargs as A
from ..errors import UserError
from .common import gl_device_option, out_dir, resolve, results_root, user_errors


def run(args) -> int:
    from fastpath.core.context import GLContextError

    from ..bench import run
    s = resolve(args)
    out = out_dir(args, results_root() / "bench" / s.name)
    if args.equal_error:
        from ..equal_error import run as run_equal
        w = args.width
        h = round(w * s.camera.height / s.camera.width)
        probe = {"equiangular": {"single": args.probe_spp[0], "multiple": args.probe_spp[1]},
                 "volpath": {"single": args.probe_spp[2], "multiple": args.probe_spp[3]}}
        with user_errors(ValueError):  # ReferenceSettings: spp and passes
            run_equal(s, out, w, h, args.spp_single, probe, args.probe_passes, args.scattering, args.render_reference,
                      args.scene)
        print(f"wrote {out / 'equal-error.json'}")
        return 0
    try:
        run(s, out, args.sources, repeats=args.repeats, device=args.gl_device, frame_kernels=args.frame_kernels,
            frame_repeats=args.frame_repeats, scaling=args.scaling)
    except GLContextError as e:
        raise UserError(str(e)) from None
    print(f"wrote {out / 'bench.json'}")
    return 0


def add_options(sp) -> None:
    sp.add_argument("scene", nargs="?", default="fig5")
    sp.add_argument("--set", action="append", metavar="FIELD=VALUE")
    sp.add_argument("--sources", type=A.sources, nargs="+", default=[50, 500], help="point-source counts for the glow")
    sp.add_argument("--repeats", type=A.repeats, default=5)
    sp.add_argument("--frame-kernels", nargs="*", default=["raymarch", "splat"], choices=("raymarch", "splat"),
                    help="transmittance kernels of the whole-frame benchmark (none: skip it)")
    sp.add_argument("--frame-repeats", type=A.repeats, default=3, help="frames per kernel with LOD (a third without)")
    sp.add_argument("--scaling", action="store_true",
                    help="also time frames against the number of metaballs and of point sources")
    gl_device_option(sp)
    sp.add_argument("--out", help="output directory (default results/bench/NAME)")
    sp.add_argument("--equal-error", action="store_true",
                    help="instead: Mitsuba's time to the fast path's error and to 1%% RMSE (equal-error.json)")
    sp.add_argument("--width", type=A.pixels, default=180, help="--equal-error: image width")
    sp.add_argument("--spp-single", type=A.spp, default=1024, help="--equal-error: single-scattering reference spp")
    A.former(sp, "--ref-spp", "spp_single", type=A.spp)
    sp.add_argument("--probe-spp", type=A.spp, nargs=4, default=[64, 16, 64, 16],
                    metavar=("EQ_SINGLE", "EQ_MULTIPLE", "VOLPATH_SINGLE", "VOLPATH_MULTIPLE"),
                    help="--equal-error: spp of each probe")
    sp.add_argument("--probe-passes", type=A.passes, default=4, help="--equal-error: passes per probe")
    sp.add_argument("--scattering", nargs="+", default=["single", "multiple"], choices=("single", "multiple"))
    sp.add_argument("--render-reference", action="store_true", help="--equal-error: render missing references")
