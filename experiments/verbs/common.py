"""What the verbs share: the runtime's roots, the scene a verb resolves from its arguments (flags are aliases
of scene fields), its output folder, its executor, and the errors it turns into one line."""

from __future__ import annotations

from contextlib import contextmanager, nullcontext
import os
import signal
from pathlib import Path
import tomllib

import scene

from .. import cliargs as A
from ..errors import UserError
from ..presets import load_scene, preset_names


ROOTS = (("--cache", "TESTBED_CACHE", "cache/", "cached references and precomputed tables"),
         ("--results", "TESTBED_RESULTS", "results/", "where the verbs write by default"),
         ("--references", "TESTBED_REFERENCES", "tests/references/", "the stored regression references"))
"""The runtime's roots: (flag, environment variable, default in the working directory, what)."""


def results_root() -> Path:
    """Where a verb writes by default: ``$TESTBED_RESULTS``, else ``results/`` in the working directory."""
    return Path(os.environ.get("TESTBED_RESULTS") or Path.cwd() / "results")


def out_dir(args, default: Path) -> Path:
    """The verb's output directory: ``--out`` (checked before any work) or ``default``."""
    return A.out_dir("--out", args.out) if args.out else default


def parse_overrides(items: list[str]) -> dict:
    """``key=value`` pairs; values parsed as TOML (numbers, booleans, lists), else taken as strings."""
    out = {}
    for item in items:
        if "=" not in item:
            raise UserError(f"--set {item!r}: expected FIELD=VALUE, e.g. fastpath.epsilon=0.1")
        key, text = item.split("=", 1)
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text
        out[key.strip()] = value
    return out


def resolve(args) -> scene.Scene:
    """The scene of ``args.scene`` with ``--set`` overrides and the flags that alias scene fields folded in
    (:func:`experiments.cliargs.alias`), so that the TOML written beside a result is the resolved
    configuration; with ``--frame``, that frame of its animation as a still (:func:`scene.flashes.still_scene`)."""
    s = load_scene(args.scene)
    overrides, fragments = alias_overrides(args)
    for name in fragments:
        s = scene.with_fragment(s, name)
    s = scene.with_overrides(s, overrides) if overrides else s
    if getattr(args, "frame", None) is not None:  # a frame of the animation as a still (compare --frame)
        from scene.flashes import still_scene
        s = still_scene(s, args.frame)
    preflight(s)
    return s


def alias_overrides(args) -> tuple[dict, list[str]]:
    """The scene overrides of ``--set`` and of the flags given that alias scene fields
    (:func:`experiments.cliargs.alias`), and the fragments the flags name: ({field: value}, [fragment])."""
    overrides = parse_overrides(getattr(args, "set", None) or [])
    fragments = []
    for dest, field in (getattr(args, A.FIELD_ALIASES, None) or {}).items():
        value = getattr(args, dest, None)
        if value is None:
            continue
        if field.startswith("fragment:"):
            if value != "none":
                fragments.append(field.split(":", 1)[1].format(value))
        else:
            overrides[field] = {"on": True, "off": False}.get(value, value)
    return overrides, fragments


def preflight(s: scene.Scene) -> None:
    """Refuse, before any work, a cloud grid or glow table that would not fit in memory."""
    from scene.memory import check_cloud, check_table
    if s.cloud.generator == "thundercloud":
        check_cloud(s.cloud.resolution)
    check_table(s.fastpath.table_size, s.fastpath.table_size)


def resolution(args, s: scene.Scene) -> tuple[int, int]:
    """The verb's image size (``--width``/``--height``, the aspect kept), refused when it would not fit."""
    from scene.memory import check_frame
    w = args.width or s.camera.width
    h = args.height or (s.camera.height if not args.width else max(1, round(w * s.camera.height / s.camera.width)))
    if h > scene.spec.MAX_PIXELS:
        raise UserError(f"--width {w}: the camera's aspect makes the height {h}, above {scene.spec.MAX_PIXELS}")
    check_frame(w, h, field="--width" if args.width else "camera.width")
    return w, h


