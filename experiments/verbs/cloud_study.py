"""``cloud-study``: the fast path's clouds (kernels, LOD, diagnostics) against the reference."""

from __future__ import annotations

from .. import cliargs as A
from .common import out_dir, resolution, resolve, results_root, scene_arg, user_errors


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
    sp.add_argument("--width", type=A.pixels, default=180)
    sp.add_argument("--height", type=A.pixels)
    sp.add_argument("--spp-single", type=A.spp, default=1024, help="spp of the equiangular single-scattering reference")
    sp.add_argument("--passes", type=A.passes, default=16, help="passes of the reference")
    A.former(sp, "--ref-spp", "spp_single", type=A.spp)
    A.former(sp, "--ref-passes", "passes", type=A.passes)
    sp.add_argument("--render-reference", action="store_true", help="render the reference if it is not cached")
    sp.add_argument("--force", action="store_true", help="redo rows that are already written")
    sp.add_argument("--gl-device", default="auto", choices=("auto", "gpu", "cpu"))
    sp.add_argument("--out", help="output directory (default results/cloud-study/NAME)")
