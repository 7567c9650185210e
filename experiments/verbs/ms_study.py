"""``ms-study``: the fast path's multiple-scattering models (octaves, transport, diffusion) against the multiple-scattering reference."""

from __future__ import annotations

import argparse

from .. import cliargs as A
from .common import (gl_device_option, ms_estimator_option, out_dir, reference_options, resolution, resolve,
                     results_root, scene_arg, size_options, user_errors)


def run(args) -> int:
    from ..ms_study import run
    s = resolve_study(args)
    w, h = resolution(args, s)
    out = out_dir(args, results_root() / "ms-study" / s.name)
    with user_errors(ValueError):
        run(s, out, w, h, args.spp_multiple, args.spp_single, args.render_reference, args.scene,
            args.grid, args.timing_width, args.repeats, args.force, device=args.gl_device, glow_grid=args.glow_grid)
    print(f"wrote {out / 'study.json'}")
    return 0


def resolve_study(args):
    """The study's scene (:func:`.common.resolve`), with the former flags' estimator where ``--ms-estimator``
    is not given."""
    former = _former_estimator(args)
    if former is not None and getattr(args, "ms_estimator", None) is None:
        args.ms_estimator = former
    return resolve(args)


def _former_estimator(args) -> str | None:
    """``reference.ms_estimator`` as the former ``--integrator`` / ``--sampling`` pair spelt it, or None when
    neither is given. ``--integrator equiangular`` alone means 'product', the default of ``--sampling`` when
    the studies that spell it so were made (their study.json records it)."""
    integrator, sampling = getattr(args, "integrator", None), getattr(args, "sampling", None)
    if integrator is None and sampling is None:
        return None
    if integrator == "volpath":
        return "volpath"
    return f"equiangular.{sampling or 'product'}"


def add_options(sp) -> None:
    scene_arg(sp)
    size_options(sp, 64)
    reference_options(sp, single=1024, multiple=256)
    ms_estimator_option(sp, kernel=False)
    # former spellings of --ms-estimator (the commands older studies recorded still run); not in --help
    sp.add_argument("--integrator", choices=("volpath", "equiangular"), default=None, help=argparse.SUPPRESS)
    sp.add_argument("--sampling", choices=("product", "directed", "hybrid", "vpl"), default=None,
                    help=argparse.SUPPRESS)
    sp.add_argument("--grid", action="store_true", help="also every octave setting of the grid (N, a, b, c)")
    sp.add_argument("--glow-grid", action="store_true", help="also the octave sum on the air's glow, over its grid")
    sp.add_argument("--timing-width", type=A.pixels, default=720, help="width of the timed frames")
    sp.add_argument("--repeats", type=A.repeats, default=3)
    sp.add_argument("--force", action="store_true", help="redo a finished study")
    gl_device_option(sp)
    sp.add_argument("--out", help="output directory (default results/ms-study/NAME)")
