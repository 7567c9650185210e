"""``render``: render a scene with one renderer."""

from __future__ import annotations

from pathlib import Path

import scene
from scene.atomic import write_json

from .. import cliargs as A
from ..errors import UserError
from ..provenance import provenance
from .common import (executor_args, executor_of, fastpath_aliases, gl_device_option, reference_aliases, resolution,
                    resolve, results_root, scene_arg)


def render_fastpath(args, s: scene.Scene, out: Path) -> int:
    from fastpath.core.context import GLContextError
    from fastpath.renderer import FastRenderer
    from scene.exr import write_exr

    w, h = resolution(args, s)
    if s.fastpath.glow == "sun2005":
        from fastpath.beyond.glow_sun import check_haze_g
        from scene.optics import air_optics
        if (air_optics(s.air).sigma_s_haze > 0).any():
            check_haze_g(s.air.haze_g)
    storm = scene.build_storm(s)
    try:
        renderer = FastRenderer(device=args.gl_device)
    except GLContextError as e:
        raise UserError(str(e)) from None
    frame = renderer.render(storm, w, h, extra_layers=args.extra_layers)
    write_exr(out, frame.composite, metadata={"scene_hash": storm.hash})
    for name, layer in frame.layers.items():
        write_exr(out.with_name(f"{out.stem}.{name}.exr"), layer, metadata={"scene_hash": storm.hash, "layer": name})
    write_json(out.with_suffix(".json"), {"scene": s.name, "scene_hash": storm.hash, "renderer": "fastpath",
                                          "times_s": frame.times, **frame.info,
                                          "layers": [f"{out.stem}.{n}.exr" for n in frame.layers],
                                          "units": "radiance W km^-2 sr^-1 at 675/520/460 nm (R/G/B)",
                                          "provenance": provenance()})
    scene.save(s, out.with_suffix(".toml"))
    times = ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in frame.times.items())
    print(f"fastpath {s.name} {w}x{h} on {frame.info['gl']['GL_RENDERER']}: {times}")
    print(f"wrote {out}")
    return 0


def render_out(args, s: scene.Scene) -> Path | None:
    """``render``'s image: ``--out DIR``/RENDERER.exr (and .json, .toml beside it; with ``--sidecar-only`` the
    reference's .json alone), checked before any work. A path ending in .exr (or .json) is the former
    spelling, a file. Without --out the fast path writes under the results root and a reference stays in the
    cache."""
    suffixes = (".exr",) if args.renderer == "fastpath" else (".exr", ".json")
    if not args.out:
        out = results_root() / "render" / s.name / "fastpath.exr" if args.renderer == "fastpath" else None
    elif Path(args.out).suffix.lower() in (".exr", ".json"):
        out = A.out_file("--out", args.out, suffixes)
    else:
        out = A.out_dir("--out", args.out) / f"{args.renderer}.exr"
    if out is not None and args.sidecar_only:
        out = out.with_suffix(".json")
    return out


def run(args) -> int:
    s = resolve(args)
    if args.sidecar_only and args.renderer == "fastpath":
        raise UserError("--sidecar-only: a reference's option (--renderer groundtruth)")
    out = render_out(args, s)
    if args.renderer == "fastpath":
        return render_fastpath(args, s, out)
    from groundtruth.backend import BackendError
    from ..references import ReferenceSettings, reference

    w, h = resolution(args, s)
    settings = ReferenceSettings.of(s.reference, w, h)
    storm = scene.build_storm(s)
    try:
        from groundtruth.backend import resolve_variant
        # one GPU is one worker's: a local pool of processes would each set up the scene on it
        gpu = args.executor == "local" and resolve_variant(settings.variant) == "cuda_ad_rgb"
        with executor_of(args, 1 if gpu else None) as ex:
            ref = reference(storm, settings, scene_ref=args.scene, executor=ex)
    except BackendError as e:
        raise UserError(str(e)) from None
    from groundtruth.reference import rel_std_error
    rse = rel_std_error(ref.mean, ref.variance)
    rse_text = (f"; relative standard error per pixel: median {rse['median']:.3g}, 95th percentile {rse['p95']:.3g}"
                if rse["pixels"] else "")
    print(f"reference {ref.sidecar['key']}: {ref.sidecar['spp']} spp in {ref.sidecar['wall_time_s']:.1f} s "
          f"({ref.sidecar['variant']}){rse_text}, cached at {ref.path}")
    if out is not None:
        from scene.exr import write_exr
        if out.suffix != ".json":  # a .json --out records the reference without its (large) images
            write_exr(out, ref.mean, {"variance": ref.variance}, metadata={"key": ref.sidecar["key"]})
        write_json(out.with_suffix(".json"), {**ref.sidecar, "rel_std_error": rse, "provenance": provenance()})
        scene.save(s, out.with_suffix(".toml"))
        print(f"wrote {out}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    sp.add_argument("--renderer", choices=("fastpath", "groundtruth"), required=True)
    sp.add_argument("--out", metavar="DIR", help="write RENDERER.exr (a reference's with a variance layer), its JSON sidecar "
                                             "and the resolved scene here (default: results/render/NAME for the "
                                             "fast path; a reference stays in the cache)")
    sp.add_argument("--sidecar-only", action="store_true", help="groundtruth: write the sidecar alone, not the images")
    reference_aliases(sp)
    sp.add_argument("--width", type=A.pixels, help="image width (default: the camera's; height keeps the aspect)")
    sp.add_argument("--height", type=A.pixels, help="image height")
    gl_device_option(sp)
    fastpath_aliases(sp)
    sp.add_argument("--extra-layers", action="store_true", help="fastpath: also write the glow and cloud layers alone")
    executor_args(sp)
