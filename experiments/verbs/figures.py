"""``figures``: the paper's figures (Fig. 5, 6, 7, the §4.3 fly-through) beside Mitsuba."""

from __future__ import annotations

from .. import cliargs as A
from .common import (alias_overrides, executor_args, executor_of, gl_device_option, ms_estimator_option, out_dir, reference_options,
                     results_root, user_errors)


def run(args) -> int:
    from ..figures import run
    spp = {"single": args.spp_single, "multiple": args.spp_multiple}
    out = out_dir(args, results_root() / "figures")
    with user_errors(ValueError):  # an unknown figure, bad spp
        with executor_of(args) as ex:
            res = run(args.which, out, args.width, spp,
                      args.render_reference, repeats=args.repeats, force=args.force, device=args.gl_device,
                      timing_width=args.timing_width, flight_width=args.flight_width, executor=ex,
                      overrides=alias_overrides(args)[0], ms_width=args.ms_width)
    for fig, r in res.items():
        for row in r["table"]:
            print(f"{fig}: {row['quantity']}: paper {row['paper']}, ours {row['ours']}")
    print(f"wrote {', '.join(str(out / f / 'figure.json') for f in res)}")
    return 0


def add_options(sp) -> None:
    sp.add_argument("which", nargs="*", default=["all"], help="fig5 fig6 fig7 impostors, or all (default)")
    sp.add_argument("--width", type=A.pixels, default=180, help="width of the image panels (the fig5 timing is 720×480)")
    sp.add_argument("--ms-width", type=A.pixels, default=None,
                    help="width of the multiple-scattering reference (default: --width; it must divide --width: the "
                         "fast path is box-filtered to it to be measured against it)")
    reference_options(sp, single=1024, multiple=64)
    ms_estimator_option(sp)
    sp.add_argument("--repeats", type=A.repeats, default=3, help="warm frames per fig5 timing (median)")
    sp.add_argument("--timing-width", type=A.pixels, default=720, help="width of the fig5 LOD timing (paper: 720)")
    sp.add_argument("--flight-width", type=A.pixels, default=360, help="width of the fig7 flight simulation's frames")
    sp.add_argument("--force", action="store_true", help="redo rows already written")
    gl_device_option(sp)
    sp.add_argument("--out", help="output directory (default results/figures)")
    executor_args(sp)