def executor_args(sp) -> None:
    """The executor options of a verb whose units of work are tasks (:mod:`experiments.executors`)."""
    sp.add_argument("--executor", choices=("local", "ray"), default="local",
                    help="local: a process pool on this machine (default); ray: an existing Ray cluster "
                         "(pip install '.[ray]')")
    sp.add_argument("--address", help="--executor ray: the cluster's address (auto, ray://HOST:10001) or 'local' "
                                      "for an in-process instance")
    sp.add_argument("--workers", type=A.workers, help="local: processes (default: the machine's cores); ray local: CPUs")


class Terminated(KeyboardInterrupt):
    """SIGTERM while a verb's process pool runs, raised in the main thread as an interrupt so that the pool's
    workers are ended (:func:`executor_of`) before the process exits with 143 (:func:`experiments.cli.main`)."""


def _raise_terminated(signum, frame):
    raise Terminated()


@contextmanager
def _sigterm_interrupts():
    """SIGTERM raises :class:`Terminated` inside the block (in the main thread; elsewhere it is left as it
    is), and is restored after. Only around a pool: Python runs the handler between bytecodes, so a process
    busy in one long Dr.Jit or GL call would otherwise answer SIGTERM only when that call returns."""
    try:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)


@contextmanager
def executor_of(args, default_workers: int | None = None):
    """The verb's executor (closed on exit); ``default_workers`` replaces the cores when --workers is not given.
    An interrupted or failed verb aborts it, so that no worker outlives the run; with a local pool SIGTERM
    is such an interrupt (:func:`_sigterm_interrupts`)."""
    from ..executors import LocalExecutor, make_executor
    with user_errors(ValueError, RuntimeError):
        ex = make_executor(args.executor, args.address, args.workers or default_workers)
    with _sigterm_interrupts() if isinstance(ex, LocalExecutor) else nullcontext():
        try:
            yield ex
            ex.close()
        except BaseException:
            ex.close(abort=True)
            raise


@contextmanager
def user_errors(*extra: type):
    """Turn the library's input errors into :class:`UserError` (one line, exit 2): a missing GL context or
    Mitsuba backend, a reference not in the cache (with the command that makes it), and ``extra``."""
    from fastpath.core.context import GLContextError
    from groundtruth.backend import BackendError
    from groundtruth.reference import MissingReference
    try:
        yield
    except MissingReference as e:
        raise UserError(f"{e} (or pass --render-reference)") from None
    except (GLContextError, BackendError, *extra) as e:
        raise UserError(str(e)) from None


def reference_aliases(sp) -> None:
    """The flags of a verb that renders one reference: aliases of the scene's ``[reference]`` fields."""
    from scene.settings import INTEGRATORS, MAX_VPL_PHOTONS, SAMPLINGS, SCATTERING
    A.alias(sp, "--scattering", "reference.scattering", "groundtruth: single or multiple scattering",
            choices=SCATTERING)
    A.alias(sp, "--spp", "reference.spp", "groundtruth: total samples per pixel", type=A.spp)
    A.alias(sp, "--passes", "reference.passes", "groundtruth: independent resumable passes", type=A.passes)
    A.alias(sp, "--seed", "reference.seed", "groundtruth: base seed", type=A.seed)
    A.alias(sp, "--variant", "reference.variant", "groundtruth: auto, cuda_ad_rgb, llvm_ad_rgb, scalar_rgb",
            choices=scene.settings.VARIANTS)
    A.alias(sp, "--integrator", "reference.integrator",
            "groundtruth: Mitsuba's stock volpath, or equiangular sampling toward the point lights",
            choices=INTEGRATORS)
    A.alias(sp, "--sampling", "reference.sampling",
            "groundtruth equiangular: the product sampler, directed, the hybrid with light tracing, the hybrid with "
            "virtual point lights in the air (vpl), or the first estimator", choices=SAMPLINGS)
    A.alias(sp, "--photons-per-sample", "reference.photons_per_sample",
            "groundtruth hybrid, vpl: photons per camera sample, in (0, 64]", type=A.number(0.0, 64.0, lo_open=True))
    A.alias(sp, "--vpl-photons", "reference.vpl_photons",
            f"groundtruth vpl: photons per pass of the virtual point lights, in [8, {MAX_VPL_PHOTONS}]",
            type=A.integer(8, MAX_VPL_PHOTONS))
    A.alias(sp, "--weight-windows", "reference.weight_windows",
            "groundtruth hybrid, vpl: split and roulette the light tracer's photons by a learned importance",
            choices=("on", "off"))


