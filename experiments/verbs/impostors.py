"""``impostors``: the camera path with and without hierarchical impostors (§4.3): time, error, popping, over C_dist × C_ang × crossfade."""

from __future__ import annotations

from .. import cliargs as A
from .common import gl_device_option, out_dir, resolve, results_root, scene_arg, user_errors


def run(args) -> int:
    from ..impostors import run
    s = resolve(args)
    w = args.width or s.camera.width
    h = args.height or round(w * s.camera.height / s.camera.width)
    out = out_dir(args, results_root() / "impostors" / s.name)
    with user_errors(ValueError):  # tolerances out of range, a scene without a camera path
        c_dist = args.c_dist or [s.fastpath.impostors.c_dist]  # the values of fastpath.impostors.c_dist
        c_ang = args.c_ang or [s.fastpath.impostors.c_ang_deg]
        res = run(s, out, w, h, c_dist, c_ang, args.crossfade, frames=args.frames, force=args.force,
                  device=args.gl_device)
    for row in res["points"]:
        print(f"C_dist {row['c_dist']:g} C_ang {row['c_ang']:g} crossfade {row['crossfade_frames']}: "
              f"×{row['speedup']:.2f}, rel MSE {row['rel_mse_mean']:.2e}, popping {row['popping_mean']:.2e}")
    print(f"wrote {out / 'impostors.json'}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    sp.add_argument("--c-dist", type=A.number(0, 1, lo_open=True, hi_open=True), nargs="+",
                    help="Eq. 13 tolerances, in (0, 1) (default: the scene's fastpath.impostors.c_dist)")
    sp.add_argument("--c-ang", type=A.number(0, 180), nargs="+",
                    help="angular tolerances, degrees (default: the scene's fastpath.impostors.c_ang_deg)")
    sp.add_argument("--crossfade", type=A.integer(0, 1000), nargs="+", default=[0], help="crossfade lengths, frames (0: none)")
    sp.add_argument("--frames", type=A.frames, help="number of frames (default: the scene's animation.frames)")
    sp.add_argument("--width", type=A.pixels, help="frame width (default: the camera's)")
    sp.add_argument("--height", type=A.pixels)
    sp.add_argument("--force", action="store_true", help="redo points already written")
    gl_device_option(sp)
    sp.add_argument("--out", help="output directory (default results/impostors/NAME)")
