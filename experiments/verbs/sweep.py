"""``sweep``: fast-path error and time over one render parameter, against one reference."""

from __future__ import annotations

from .. import cliargs as A
from .common import (executor_args, executor_of, gl_device_option, out_dir, reference_options, resolution, resolve,
                    results_root, scene_arg, size_options, user_errors)


def run(args) -> int:
    from ..sweep import run
    s = resolve(args)
    w, h = resolution(args, s)
    out = out_dir(args, results_root() / "sweep" / s.name / args.param)
    with user_errors(ValueError):  # an unknown or not-yet-sweepable parameter, a value out of range
        with executor_of(args) as ex:
            run(s, args.param, args.values, out, w, h, args.spp_single, args.passes, args.render_reference,
                args.scene, force=args.force, device=args.gl_device, executor=ex)
    print(f"wrote {out / 'sweep.json'}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    sp.add_argument("--param", required=True, help="epsilon, table_size or truncation")
    sp.add_argument("--values", nargs="+", required=True, type=A.number(-1e12, 1e12), help="the parameter's values")
    size_options(sp, 180)
    reference_options(sp, single=1024, passes=16, former=True)
    sp.add_argument("--force", action="store_true", help="redo values already written")
    gl_device_option(sp)
    sp.add_argument("--out", help="output directory (default results/sweep/NAME/PARAM)")
    executor_args(sp)
