"""``refine-reference``: add passes to a merged reference kept with the results (groundtruth.refinement), so a
reference longer than one sitting goes on from what is committed on any machine."""

from __future__ import annotations

import sys

import scene

from .. import cliargs as A
from ..provenance import command_line
from .common import resolution, resolve, results_root, scene_arg, size_options, user_errors


def run(args) -> int:
    from groundtruth.backend import use_variant
    from groundtruth.reference import ReferenceSettings
    from groundtruth.refinement import RefinementError, merged_key, refine
    s = resolve(args)
    w, h = resolution(args, s)
    into = A.out_dir("--into", args.into) if args.into else results_root() / "references"
    settings = ReferenceSettings.of(s.reference, w, h)
    with user_errors():
        use_variant(settings.variant)
    storm = scene.build_storm(s)
    folder = into / merged_key(settings, storm.physical_hash)

    def progress(merged, sidecar):
        e = sidecar["rel_std_error"]
        halves = (f"; halves' z rms {sidecar['halves_z_rms']:.2f}, mad {sidecar['halves_z_mad']:.2f}"
                  if "halves_z_rms" in sidecar else "")
        print(f"\r{merged.passes} passes, {merged.spp} spp: per-pixel rel. std error median {e['median']:.4f}, "
              f"p95 {e['p95']:.4f}{halves}", end="", file=sys.stderr, flush=True)
    with user_errors(RefinementError):
        ref = refine(storm, settings, folder, passes=args.passes_per_run, spp_per_pass=args.spp_per_pass,
                     seconds=args.seconds, progress=progress, command=command_line())
    print(file=sys.stderr)
    scene.save(s, folder / "scene.toml")
    print(f"{ref.sidecar['spp']} spp in {folder}")
    return 0


def add_options(sp) -> None:
    from scene.settings import INTEGRATORS, SAMPLINGS, SCATTERING
    scene_arg(sp)
    size_options(sp)
    A.alias(sp, "--scattering", "reference.scattering", "single or multiple scattering", choices=SCATTERING)
    A.alias(sp, "--integrator", "reference.integrator", "stock volpath or the equiangular estimators",
            choices=INTEGRATORS)
    A.alias(sp, "--sampling", "reference.sampling", "the equiangular estimator", choices=SAMPLINGS)
    A.alias(sp, "--seed", "reference.seed", "base seed (pass p has seed · 1000 + p)", type=A.seed)
    A.alias(sp, "--variant", "reference.variant", "Mitsuba variant", choices=scene.settings.VARIANTS)
    sp.add_argument("--passes-per-run", type=A.integer(1, 1000), default=4, help="passes this run adds, in [1, 1000]")
    sp.add_argument("--spp-per-pass", type=A.spp, default=16, help="samples per pixel of each pass")
    sp.add_argument("--seconds", type=A.number(0.0, 1e7, lo_open=True),
                    help="stop after the pass that ends past this many seconds")
    sp.add_argument("--into", help="folder of merged references (default results/references); the reference "
                                   "is its key's subfolder")
