"""``cloud-study``: the fast path's clouds (kernels, LOD, diagnostics) against the reference."""

from __future__ import annotations

from .common import (gl_device_option, out_dir, reference_options, resolution, resolve, results_root, scene_arg,
                    size_options, user_errors)


def run(args) -> int:
    from ..cloud_study import run
    s = resolve(args)
    w, h = resolution(args, s)
    out = out_dir(args, results_root() / "cloud-study" / s.name)
    with user_errors():
        run(s, out, w, h, args.spp_single, args.passes, args.render_reference, args.scene, force=args.force,
            device=args.gl_device)
    print(f"wrote {out / 'cloud-study.json'}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    size_options(sp, 180)
    reference_options(sp, single=1024, passes=16, former=True)
    sp.add_argument("--force", action="store_true", help="redo rows that are already written")
    gl_device_option(sp)
    sp.add_argument("--out", help="output directory (default results/cloud-study/NAME)")
