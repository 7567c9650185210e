"""``compare``: the fast path against the Mitsuba reference (single and multiple scattering)."""

from __future__ import annotations

from .. import cliargs as A
from .common import (executor_args, executor_of, gl_device_option, ms_estimator_option, out_dir, reference_options,
                     resolution, resolve, results_root, scene_arg, size_options, user_errors)


def run(args) -> int:
    from ..compare import run
    s = resolve(args)  # with --frame: that frame's still
    w, h = resolution(args, s)
    out = out_dir(args, results_root() / "compare" / s.name)
    spp = {"single": args.spp_single, "multiple": args.spp_multiple}
    with user_errors(ValueError):  # ReferenceSettings: spp and passes
        with executor_of(args) as ex:
            run(s, out, w, h, args.scattering, spp, args.passes, args.render_reference,
                args.scene if args.frame is None else None,
                device=args.gl_device, executor=ex)
    print(f"wrote {out / 'compare.json'}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    size_options(sp, 180)
    sp.add_argument("--scattering", nargs="+", choices=("single", "multiple"), default=["single", "multiple"])
    reference_options(sp, single=1024, multiple=64, passes=16)
    ms_estimator_option(sp)
    sp.add_argument("--frame", type=A.integer(0, 100000), help="compare at this frame of the scene's animation: its camera and the "
                    "flashes lit then (scene.flashes.still_scene; out: results/compare/NAME-frameNNNN)")
    gl_device_option(sp)
    sp.add_argument("--out", help="output directory (default results/compare/NAME)")
    executor_args(sp)
