"""``python -m experiments <verb>``: the testbed's command line.

Library code raises; only this module turns :class:`scene.SceneError` and
:class:`experiments.errors.UserError` into a one-line message and exit code 2.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import tomllib
from contextlib import contextmanager
from pathlib import Path

import numpy as np

import scene

from scene.atomic import write_json
from . import cliargs as A
from .errors import UserError
from .presets import load_scene, preset_names
from .provenance import REPO, provenance



def results_root() -> Path:
    """Where a verb writes by default: ``$TESTBED_RESULTS``, else the repository's ``results/``."""
    return Path(os.environ.get("TESTBED_RESULTS", REPO / "results"))


def out_dir(args, default: Path) -> Path:
    """The verb's output directory: ``--out`` (checked before any work) or ``default``."""
    return A.out_dir("--out", args.out) if args.out else default


def parse_overrides(items: list[str]) -> dict:
    """``key=value`` pairs; values parsed as TOML (numbers, booleans, lists), else taken as strings."""
    out = {}
    for item in items:
        if "=" not in item:
            raise UserError(f"--set {item!r}: expected FIELD=VALUE, e.g. render.epsilon=0.1")
        key, text = item.split("=", 1)
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text
        out[key.strip()] = value
    return out


def resolve(args) -> scene.Scene:
    """The scene of ``args.scene`` with ``--set`` overrides and the fast-path flags folded into its render block
    (so that the TOML written beside a result is the resolved configuration)."""
    s = load_scene(args.scene)
    overrides = parse_overrides(getattr(args, "set", None) or [])
    for flag, field in (("epsilon", "render.epsilon"), ("transmittance", "render.transmittance"), ("lod", "render.lod")):
        value = getattr(args, flag, None)
        if value is not None:
            overrides[field] = {"on": True, "off": False}.get(value, value)
    s = scene.with_overrides(s, overrides) if overrides else s
    preflight(s)
    return s


def preflight(s: scene.Scene) -> None:
    """Refuse, before any work, a cloud grid or glow table that would not fit in memory."""
    from scene.memory import check_cloud, check_table
    if s.cloud.generator == "thundercloud":
        check_cloud(s.cloud.resolution)
    check_table(s.render.table_size, s.render.table_size)


def cmd_scene(args) -> int:
    from .preview import write_preview

    s = resolve(args)
    t0 = time.perf_counter()
    storm = scene.build_storm(s)
    t_build = time.perf_counter() - t0
    out = out_dir(args, results_root() / "scene" / s.name)
    summary = storm.summary()
    print(f"scene {s.name} [{storm.hash}]")
    for k in ("strokes", "segments", "branch_levels", "stroke_length_km", "point_sources", "source_spacing_km",
              "grid", "voxel_km", "metaballs", "metaball_radius_km", "cloud_bounds_km", "image"):
        v = summary[k]
        if isinstance(v, float):
            v = f"{v:.4g}"
        print(f"  {k:20s} {v}")
    t0 = time.perf_counter()
    preview = write_preview(storm, out / "preview.png", width=args.preview_width)
    t_preview = time.perf_counter() - t0
    scene.save(s, out / "scene.toml")
    write_json(out / "summary.json", {
        "summary": summary,
        "timing_s": {"build": t_build, "preview": t_preview},
        "provenance": provenance(),
    })
    print(f"  build {t_build:.2f} s, preview {t_preview:.2f} s")
    print(f"wrote {preview}")
    return 0


def _resolution(args, s: scene.Scene) -> tuple[int, int]:
    """The verb's image size (``--width``/``--height``, the aspect kept), refused when it would not fit."""
    from scene.memory import check_frame
    w = args.width or s.camera.width
    h = args.height or (s.camera.height if not args.width else max(1, round(w * s.camera.height / s.camera.width)))
    if h > scene.spec.MAX_PIXELS:
        raise UserError(f"--width {w}: the camera's aspect makes the height {h}, above {scene.spec.MAX_PIXELS}")
    check_frame(w, h, field="--width" if args.width else "camera.width")
    return w, h