def fastpath_aliases(sp, multiple_scattering: bool = True) -> None:
    """The flags of a verb that renders fast-path frames: aliases of the scene's ``[fastpath]`` fields."""
    from scene.settings import GLOW_MODELS, MS_MODELS, TABLE_SPACINGS, TRANSMITTANCE_KERNELS
    A.alias(sp, "--table-spacing", "fastpath.table_spacing",
            "fastpath: node spacing of the glow table (auto: the paper's uniform, geometric where the window is "
            "optically thick)", choices=TABLE_SPACINGS)
    A.alias(sp, "--epsilon", "fastpath.epsilon", "fastpath: tolerance ε of Eq. 12", type=A.number(0, 1e12))
    A.alias(sp, "--transmittance", "fastpath.transmittance", "fastpath: light-to-metaball transmittance kernel",
            choices=TRANSMITTANCE_KERNELS)
    A.alias(sp, "--lod", "fastpath.lod", "fastpath: the octree level of detail", choices=("on", "off"))
    A.alias(sp, "--glow", "fastpath.glow",
            "fastpath: the paper's truncated table, or the density-independent whole-ray table", choices=GLOW_MODELS)
    if multiple_scattering:
        A.alias(sp, "--multiple-scattering", "fragment:ms-{}",
                "fastpath: the paper's single scattering ('none'), or a named approximation of multiple "
                "scattering (beyond the paper; scene/fragments/ms-*.toml)", choices=("none",) + MS_MODELS)


def scene_arg(sp) -> None:
    """The SCENE argument and --set, of every verb that loads a scene."""
    sp.add_argument("scene", help=f"a preset ({', '.join(preset_names())}) or a .toml path")
    sp.add_argument("--set", action="append", metavar="FIELD=VALUE",
                    help="override a scene field, e.g. --set fastpath.epsilon=0.1 (repeatable)")


def size_options(sp, width: int | None = None) -> None:
    """``--width`` (default ``width``, else the camera's) and ``--height`` (default: the camera's aspect)."""
    sp.add_argument("--width", type=A.pixels, default=width,
                    help="image width" + ("" if width else " (default: the camera's; height keeps the aspect)"))
    sp.add_argument("--height", type=A.pixels, help="image height (default: the camera's aspect)")


def ms_estimator_option(sp, kernel: bool = True) -> None:
    """``--ms-estimator``: the multiple-scattering reference's estimator (alias of ``reference.ms_estimator``);
    ``kernel``: the verb shows the image-space kernel estimate from it."""
    from scene.settings import MS_ESTIMATORS
    A.alias(sp, "--ms-estimator", "reference.ms_estimator",
            "the multiple-scattering reference's estimator" + (
                "; with reference.image_kernel.enabled the image shown and measured is the image-space kernel "
                "estimate from it and the single-scattering reference" if kernel else ""),
            choices=MS_ESTIMATORS)


def reference_options(sp, *, single: int | None = None, multiple: int | None = None, passes: int | None = None,
                      former: bool = False) -> None:
    """The spp of the references a verb compares against (``--spp-single``, ``--spp-multiple``), their
    ``--passes`` and ``--render-reference``; ``former``: also the former ``--ref-spp`` / ``--ref-passes``."""
    if single is not None:
        sp.add_argument("--spp-single", type=A.spp, default=single, help="spp of the single-scattering reference")
    if multiple is not None:
        sp.add_argument("--spp-multiple", type=A.spp, default=multiple,
                        help="spp of the multiple-scattering reference")
    if passes is not None:
        sp.add_argument("--passes", type=A.passes, default=passes, help="passes of each reference")
    if former:
        A.former(sp, "--ref-spp", "spp_single", type=A.spp)
        A.former(sp, "--ref-passes", "passes", type=A.passes)
    sp.add_argument("--render-reference", action="store_true", help="render a reference that is not cached")


def gl_device_option(sp) -> None:
    """``--gl-device``: the fast path's EGL device."""
    sp.add_argument("--gl-device", default="auto", choices=("auto", "gpu", "cpu"),
                    help="fastpath: EGL device (auto: NVIDIA if present, else llvmpipe)")
