"""``animate``: fast-path frames along the scene's camera path ([animation] key frames)."""

from __future__ import annotations

import scene

from .. import cliargs as A
from .common import (executor_args, executor_of, gl_device_option, out_dir, resolution, resolve, results_root,
                     scene_arg, size_options, user_errors)


def run(args) -> int:
    from ..animate import run
    s = resolve(args)
    out = out_dir(args, results_root() / "animate" / s.name)
    w, h = resolution(args, s)  # the camera's aspect unless both are given
    with user_errors(ValueError):  # a scene without a camera path, tolerances out of range
        if getattr(args, "c_dist", None) is not None or getattr(args, "c_ang", None) is not None:  # draw with impostors
            s = scene.with_overrides(s, {"fastpath.impostors.enabled": True})
        imp = s.fastpath.impostors if s.fastpath.impostors.enabled else None
        if imp is not None and args.executor != "local":
            raise ValueError("--c-dist/--c-ang: frames with impostors depend on the frames before them and are "
                             "rendered in this process; leave --executor out")
        with executor_of(args) as ex:
            res = run(s, out, frames=args.frames, force=args.force, device=args.gl_device, width=w,
                      height=h, impostors=imp, executor=None if imp is not None else ex)
    print(f"{res['n_frames']} frames, {res['total_render_s']:.1f} s of rendering; wrote {out / 'frames.json'}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    sp.add_argument("--frames", type=A.frames, help="number of frames (default: the scene's animation.frames)")
    size_options(sp)
    sp.add_argument("--force", action="store_true", help="render again the frames already written")
    A.alias(sp, "--impostors", "fastpath.impostors.enabled", "draw the cloud with the impostors of §4.3",
            choices=("on", "off"))
    A.alias(sp, "--c-dist", "fastpath.impostors.c_dist", "draw with impostors: Eq. 13 tolerance in (0, 1)",
            type=A.number(0, 1, lo_open=True, hi_open=True))
    A.alias(sp, "--c-ang", "fastpath.impostors.c_ang_deg", "draw with impostors: angular tolerance, degrees",
            type=A.number(0, 180))
    gl_device_option(sp)
    sp.add_argument("--out", help="output directory (default results/animate/NAME)")
    executor_args(sp)