def render_fastpath(args, s: scene.Scene, out: Path) -> int:
    from fastpath.context import GLContextError
    from fastpath.renderer import FastRenderer
    from scene.exr import write_exr

    w, h = _resolution(args, s)
    if args.glow == "sun2005":
        from fastpath.glow_sun import check_haze_g
        from scene.optics import air_optics
        if (air_optics(s.air).sigma_s_haze > 0).any():
            check_haze_g(s.air.haze_g)
    if args.multiple_scattering != "none":  # the air's higher orders reach past the paper's T
        from fastpath.multiple_scattering import ms_truncation
        s = scene.with_overrides(s, {"render.truncation": ms_truncation(s.render.truncation)})
    storm = scene.build_storm(s)
    try:
        renderer = FastRenderer(device=args.gl_device)
    except GLContextError as e:
        raise UserError(str(e)) from None
    ms = {}
    if args.multiple_scattering != "none":
        from fastpath.multiple_scattering import ms_model
        ms = ms_model(args.multiple_scattering)
    frame = renderer.render(storm, w, h, spacing=args.table_spacing, glow_model=args.glow,
                            extra_layers=args.extra_layers, **ms)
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


def executor_args(sp) -> None:
    """The executor options of a verb whose units of work are tasks (:mod:`experiments.executors`)."""
    sp.add_argument("--executor", choices=("local", "ray"), default="local",
                    help="local: a process pool on this machine (default); ray: an existing Ray cluster "
                         "(pip install '.[ray]')")
    sp.add_argument("--address", help="--executor ray: the cluster's address (auto, ray://HOST:10001) or 'local' "
                                      "for an in-process instance")
    sp.add_argument("--workers", type=A.workers, help="local: processes (default: the machine's cores); ray local: CPUs")


@contextmanager
def executor_of(args, default_workers: int | None = None):
    """The verb's executor (closed on exit); ``default_workers`` replaces the cores when --workers is not given."""
    from .executors import make_executor
    with user_errors(ValueError, RuntimeError):
        ex = make_executor(args.executor, args.address, args.workers or default_workers)
    try:
        yield ex
    finally:
        ex.close()


def cmd_render(args) -> int:
    s = resolve(args)
    if args.renderer == "fastpath":
        out = (A.out_file("--out", args.out, (".exr",)) if args.out
               else results_root() / "render" / s.name / "fastpath.exr")
        return render_fastpath(args, s, out)
    out = A.out_file("--out", args.out, (".exr", ".json")) if args.out else None
    from groundtruth.backend import BackendError
    from groundtruth.reference import ReferenceSettings, reference

    w, h = _resolution(args, s)
    try:
        settings = ReferenceSettings(scattering=args.scattering, spp=args.spp or s.render.spp,
                                     passes=args.passes, seed=s.render.seed if args.seed is None else args.seed,
                                     width=w, height=h, variant=args.variant, integrator=args.integrator,
                                     sampling=args.sampling)
    except ValueError as e:
        raise UserError(str(e)) from None
    storm = scene.build_storm(s)
    try:
        from groundtruth.backend import resolve_variant
        # one GPU is one worker's: a local pool of processes would each set up the scene on it
        gpu = args.executor == "local" and resolve_variant(args.variant) == "cuda_ad_rgb"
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
        print(f"wrote {out}")
    return 0


def cmd_noise(args) -> int:
    from .noise import run
    s = resolve(args)
    w, h = _resolution(args, s)
    out = out_dir(args, results_root() / "groundtruth-noise" / s.name)
    run(s, args.spp, args.ref_spp, w, h, args.scattering, out, passes=args.passes, integrator=args.integrator,
        ref_integrator=args.ref_integrator)
    print(f"wrote {out / 'noise.json'}")
    return 0


def cmd_bench(args) -> int:
    from fastpath.context import GLContextError

    from .bench import run
    s = resolve(args)
    out = out_dir(args, results_root() / "bench" / s.name)
    if args.equal_error:
        from .equal_error import run as run_equal
        w = args.width
        h = round(w * s.camera.height / s.camera.width)
        probe = {"equiangular": {"single": args.probe_spp[0], "multiple": args.probe_spp[1]},
                 "volpath": {"single": args.probe_spp[2], "multiple": args.probe_spp[3]}}
        with user_errors(ValueError):  # ReferenceSettings: spp and passes
            run_equal(s, out, w, h, args.ref_spp, probe, args.probe_passes, args.scattering, args.render_reference,
                      args.scene)
        print(f"wrote {out / 'equal-error.json'}")
        return 0
    try:
        run(s, out, args.sources, repeats=args.repeats, device=args.gl_device, frame_kernels=args.frame_kernels,
            frame_repeats=args.frame_repeats, scaling=args.scaling)
    except GLContextError as e:
        raise UserError(str(e)) from None
    print(f"wrote {out / 'bench.json'}")
    return 0


