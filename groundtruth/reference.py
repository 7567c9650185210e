"""Reference renders in resumable passes, merged into mean and variance, with a cache.

A reference is rendered as ``passes`` independent passes with distinct seeds.
Every pass writes its mean and second-moment images atomically to
``<cache>/<key>/passes/pass-NNNN.exr`` as soon as it finishes, so a killed
render resumes from the passes it has. The merge pools all N = Σ n_p samples
per pixel:

    mean = Σ n_p m1_p / N,   M2 = Σ n_p m2_p / N,
    variance of the mean = (M2 − mean²) / (N − 1)          (unbiased),

written as ``mean.exr`` (layer ``variance``) with ``sidecar.json`` (scene hash,
spp, seed, passes, wall time, variant, versions, git commit, grid factor and
its measured error). The cache key is (physical scene hash — the scene
without its renderers' settings —, scattering, integrator, spp,
resolution, seed); the cache root is ``$TESTBED_CACHE`` or ``cache/`` in
the repository.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from scene import Scene, Storm
from scene.atomic import write_json
from scene.cache import cache_dir
from scene.exr import read_exr, read_exr_metadata, write_exr
from scene.hashing import file_digest
from scene.integrity import file_lock, log, quarantine
from scene import validate as V
from scene.memory import check_reference
from scene.settings import ReferenceSettings as SceneReferenceSettings
from scene.spec import MAX_PIXELS

REPO = Path(__file__).resolve().parent.parent


class MissingReference(LookupError):
    """A reference is not in the cache and rendering was not allowed; ``command``, when the caller knows it,
    makes it."""

    def __init__(self, key: str, command: str | None = None):
        self.key = key
        self.command = command
        super().__init__(f"reference {key} is not cached" + (f"; make it with: {command}" if command else ""))


@dataclass(frozen=True)
class ReferenceSettings(SceneReferenceSettings):
    """A reference render: the scene's ``[reference]`` settings (:class:`scene.ReferenceSettings`) at an image
    size (the verbs take it from the camera, or from their ``--width``)."""

    spp: int = 256
    """Total samples per pixel over all passes."""
    width: int = 64
    """Image width in pixels, in [1, MAX_PIXELS]."""
    height: int = 48
    """Image height in pixels, in [1, MAX_PIXELS]."""

    def __post_init__(self):
        super().__post_init__()
        V.positive_int("width", self.width, 1, MAX_PIXELS)
        V.positive_int("height", self.height, 1, MAX_PIXELS)

    @classmethod
    def of(cls, settings: SceneReferenceSettings, width: int, height: int) -> "ReferenceSettings":
        """The scene's settings at this image size."""
        return cls(**asdict(settings), width=width, height=height)

    def estimator(self) -> str:
        """The key's integrator part: 'volpath', 'equiangular.product', or 'equiangular' (the first estimator,
        whose references were keyed before the product sampler existed); '-ww' with weight windows."""
        if self.integrator == "equiangular" and self.sampling != "kulla":
            return f"equiangular.{self.sampling}" + ("-ww" if self.weight_windows else "")
        return self.integrator

    def key(self, scene_hash: str) -> str:
        return (f"{scene_hash}-{self.scattering}-{self.estimator()}-{self.spp}spp-{self.width}x{self.height}"
                f"-s{self.seed}")


def cache_root() -> Path:
    return cache_dir("references")


