"""``sweep``: fast-path error and time over one render parameter, against one reference."""

from __future__ import annotations

from .. import cliargs as A
from .common import executor_args, executor_of, out_dir, resolution, resolve, results_root, scene_arg, user_errors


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
    sp.add_argument("--width", type=A.pixels, default=180)
    sp.add_argument("--height", type=A.pixels)
    sp.add_argument("--spp-single", type=A.spp, default=1024, help="spp of the single-scattering reference")
    sp.add_argument("--passes", type=A.passes, default=16, help="passes of the reference")
    A.former(sp, "--ref-spp", "spp_single", type=A.spp)
    A.former(sp, "--ref-passes", "passes", type=A.passes)
    sp.add_argument("--render-reference", action="store_true", help="render the reference if it is not cached")
    sp.add_argument("--force", action="store_true", help="redo values already written")
    sp.add_argument("--gl-device", default="auto", choices=("auto", "gpu", "cpu"))
    sp.add_argument("--out", help="output directory (default results/sweep/NAME/PARAM)")
    executor_args(sp)