def cmd_glow_study(args) -> int:
    from .glow_study import run
    s = resolve(args)
    out = out_dir(args, results_root() / "glow-study" / s.name)
    res = run(s, out, args.width)
    for r in res["table"]:
        print(f"  {r['spacing']:9s} {r['size']:4d}²  max rel. error {r['max_rel_error']:.2e}  "
              f"mean {r['mean_rel_error']:.2e}  precompute {r['precompute_s'] * 1e3:.0f} ms")
    for r in res["sun2005"]:
        print(f"  sun2005 n_xi = {r['n_xi']:4d}{' (default)' if r['default'] else ''}  vs uncut: max rel. error "
              f"{r['max_rel_error_vs_uncut']:.2e}  mean {r['mean_rel_error_vs_uncut']:.2e}")
    for r in res["truncation"]:
        print(f"  T = {r['T_km']:5.1f} km keeps {np.round(r['kept_fraction'], 3).tolist()} of the uncut glow")
    print(f"  T = {res['T_keeping_99_percent_km']:.3g} km keeps 99 % (the scene's T is {s.render.truncation:g} km)")
    print(f"wrote {out / 'study.json'}")
    return 0


@contextmanager
def user_errors(*extra: type):
    """Turn the library's input errors into :class:`UserError` (one line, exit 2): a missing GL context or
    Mitsuba backend, a reference not in the cache (with the command that makes it), and ``extra``."""
    from fastpath.context import GLContextError
    from groundtruth.backend import BackendError
    from groundtruth.reference import MissingReference
    try:
        yield
    except MissingReference as e:
        raise UserError(f"{e} (or pass --render-reference)") from None
    except (GLContextError, BackendError, *extra) as e:
        raise UserError(str(e)) from None


def cmd_cloud_study(args) -> int:
    from .cloud_study import run
    s = resolve(args)
    w, h = _resolution(args, s)
    out = out_dir(args, results_root() / "cloud-study" / s.name)
    with user_errors():
        run(s, out, w, h, args.ref_spp, args.ref_passes, args.render_reference, args.scene, force=args.force,
            device=args.gl_device)
    print(f"wrote {out / 'cloud-study.json'}")
    return 0


def cmd_compare(args) -> int:
    from .compare import run
    s = resolve(args)
    w, h = _resolution(args, s)
    out = out_dir(args, results_root() / "compare" / s.name)
    spp = {"single": args.spp_single, "multiple": args.spp_multiple}
    with user_errors(ValueError):  # ReferenceSettings: spp and passes
        with executor_of(args) as ex:
            run(s, out, w, h, args.scattering, spp, args.passes, args.render_reference, args.scene,
                device=args.gl_device, executor=ex)
    print(f"wrote {out / 'compare.json'}")
    return 0


def cmd_executor_bench(args) -> int:
    from .executor_bench import run
    s = resolve(args)
    out = out_dir(args, results_root() / "executors" / s.name)
    with user_errors(ValueError, RuntimeError, ImportError):
        res = run(s, out, args.workers, args.ref_spp, args.ref_passes, args.width, args.values, args.sweep_ref_spp,
                  args.scene)
    for r in res["rows"]:
        print(f"{r['workers']} worker(s): reference ×{r['reference_speedup']:.2f}, sweep ×{r['sweep_speedup']:.2f}")
    print(f"wrote {out / 'executor-bench.json'}")
    return 0


def cmd_ms_study(args) -> int:
    from .ms_study import run
    s = resolve(args)
    w, h = _resolution(args, s)
    out = out_dir(args, results_root() / "ms-study" / s.name)
    with user_errors(ValueError):
        run(s, out, w, h, args.spp_multiple, args.spp_single, args.integrator, args.render_reference, args.scene,
            args.grid, args.timing_width, args.repeats, args.force, device=args.gl_device, glow_grid=args.glow_grid,
            sampling=args.sampling)
    print(f"wrote {out / 'study.json'}")
    return 0


def cmd_ms_summary(args) -> int:
    from .ms_summary import run
    root = results_root() / "ms-study"
    out = A.out_file("--out", args.out, (".json",)) if args.out else root / "summary.json"
    with user_errors(ValueError, FileNotFoundError):
        res = run(root, args.studies, out)
    print(f"chosen cloud octaves {res['chosen']['octaves']}; wrote {out}")
    return 0