def merge_passes(counts: list[int], m1s: list[np.ndarray], m2s: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Pooled mean and the unbiased variance of the mean from per-pass first and second moments."""
    n = np.asarray(counts, dtype=np.float64)
    total = n.sum()
    mean = sum(k * m for k, m in zip(n, m1s)) / total
    m2 = sum(k * m for k, m in zip(n, m2s)) / total
    var_sample = np.maximum(m2 - mean * mean, 0.0) * total / max(total - 1.0, 1.0)
    return mean, var_sample / total


def pass_means(ref: "Reference") -> tuple[list[int], list[np.ndarray]] | None:
    """The sample count and mean image of each of a reference's passes, independent estimates of its
    radiance (None when its pass files are gone or there is one pass: a merged reference keeps none)."""
    d = ref.path / "passes"
    n = int(ref.sidecar.get("passes") or 0)
    if n < 2 or not all((d / f"pass-{p:04d}.exr").is_file() for p in range(n)):
        return None
    counts = [json.loads((d / f"pass-{p:04d}.json").read_text())["spp"] for p in range(n)]
    return counts, [read_exr(d / f"pass-{p:04d}.exr")[0].astype(np.float64) for p in range(n)]


def split_halves(ref: "Reference") -> tuple[np.ndarray, np.ndarray] | None:
    """The means of the even and of the odd passes of a reference, two independent estimates of half its spp
    each (None without its passes, :func:`pass_means`, or a merged reference's halves,
    :func:`~.refinement.merged_halves`): how much of a measured error is the reference's own noise
    (:func:`experiments.metrics.mean_rel_error_noise_floor`)."""
    got = pass_means(ref)
    if got is None:
        from .refinement import merged_halves
        return merged_halves(ref)
    counts, means = got
    halves = []
    for parity in (0, 1):
        c, m = counts[parity::2], means[parity::2]
        halves.append(sum(ci * mi for ci, mi in zip(c, m)) / sum(c))
    return halves[0], halves[1]


LIT_FRACTION = 1e-6
"""A pixel has light where its channel sum exceeds this fraction of the image's brightest: the pixels
whose relative errors are measured (a dark pixel's is undefined)."""


def lit_pixels(channel_sum: np.ndarray) -> np.ndarray:
    """The boolean mask of the pixels with light (:data:`LIT_FRACTION`) of a channel-summed image."""
    m = np.asarray(channel_sum, dtype=np.float64)
    return m > LIT_FRACTION * max(float(m.max()), 1e-300)


def rel_std_error(mean: np.ndarray, var: np.ndarray) -> dict:
    """How converged a reference is: the per-pixel relative standard error σ / μ of the channel-summed
    radiance (median and 95th percentile over the pixels with light) and that of the image sum."""
    m = np.asarray(mean, dtype=np.float64).sum(axis=-1)
    v = np.asarray(var, dtype=np.float64).sum(axis=-1)
    lit = lit_pixels(m)
    if not lit.any():
        return {"median": None, "p95": None, "image": None, "pixels": 0}
    r = np.sqrt(v[lit]) / m[lit]
    return {"median": float(np.median(r)), "p95": float(np.percentile(r, 95)),
            "image": float(np.sqrt(v.sum()) / m.sum()), "pixels": int(lit.sum())}


@dataclass(frozen=True)
class Reference:
    """A merged reference: mean radiance (H, W, 3), W km⁻² sr⁻¹, and the variance of that mean."""

    mean: np.ndarray
    variance: np.ndarray
    sidecar: dict
    path: Path
    passes_rendered: int = 0
    """Passes this process rendered to make it (0: read from the cache or the stored references)."""

    def summary(self) -> dict:
        """What a result records of the reference it was measured against (key, spp, passes, integrator, time,
        variant, its own error estimate)."""
        st = self.sidecar.get("settings") or {}
        integ = st.get("integrator")
        sampling = st.get("sampling", "kulla") if integ == "equiangular" else None  # older sidecars: the first one
        return {"key": self.sidecar.get("key"), "spp": self.sidecar.get("spp"),
                "passes": self.sidecar.get("passes"), "integrator": integ,
                "sampling": sampling,
                "scattering": st.get("scattering"), "wall_time_s": self.sidecar.get("wall_time_s"),
                "variant": self.sidecar.get("variant"), "rel_std_error": self.sidecar.get("rel_std_error"),
                "merged": bool(str(self.sidecar.get("key", "")).endswith("-merged"))}


def load_reference(path: Path) -> Reference:
    """The merged reference in folder ``path`` as it is (no verification: :func:`reference` verifies)."""
    mean, layers = read_exr(path / "mean.exr")
    return Reference(mean, layers["variance"], json.loads((path / "sidecar.json").read_text()), path)


def _image_problem(image: np.ndarray, layer: np.ndarray | None, settings: ReferenceSettings, what: str) -> str | None:
    """Why a reference's image and its second layer (variance or second moment) cannot be right, or None."""
    shape = (settings.height, settings.width, 3)
    if image.shape != shape or layer is None or layer.shape != shape:
        return f"{what} has shape {image.shape}, not {shape} with its second layer"
    if not (np.all(np.isfinite(image)) and np.all(np.isfinite(layer))):
        return f"{what} holds non-finite values"
    if np.any(layer < 0):
        return f"{what} holds a negative variance or second moment"
    return None


def _load_merged(where: Path, key: str, settings: ReferenceSettings, writable: bool) -> Reference | None:
    """The merged reference in ``where`` if it is there and verifies against its sidecar's checksum, key and
    settings. A damaged or foreign one is reported; in the (writable) cache it is moved aside."""
    mean_path, side_path = where / "mean.exr", where / "sidecar.json"
    if not (mean_path.is_file() and side_path.is_file()):
        return None
    try:
        sidecar = json.loads(side_path.read_text())
        digest = (sidecar.get("checksums") or {}).get("mean.exr")
        if sidecar.get("key") != key:
            problem = f"made for {sidecar.get('key')!r}"
        elif digest is not None and digest != file_digest(mean_path):
            problem = "checksum mismatch"
        else:
            mean, layers = read_exr(mean_path)
            problem = _image_problem(mean, layers.get("variance"), settings, "mean.exr")
    except Exception as e:  # noqa: BLE001 - a file that does not parse is a damaged entry
        problem = f"unreadable ({type(e).__name__}: {e})"
    if problem is None:
        ref = Reference(mean, layers["variance"], sidecar, where)
        if digest is None and writable:  # written before checksums: verified above, its checksum adopted now
            write_json(side_path, {**sidecar, "checksums": {"mean.exr": file_digest(mean_path)}})
        return ref
    if writable:
        quarantine([mean_path, side_path], problem)
    else:
        log.warning("%s: %s; not used", mean_path, problem)
    return None


def _pass_paths(root: Path, p: int) -> tuple[Path, Path]:
    return root / "passes" / f"pass-{p:04d}.exr", root / "passes" / f"pass-{p:04d}.json"


def _load_pass(root: Path, key: str, settings: ReferenceSettings, p: int) -> tuple[dict, np.ndarray, np.ndarray] | None:
    """Pass ``p``'s (sidecar, m1, m2) if its image is there and verifies: its checksum, index, seed and spp,
    its key in the image header. A damaged or foreign pass is moved aside (and rendered again)."""
    exr, side = _pass_paths(root, p)
    if not exr.is_file():
        return None
    seed, spp = settings.seed * 1000 + p, settings.spp // settings.passes
    try:
        meta = json.loads(side.read_text())
        header = read_exr_metadata(exr)
        if (meta.get("index", p), meta.get("seed"), meta.get("spp")) != (p, seed, spp):
            problem = f"is pass {meta.get('index')} (seed {meta.get('seed')}, {meta.get('spp')} spp), not pass {p}"
        elif header and (header.get("key"), header.get("index"), header.get("seed")) != (key, p, seed):
            problem = f"its image is pass {header.get('index')} of {header.get('key')!r}"
        elif meta.get("sha256") is not None and meta["sha256"] != file_digest(exr):
            problem = "checksum mismatch"
        else:
            m1, layers = read_exr(exr)
            problem = _image_problem(m1, layers.get("m2"), settings, exr.name)
    except Exception as e:  # noqa: BLE001 - a file that does not parse is a damaged pass
        problem = f"unreadable ({type(e).__name__}: {e})"
    if problem is not None:
        quarantine([exr, side], problem)
        return None
    if meta.get("sha256") is None:  # written before checksums: verified above, its checksum adopted now
        meta = {**meta, "index": p, "sha256": file_digest(exr)}
        write_json(side, meta)
    return meta, m1.astype(np.float64), layers["m2"].astype(np.float64)


def _write_pass(root: Path, key: str, p: int, res: dict) -> None:
    """Pass ``p``'s image (its key, index and seed in the header), then its sidecar with the image's checksum."""
    exr, side = _pass_paths(root, p)
    write_exr(exr, res["m1"], {"m2": res["m2"]}, metadata={"key": key, "index": p, "seed": res["seed"]})
    write_json(side, {"index": p, "spp": res["spp"], "seed": res["seed"], "seconds": res["seconds"],
                      "setup_s": res["setup_s"], "sha256": file_digest(exr),
                      **{k: res[k] for k in GRID_FIELDS}})


def _git_commit() -> str:
    try:
        r = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True, timeout=10)
        return r.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def reference(storm: Storm, settings: ReferenceSettings, *, stored: Path | None = None,
              allow_render: bool = True, progress: bool = True, executor=None) -> Reference:
    """The cached reference of ``storm`` under ``settings``, rendering (or resuming) it if allowed.

    Looked up in the cache (:func:`scene.cache.cache_dir`), then in ``stored``, a folder of stored
    references (read-only; e.g. those of the error-regression tests). ``executor`` renders the passes as
    tasks (any object whose ``run(tasks)`` yields (task, result) pairs and whose ``threads`` is Dr.Jit's
    thread count per task, e.g. :mod:`experiments.executors`); None renders them in this process."""
    key = settings.key(storm.physical_hash)
    root = cache_root() / key
    ref = _load_merged(root, key, settings, writable=True)
    if ref is None and stored is not None:
        ref = _load_merged(stored / key, key, settings, writable=False)
    if ref is not None:
        return ref
    if not allow_render:
        raise MissingReference(key)
    check_reference(settings.width, settings.height, field="width")
    with file_lock(cache_root() / ".locks" / f"{key}.lock", f"reference {key}"):
        ref = _load_merged(root, key, settings, writable=True)  # made by a process this one waited for
        if ref is not None:
            return ref
        try:
            return _render(storm, settings, root, progress, executor)
        finally:
            _remove_empty(root)


def _remove_empty(root: Path) -> None:
    """Remove the reference's folders if a failed render left them empty."""
    for d in (root / "passes", root):
        try:
            d.rmdir()
        except OSError:
            pass


_WORKER: dict = {}
"""Per process: the Mitsuba scene of the last reference a worker rendered passes of (set up once per image)."""


@dataclass(frozen=True)
class PassTask:
    """A reference pass as a task: the fields :class:`experiments.executors.Task` has."""

    key: str
    fn: object
    args: tuple
    gpu: bool = False


def render_pass(scene: Scene, st: ReferenceSettings, p: int, threads: int | None = None) -> dict:
    """Pass ``p`` of a reference: a task of an executor (picklable data in and out; the driver writes the
    files). ``threads``: Dr.Jit's thread count in this worker (None: its default, all cores). Returns the
    pass's first and second moment images (float32, (H, W, 3)), its spp, seed and seconds, and the set-up
    this worker did for it (0 when it reused the scene of an earlier pass)."""
    from scene import build_storm

    from .backend import use_variant
    storm = build_storm(scene)
    variant = use_variant(st.variant)
    import drjit as dr
    import mitsuba as mi

    from .mitsuba_scene import render_moments, storm_scene_dict
    from .volume import converged_cloud
    if threads:
        dr.set_thread_count(int(threads))
    key = st.key(storm.physical_hash)
    setup = 0.0
    if _WORKER.get("key") != key:
        t0 = time.perf_counter()
        _WORKER.clear()
        if storm.n_metaballs:
            vol, factor, grid_err = converged_cloud(storm, st.grid_tolerance)
        else:
            vol, factor, grid_err = None, 0, {}
        per_pass = st.spp // st.passes
        keep = None
        if st.integrator == "equiangular":
            from .equiangular import equiangular_scene, scene_options
            options = scene_options(storm, vol, st.sampling)
            if st.weight_windows:
                options["weight_windows"] = True
            mscene, keep = equiangular_scene(storm, vol, scattering=st.scattering, width=st.width, height=st.height,
                                             spp=per_pass, seed=st.seed, sampling=st.sampling, options=options)
        else:
            mscene = mi.load_dict(storm_scene_dict(storm, vol, scattering=st.scattering, spp=per_pass,
                                                   width=st.width, height=st.height, seed=st.seed))
        grid = {"grid_factor": factor, "grid_error": grid_err,
                "grid_shape": list(vol.rho.shape) if vol is not None else None}
        # the Python integrator objects (keep) must outlive every render of the scene
        _WORKER.update(key=key, scene=mscene, keep=keep, grid=grid)
        setup = time.perf_counter() - t0
    per_pass = st.spp // st.passes
    t0 = time.perf_counter()
    m1, m2 = render_moments(_WORKER["scene"], per_pass, st.seed * 1000 + p)
    if st.integrator == "equiangular":
        m1, m2 = _WORKER["keep"][0].add_photons(storm.scene.camera, st.width, st.height, per_pass, st.seed * 1000 + p, m1, m2,
                                                photons_per_sample=st.photons_per_sample,
                                                vpl_photons=st.vpl_photons)
    return {"m1": m1.astype(np.float32), "m2": m2.astype(np.float32), "spp": per_pass, "seed": st.seed * 1000 + p,
            "seconds": time.perf_counter() - t0, "setup_s": setup, "variant": variant, **_WORKER["grid"]}


def _render(storm: Storm, settings: ReferenceSettings, root: Path, progress: bool, executor=None) -> Reference:
    """Render the missing passes (as tasks of ``executor``; None: in this process) and merge all of them.

    Each pass is written as it completes (its JSON, then its image, whose presence marks it complete), and
    the merge reads every pass back from its file: a resumed, a local and a distributed render merge the
    same float32 images in the same order."""
    from tqdm import tqdm

    from .backend import describe
    t_start = time.perf_counter()
    key = settings.key(storm.physical_hash)
    done = {p: _load_pass(root, key, settings, p) for p in range(settings.passes)}
    pending = [p for p, got in done.items() if got is None]
    if pending:
        threads = getattr(executor, "threads", None)
        tasks = [PassTask(f"{settings.key(storm.physical_hash)}/pass-{p:04d}", render_pass,
                          (storm.scene, settings, p, threads), gpu=settings.variant in ("auto", "cuda_ad_rgb"))
                 for p in pending]
        run = executor.run(tasks) if executor is not None else ((t, t.fn(*t.args)) for t in tasks)
        bar = tqdm(total=settings.passes, initial=settings.passes - len(pending),
                   desc=f"reference {storm.scene.name} {settings.scattering}", unit="pass", disable=not progress,
                   file=sys.stderr)
        setup = 0.0
        for task, res in run:
            p = task.args[2]
            setup += res["setup_s"]
            _write_pass(root, key, p, res)
            done[p] = _load_pass(root, key, settings, p)  # the merge reads what was written
            if done[p] is None:
                raise RuntimeError(f"pass {p} of {key} did not verify after it was written")
            bar.update(1)
        bar.close()
    metas = [done[p][0] for p in range(settings.passes)]
    counts = [m["spp"] for m in metas]
    times = [m["seconds"] for m in metas]
    setups = [m.get("setup_s", 0.0) for m in metas]
    grid = _grid_info(root, metas[0])
    mean, var = merge_passes(counts, [done[p][1] for p in done], [done[p][2] for p in done])
    sidecar = {
        "scene": storm.scene.name, "scene_hash": storm.hash, "physical_hash": storm.physical_hash,
        "key": settings.key(storm.physical_hash),
        "settings": asdict(settings), "spp": int(sum(counts)), "passes": len(counts),
        "pass_seeds": [settings.seed * 1000 + p for p in range(settings.passes)],
        "wall_time_s": float(sum(times)), "setup_time_s": float(sum(setups)), "variant": grid.get("variant"),
        # the driver's clock over this call (the passes it rendered, in parallel if the executor has workers)
        "elapsed_s": time.perf_counter() - t_start, "passes_rendered": len(pending),
        "backend": describe(), "grid_factor": grid.get("grid_factor"), "grid_error": grid.get("grid_error"),
        "grid_shape": grid.get("grid_shape"),
        "executor": executor.describe() if executor is not None else {"executor": "inline", "workers": 1},
        "git_commit": _git_commit(), "units": "radiance W km^-2 sr^-1 at 675/520/460 nm (R/G/B)",
        "roulette_max_survival": _roulette_cap(settings),
        "rel_std_error": rel_std_error(mean, var),
    }
    write_exr(root / "mean.exr", mean, {"variance": var}, metadata={"key": sidecar["key"]})
    sidecar["checksums"] = {"mean.exr": file_digest(root / "mean.exr")}
    write_json(root / "sidecar.json", sidecar)
    return Reference(mean.astype(np.float32), var.astype(np.float32), sidecar, root, passes_rendered=len(pending))


GRID_FIELDS = ("grid_factor", "grid_error", "grid_shape", "variant")
"""What a pass records of the medium grid and the Mitsuba variant it was rendered with."""


def _roulette_cap(settings: ReferenceSettings) -> float:
    """The Russian roulette survival cap of the estimator (stock ``volpath``'s is Mitsuba's 0.95)."""
    if settings.integrator != "equiangular":
        return 0.95
    from .estimators.shared import RR_MAX_SURVIVAL
    return RR_MAX_SURVIVAL


def _grid_info(root: Path, first: dict) -> dict:
    """The medium grid's fields from the first pass's sidecar (older passes: ``passes/grid.json``)."""
    if all(k in first for k in GRID_FIELDS):
        return {k: first[k] for k in GRID_FIELDS}
    try:
        return json.loads((root / "passes" / "grid.json").read_text())
    except (OSError, ValueError):
        return {}
