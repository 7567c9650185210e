"""``export-mitsuba``: the scene as Mitsuba 3 XML with stock plugins and .vol grids (docs/mitsuba-export.md)."""

from __future__ import annotations

import sys

import scene
from scene.atomic import write_json

from .. import cliargs as A
from ..provenance import provenance
from .common import out_dir, resolution, resolve, results_root, scene_arg, user_errors


def run(args) -> int:
    """The scene as Mitsuba 3 XML with stock plugins and .vol grids; with --measure, also the difference of its
    image to the reference's own scene (measure.json)."""
    from groundtruth.mitsuba_xml import compare_to_reference, export_xml
    s = resolve(args)
    out = out_dir(args, results_root() / "mitsuba-export" / s.name)
    w, h = resolution(args, s)  # checked before the storm is built
    storm = scene.build_storm(s)
    if args.measure:
        from groundtruth.backend import use_variant
        with user_errors():  # no such Mitsuba variant here
            use_variant(args.variant)
        res = compare_to_reference(storm, out, scattering=args.scattering, width=w, height=h, spp=args.spp,
                                   passes=args.passes, seed=args.seed, channel=args.channel)
        write_json(out / "measure.json", {"scene": s.name, "scene_hash": storm.hash, **res,
                                          "provenance": provenance()})
        scene.save(s, out / "scene.toml")
        print(f"image-sum ratio {res['sum_ratio']:.5f} ± {res['sum_ratio_se']:.5f}; wrote {out / 'measure.json'}")
        return 0
    e = export_xml(storm, out, scattering=args.scattering, width=w, height=h, spp=args.spp, seed=args.seed,
                   channel=args.channel)
    scene.save(s, out / "scene.toml")
    for a in e.approximations:
        print(f"approximated: {a}", file=sys.stderr)
    print(f"wrote {e.xml}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    sp.add_argument("--scattering", choices=("single", "multiple"), default="multiple")
    sp.add_argument("--width", type=A.pixels, help="image width (default: the camera's; height keeps the aspect)")
    sp.add_argument("--height", type=A.pixels)
    sp.add_argument("--spp", type=A.spp, default=64, help="samples per pixel written into the file (and of --measure)")
    sp.add_argument("--seed", type=A.seed, default=0)
    sp.add_argument("--channel", type=int, choices=(0, 1, 2),
                    help="a file exact for this channel only (675, 520, 460 nm; render three and stack them)")
    sp.add_argument("--measure", action="store_true",
                    help="render the file and the reference's own scene and write their difference (measure.json)")
    sp.add_argument("--passes", type=A.passes, default=16, help="--measure: passes of each render")
    sp.add_argument("--variant", default="auto", choices=scene.settings.VARIANTS, help="--measure: Mitsuba variant")
    sp.add_argument("--out", help="output directory (default results/mitsuba-export/NAME)")