def cmd_animate(args) -> int:
    from .animate import run
    s = resolve(args)
    out = out_dir(args, results_root() / "animate" / s.name)
    with user_errors(ValueError):  # a scene without a camera path, tolerances out of range
        imp = None
        if args.c_dist is not None or args.c_ang is not None:
            from fastpath.impostors import ImpostorSettings
            r = s.render  # the flags are aliases of render.c_dist and render.c_ang_deg
            imp = ImpostorSettings(c_dist=r.c_dist if args.c_dist is None else args.c_dist,
                                   c_ang=r.c_ang_deg if args.c_ang is None else args.c_ang)
        if imp is not None and args.executor != "local":
            raise ValueError("--c-dist/--c-ang: frames with impostors depend on the frames before them and are "
                             "rendered in this process; leave --executor out")
        with executor_of(args) as ex:
            res = run(s, out, frames=args.frames, force=args.force, device=args.gl_device, width=args.width,
                      height=args.height, impostors=imp, executor=None if imp is not None else ex)
    print(f"{res['n_frames']} frames, {res['total_render_s']:.1f} s of rendering; wrote {out / 'frames.json'}")
    return 0


def cmd_impostors(args) -> int:
    from .impostors import run
    s = resolve(args)
    w = args.width or s.camera.width
    h = args.height or round(w * s.camera.height / s.camera.width)
    out = out_dir(args, results_root() / "impostors" / s.name)
    with user_errors(ValueError):  # tolerances out of range, a scene without a camera path
        c_dist = args.c_dist or [s.render.c_dist]  # the flags are aliases of render.c_dist and render.c_ang_deg
        c_ang = args.c_ang or [s.render.c_ang_deg]
        res = run(s, out, w, h, c_dist, c_ang, args.crossfade, frames=args.frames, force=args.force,
                  device=args.gl_device)
    for row in res["points"]:
        print(f"C_dist {row['c_dist']:g} C_ang {row['c_ang']:g} crossfade {row['crossfade_frames']}: "
              f"×{row['speedup']:.2f}, rel MSE {row['rel_mse_mean']:.2e}, popping {row['popping_mean']:.2e}")
    print(f"wrote {out / 'impostors.json'}")
    return 0


def cmd_sweep(args) -> int:
    from .sweep import run
    s = resolve(args)
    w, h = _resolution(args, s)
    out = out_dir(args, results_root() / "sweep" / s.name / args.param)
    with user_errors(ValueError):  # an unknown or not-yet-sweepable parameter, a value out of range
        with executor_of(args) as ex:
            run(s, args.param, args.values, out, w, h, args.ref_spp, args.ref_passes, args.render_reference,
                args.scene, force=args.force, device=args.gl_device, executor=ex)
    print(f"wrote {out / 'sweep.json'}")
    return 0


def cmd_store_references(args) -> int:
    from .regression import CASES, store
    unknown = sorted(set(args.cases) - {c.name for c in CASES})
    if unknown:
        raise UserError(f"store-references {unknown[0]}: not a case; the cases are {', '.join(c.name for c in CASES)}")
    for case in CASES:
        if args.cases and case.name not in args.cases:
            continue
        print(f"{case.name}: stored {store(case, render=True)}")
    return 0


def cmd_figures(args) -> int:
    from .figures import run
    spp = {"single": args.spp_single, "multiple": args.spp_multiple}
    out = out_dir(args, results_root() / "figures")
    with user_errors(ValueError):  # an unknown figure, bad spp
        with executor_of(args) as ex:
            res = run(args.which, out, args.width, spp,
                      args.render_reference, repeats=args.repeats, force=args.force, device=args.gl_device,
                      timing_width=args.timing_width, flight_width=args.flight_width, executor=ex)
    for fig, r in res.items():
        for row in r["table"]:
            print(f"{fig}: {row['quantity']}: paper {row['paper']}, ours {row['ours']}")
    print(f"wrote {', '.join(str(out / f / 'figure.json') for f in res)}")
    return 0


def cmd_report(args) -> int:
    from .report import run
    out = run(A.in_dir("--results", args.results) if args.results else results_root())
    print(f"report: {out}")
    return 0


def default_steps() -> list[list[str]]:
    """The default job's verbs, each run through the parser so that their options keep their defaults in one
    place."""
    return [["scene", "fig5"], ["render", "fig5", "--renderer", "fastpath"],
            # its own directory, redone every time (force): the default job always renders what it reports
            ["figures", "fig5", "--out", str(results_root() / "default" / "figures"), "--width", "90",
             "--spp-single", "1024", "--spp-multiple", "16", "--render-reference", "--force"],
            ["report"]]


def cmd_default(args) -> int:
    """The README's main job (minutes on 2 cores): the Fig. 5 scene's preview and fast-path frame, the Fig. 5
    figure at 90×60 beside its Mitsuba references (rendered if missing) into results/default/figures/, and
    the report."""
    for argv in default_steps():
        sub = build_parser().parse_args(argv)
        rc = sub.func(sub)
        if rc:
            return rc
    return 0


def cmd_list(args) -> int:
    for name in preset_names():
        print(name)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = A.Parser(prog="python -m experiments", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="verb", required=True)

    def scene_arg(sp):
        sp.add_argument("scene", help=f"a preset ({', '.join(preset_names())}) or a .toml path")
        sp.add_argument("--set", action="append", metavar="FIELD=VALUE",
                        help="override a scene field, e.g. --set render.epsilon=0.1 (repeatable)")

    sp = sub.add_parser("scene", help="print a scene's summary and write a preview of its strokes and cloud")
    scene_arg(sp)
    sp.add_argument("--out", help="output directory (default results/scene/NAME)")
    sp.add_argument("--preview-width", type=A.pixels, default=240, help="width of the preview's camera panel rays")
    sp.set_defaults(func=cmd_scene)

    sp = sub.add_parser("render", help="render a scene with one renderer")
    scene_arg(sp)
    sp.add_argument("--renderer", choices=("fastpath", "groundtruth"), required=True)
    sp.add_argument("--out", help="write the image (EXR, with a variance layer) and a JSON sidecar here (a .json path: the sidecar only)")
    sp.add_argument("--scattering", choices=("single", "multiple"), default="single",
                    help="groundtruth: single (volpath max_depth 2) or multiple scattering")
    sp.add_argument("--spp", type=A.spp, help="groundtruth: total samples per pixel (default: the scene's render.spp)")
    sp.add_argument("--passes", type=A.passes, default=4, help="groundtruth: independent resumable passes")
    sp.add_argument("--seed", type=A.seed, help="groundtruth: base seed (default: the scene's render.seed)")
    sp.add_argument("--width", type=A.pixels, help="image width (default: the camera's; height keeps the aspect)")
    sp.add_argument("--height", type=A.pixels, help="image height")
    sp.add_argument("--variant", default="auto", help="groundtruth: auto, cuda_ad_rgb, llvm_ad_rgb, scalar_rgb")
    sp.add_argument("--integrator", default="volpath", choices=("volpath", "equiangular"),
                    help="groundtruth: Mitsuba's stock volpath, or equiangular sampling toward the point lights")
    sp.add_argument("--sampling", default="product", choices=("product", "directed", "hybrid", "kulla"),
                    help="groundtruth equiangular: the product sampler (default), directed, the hybrid with light tracing, or the first estimator")
    sp.add_argument("--gl-device", default="auto", choices=("auto", "gpu", "cpu"),
                    help="fastpath: EGL device (auto: NVIDIA if present, else llvmpipe)")
    sp.add_argument("--table-spacing", default="auto", choices=("auto", "uniform", "quadratic", "geometric"),
                    help="fastpath: node spacing of the glow table (auto: the paper's uniform, geometric where the "
                         "window is optically thick, fastpath.glow_table.resolve_spacing)")
    sp.add_argument("--epsilon", type=A.number(0, 1e12), help="fastpath: tolerance ε of Eq. 12 (default: the scene's render.epsilon)")
    sp.add_argument("--transmittance", choices=("splat", "raymarch"),
                    help="fastpath: light-to-metaball transmittance kernel (default: the scene's)")
    sp.add_argument("--lod", choices=("on", "off"), help="fastpath: the octree level of detail (default: the scene's)")
    sp.add_argument("--extra-layers", action="store_true", help="fastpath: also write the glow and cloud layers alone")
    sp.add_argument("--glow", default="table", choices=("table", "sun2005"),
                    help="fastpath: the paper's truncated table, or the density-independent whole-ray table")
    from fastpath.multiple_scattering import MS_MODELS
    sp.add_argument("--multiple-scattering", default="none", choices=("none",) + MS_MODELS,
                    help="fastpath: the paper's single scattering, or an approximation of multiple scattering "
                         "(beyond the paper; fastpath.multiple_scattering.ms_model): 'octaves' in the cloud and "
                         "the glow; 'transport', octaves in the cloud and the point source's radiative "
                         "transfer in the air; 'diffusion', transport and the light the cloud sends into the air "
                         "(the cloud's diffusion); 'diffusion-cloud', that and the cloud's look from the diffusion; "
                         "each raises the glow table's T to at least 15 km)")
    executor_args(sp)
    sp.set_defaults(func=cmd_render)

    sp = sub.add_parser("noise", help="relative RMSE and time of the Mitsuba reference against spp")
    scene_arg(sp)
    sp.add_argument("--spp", type=A.spp, nargs="+", default=[16, 64, 256])
    sp.add_argument("--ref-spp", type=A.spp, default=1024, help="spp of the independent comparison render")
    sp.add_argument("--passes", type=A.passes, default=4, help="passes of the comparison render")
    sp.add_argument("--scattering", nargs="+", choices=("single", "multiple"), default=["single", "multiple"])
    sp.add_argument("--width", type=A.pixels, default=180)
    sp.add_argument("--height", type=A.pixels)
    sp.add_argument("--integrator", default="volpath", choices=("volpath", "equiangular"))
    sp.add_argument("--ref-integrator", choices=("volpath", "equiangular"),
                    help="integrator of the comparison render (default: the same)")
    sp.add_argument("--out", help="output directory (default results/groundtruth-noise/NAME)")
    sp.set_defaults(func=cmd_noise)

    sp = sub.add_parser("bench", help="time the fast path's stages (medians) and write JSON")
    sp.add_argument("scene", nargs="?", default="fig5")
    sp.add_argument("--set", action="append", metavar="FIELD=VALUE")
    sp.add_argument("--sources", type=A.sources, nargs="+", default=[50, 500], help="point-source counts for the glow")
    sp.add_argument("--repeats", type=A.repeats, default=5)
    sp.add_argument("--frame-kernels", nargs="*", default=["raymarch", "splat"], choices=("raymarch", "splat"),
                    help="transmittance kernels of the whole-frame benchmark (none: skip it)")
    sp.add_argument("--frame-repeats", type=A.repeats, default=3, help="frames per kernel with LOD (a third without)")
    sp.add_argument("--scaling", action="store_true",
                    help="also time frames against the number of metaballs and of point sources")
    sp.add_argument("--gl-device", default="auto", choices=("auto", "gpu", "cpu"))
    sp.add_argument("--out", help="output directory (default results/bench/NAME)")
    sp.add_argument("--equal-error", action="store_true",
                    help="instead: Mitsuba's time to the fast path's error and to 1%% RMSE (equal-error.json)")
    sp.add_argument("--width", type=A.pixels, default=180, help="--equal-error: image width")
    sp.add_argument("--ref-spp", type=A.spp, default=1024, help="--equal-error: single-scattering reference spp")
    sp.add_argument("--probe-spp", type=A.spp, nargs=4, default=[64, 16, 64, 16],
                    metavar=("EQ_SINGLE", "EQ_MULTIPLE", "VOLPATH_SINGLE", "VOLPATH_MULTIPLE"),
                    help="--equal-error: spp of each probe")
    sp.add_argument("--probe-passes", type=A.passes, default=4, help="--equal-error: passes per probe")
    sp.add_argument("--scattering", nargs="+", default=["single", "multiple"], choices=("single", "multiple"))
    sp.add_argument("--render-reference", action="store_true", help="--equal-error: render missing references")
    sp.set_defaults(func=cmd_bench)

    sp = sub.add_parser("glow-study", help="glow table accuracy vs size/spacing and what the truncation T keeps")
    scene_arg(sp)
    sp.add_argument("--width", type=A.pixels, default=120, help="image width of the comparison")
    sp.add_argument("--out", help="output directory (default results/glow-study/NAME)")
    sp.set_defaults(func=cmd_glow_study)

    sp = sub.add_parser("cloud-study", help="the fast path's clouds (kernels, LOD, diagnostics) against the reference")
    scene_arg(sp)
    sp.add_argument("--width", type=A.pixels, default=180)
    sp.add_argument("--height", type=A.pixels)
    sp.add_argument("--ref-spp", type=A.spp, default=1024, help="spp of the equiangular single-scattering reference")
    sp.add_argument("--ref-passes", type=A.passes, default=16)
    sp.add_argument("--render-reference", action="store_true", help="render the reference if it is not cached")
    sp.add_argument("--force", action="store_true", help="redo rows that are already written")
    sp.add_argument("--gl-device", default="auto", choices=("auto", "gpu", "cpu"))
    sp.add_argument("--out", help="output directory (default results/cloud-study/NAME)")
    sp.set_defaults(func=cmd_cloud_study)

    sp = sub.add_parser("compare", help="the fast path against the Mitsuba reference (single and multiple scattering)")
    scene_arg(sp)
    sp.add_argument("--width", type=A.pixels, default=180)
    sp.add_argument("--height", type=A.pixels)
    sp.add_argument("--scattering", nargs="+", choices=("single", "multiple"), default=["single", "multiple"])
    sp.add_argument("--spp-single", type=A.spp, default=1024, help="spp of the single-scattering reference (equiangular)")
    sp.add_argument("--spp-multiple", type=A.spp, default=64, help="spp of the multiple-scattering reference (volpath)")
    sp.add_argument("--passes", type=A.passes, default=16, help="reference passes (a divisor of both spp)")
    sp.add_argument("--render-reference", action="store_true", help="render a reference that is not cached")
    sp.add_argument("--gl-device", default="auto", choices=("auto", "gpu", "cpu"))
    sp.add_argument("--out", help="output directory (default results/compare/NAME)")
    executor_args(sp)
    sp.set_defaults(func=cmd_compare)

    sp = sub.add_parser("executor-bench", help="speed-up of a reference render and an ε sweep with 1 vs N local "
                                               "Ray workers (pip install '.[ray]')")
    scene_arg(sp)
    sp.add_argument("--workers", type=A.workers, nargs="+", default=[1, 2])
    sp.add_argument("--width", type=A.pixels, default=180)
    sp.add_argument("--ref-spp", type=A.spp, default=64)
    sp.add_argument("--ref-passes", type=A.passes, default=8)
    sp.add_argument("--values", type=A.number(0, 1e12), nargs="+", default=[0.0, 0.2, 1.0, 5.0], help="the sweep's ε values")
    sp.add_argument("--sweep-ref-spp", type=A.spp, default=1024, help="spp of the sweep's (cached) reference")
    sp.add_argument("--out", help="output directory (default results/executors/NAME)")
    sp.set_defaults(func=cmd_executor_bench)

    sp = sub.add_parser("ms-study", help="the fast path's multiple-scattering models (octaves, transport, "
                                        "diffusion) against the multiple-scattering reference")
    scene_arg(sp)
    sp.add_argument("--width", type=A.pixels, default=64)
    sp.add_argument("--height", type=A.pixels)
    sp.add_argument("--spp-multiple", type=A.spp, default=256, help="spp of the multiple-scattering reference")
    sp.add_argument("--spp-single", type=A.spp, default=1024, help="spp of the single-scattering reference")
    sp.add_argument("--integrator", choices=("volpath", "equiangular"), default="equiangular",
                    help="the multiple-scattering reference's integrator")
    sp.add_argument("--sampling", choices=("product", "directed", "hybrid"), default="product",
                    help="the equiangular multiple-scattering reference's estimator (hybrid: light tracing "
                         "through the cloud, groundtruth.light_tracing)")
    sp.add_argument("--grid", action="store_true", help="also every octave setting of the grid (N, a, b, c)")
    sp.add_argument("--glow-grid", action="store_true", help="also the octave sum on the air's glow, over its grid")
    sp.add_argument("--timing-width", type=A.pixels, default=720, help="width of the timed frames")
    sp.add_argument("--repeats", type=A.repeats, default=3)
    sp.add_argument("--render-reference", action="store_true", help="render a reference that is not cached")
    sp.add_argument("--force", action="store_true", help="redo a finished study")
    sp.add_argument("--gl-device", default="auto", choices=("auto", "gpu", "cpu"))
    sp.add_argument("--out", help="output directory (default results/ms-study/NAME)")
    sp.set_defaults(func=cmd_ms_study)

    sp = sub.add_parser("ms-summary", help="the cloud's octave setting with the lowest mean relative error over "
                                          "finished ms-study grids (results/ms-study/summary.json)")
    from .ms_summary import STUDIES
    sp.add_argument("--studies", nargs="+", default=list(STUDIES), help="ms-study folders under results/ms-study")
    sp.add_argument("--out", help="output JSON (default results/ms-study/summary.json)")
    sp.set_defaults(func=cmd_ms_summary)

    sp = sub.add_parser("animate", help="fast-path frames along the scene's camera path ([animation] key frames)")
    scene_arg(sp)
    sp.add_argument("--frames", type=A.frames, help="number of frames (default: the scene's animation.frames)")
    sp.add_argument("--width", type=A.pixels, help="frame width (default: the camera's)")
    sp.add_argument("--height", type=A.pixels, help="frame height")
    sp.add_argument("--force", action="store_true", help="render again the frames already written")
    sp.add_argument("--c-dist", type=A.number(0, 1, lo_open=True, hi_open=True),
                    help="draw with impostors: Eq. 13 tolerance in (0, 1) (paper 0.1; alone, --c-ang is the scene's "
                         "render.c_ang_deg)")
    sp.add_argument("--c-ang", type=A.number(0, 180),
                    help="draw with impostors: angular tolerance, degrees (paper 5; alone, --c-dist is the scene's "
                         "render.c_dist)")
    sp.add_argument("--gl-device", default="auto", choices=("auto", "gpu", "cpu"))
    sp.add_argument("--out", help="output directory (default results/animate/NAME)")
    executor_args(sp)
    sp.set_defaults(func=cmd_animate)

    sp = sub.add_parser("impostors", help="the camera path with and without hierarchical impostors (§4.3): time, "
                        "error, popping, over C_dist × C_ang × crossfade")
    scene_arg(sp)
    sp.add_argument("--c-dist", type=A.number(0, 1, lo_open=True, hi_open=True), nargs="+",
                    help="Eq. 13 tolerances, in (0, 1) (default: the scene's render.c_dist)")
    sp.add_argument("--c-ang", type=A.number(0, 180), nargs="+",
                    help="angular tolerances, degrees (default: the scene's render.c_ang_deg)")
    sp.add_argument("--crossfade", type=A.integer(0, 1000), nargs="+", default=[0], help="crossfade lengths, frames (0: none)")
    sp.add_argument("--frames", type=A.frames, help="number of frames (default: the scene's animation.frames)")
    sp.add_argument("--width", type=A.pixels, help="frame width (default: the camera's)")
    sp.add_argument("--height", type=A.pixels)
    sp.add_argument("--force", action="store_true", help="redo points already written")
    sp.add_argument("--gl-device", default="auto", choices=("auto", "gpu", "cpu"))
    sp.add_argument("--out", help="output directory (default results/impostors/NAME)")
    sp.set_defaults(func=cmd_impostors)

    sp = sub.add_parser("sweep", help="fast-path error and time over one render parameter, against one reference")
    scene_arg(sp)
    sp.add_argument("--param", required=True, help="epsilon, table_size or truncation")
    sp.add_argument("--values", nargs="+", required=True, type=A.number(-1e12, 1e12), help="the parameter's values")
    sp.add_argument("--width", type=A.pixels, default=180)
    sp.add_argument("--height", type=A.pixels)
    sp.add_argument("--ref-spp", type=A.spp, default=1024)
    sp.add_argument("--ref-passes", type=A.passes, default=16)
    sp.add_argument("--render-reference", action="store_true", help="render the reference if it is not cached")
    sp.add_argument("--force", action="store_true", help="redo values already written")
    sp.add_argument("--gl-device", default="auto", choices=("auto", "gpu", "cpu"))
    sp.add_argument("--out", help="output directory (default results/sweep/NAME/PARAM)")
    executor_args(sp)
    sp.set_defaults(func=cmd_sweep)

    sp = sub.add_parser("store-references",
                        help="render (or take from the cache) the references of the error-regression tests into tests/references")
    sp.add_argument("cases", nargs="*", help="case names (default: all of experiments.regression.CASES)")
    sp.set_defaults(func=cmd_store_references)

    sp = sub.add_parser("figures", help="the paper's figures (Fig. 5, 6, 7, the §4.3 fly-through) beside Mitsuba")
    sp.add_argument("which", nargs="*", default=["all"], help="fig5 fig6 fig7 impostors, or all (default)")
    sp.add_argument("--width", type=A.pixels, default=180, help="width of the image panels (the fig5 timing is 720×480)")
    sp.add_argument("--spp-single", type=A.spp, default=1024, help="equiangular single-scattering reference spp")
    sp.add_argument("--spp-multiple", type=A.spp, default=64, help="volpath multiple-scattering reference spp")
    sp.add_argument("--render-reference", action="store_true", help="render references that are not cached")
    sp.add_argument("--repeats", type=A.repeats, default=3, help="warm frames per fig5 timing (median)")
    sp.add_argument("--timing-width", type=A.pixels, default=720, help="width of the fig5 LOD timing (paper: 720)")
    sp.add_argument("--flight-width", type=A.pixels, default=360, help="width of the fig7 flight simulation's frames")
    sp.add_argument("--force", action="store_true", help="redo rows already written")
    sp.add_argument("--gl-device", default="auto", choices=("auto", "gpu", "cpu"))
    sp.add_argument("--out", help="output directory (default results/figures)")
    executor_args(sp)
    sp.set_defaults(func=cmd_figures)

    sp = sub.add_parser("report", help="one static HTML page over results/ (results/index.html)")
    sp.add_argument("--results", help="the results directory (default results/)")
    sp.set_defaults(func=cmd_report)

    sp = sub.add_parser("default", help="the default experiment (the README's main job)")
    sp.set_defaults(func=cmd_default)

    sp = sub.add_parser("list", help="list the preset scenes")
    sp.set_defaults(func=cmd_list)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (scene.SceneError, UserError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
