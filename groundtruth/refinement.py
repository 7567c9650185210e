"""References refined across runs: one merged image per reference that later runs add passes to.

A reference that takes longer than one sitting cannot live in a local cache alone: the next session may be
on a fresh machine. So a *merged* reference is a folder (committed with the results) holding its mean,
the variance of that mean and its sample count N; a later run renders new passes (new seeds, continuing
the pass index) and merges each into it by sample counts,

    M2 = var · (N − 1) + mean²                       (the stored moments, recovered)
    mean' = (N mean + n m1) / (N + n),  M2' = (N M2 + n m2) / (N + n),
    var' = (M2' − mean'²) / (N + n − 1),

which is exactly the merge of all its passes (:func:`groundtruth.reference.merge_passes`); the passes
themselves are not kept. Writes are ordered so that a kill at any point leaves the previous merge
readable: the new image is written under a new name, then the sidecar (atomic) names it and its checksum,
then the old image is removed. Units: radiance W km⁻² sr⁻¹ (R, G, B at 675/520/460 nm).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from scene import Storm
from scene.atomic import write_json
from scene.exr import read_exr, write_exr
from scene.hashing import file_digest

from .reference import Reference, ReferenceSettings, _git_commit, _image_problem, rel_std_error

MAX_PASSES = 1000
"""Passes a merged reference may hold: its seeds are ``seed · 1000 + p``, unique while p < 1000."""


class RefinementError(ValueError):
    """A merged reference that cannot be refined as asked (its folder holds another reference, or it is
    damaged)."""


@dataclass(frozen=True)
class Merged:
    """A merged reference's state: mean (H, W, 3), the variance of the mean, samples per pixel N, passes."""

    mean: np.ndarray
    variance: np.ndarray
    spp: int
    passes: int

    def second_moment(self) -> np.ndarray:
        """M2 = var · (N − 1) + mean²: the per-sample second moment the variance was made from."""
        return self.variance * max(self.spp - 1, 0) + self.mean * self.mean

    def add(self, m1: np.ndarray, m2: np.ndarray, n: int) -> "Merged":
        """This merge with one more pass of n samples per pixel (its mean m1 and second moment m2)."""
        m1, m2 = np.asarray(m1, dtype=np.float64), np.asarray(m2, dtype=np.float64)
        total = self.spp + n
        mean = (self.spp * self.mean + n * m1) / total
        M2 = (self.spp * self.second_moment() + n * m2) / total
        var = np.maximum(M2 - mean * mean, 0.0) / max(total - 1, 1)
        return Merged(mean, var, total, self.passes + 1)


def merged_key(settings: ReferenceSettings, physical_hash: str) -> str:
    """The key of a merged reference: its scene and settings without the sample count, which grows."""
    return (f"{physical_hash}-{settings.scattering}-{settings.estimator()}-{settings.width}x{settings.height}"
            f"-s{settings.seed}-merged")


def load_merged(root: Path, key: str, settings: ReferenceSettings) -> tuple[Merged, dict] | None:
    """The merged reference in ``root`` (None if there is none). Raises :class:`RefinementError` when the
    folder holds another reference or its image does not verify (nothing is moved: it may be committed)."""
    side = root / "sidecar.json"
    if not side.is_file():
        return None
    sidecar = json.loads(side.read_text())
    if sidecar.get("key") != key:
        raise RefinementError(f"{root} holds reference {sidecar.get('key')!r}, not {key!r}")
    image = root / sidecar["image"]
    if not image.is_file() or file_digest(image) != sidecar["checksums"][sidecar["image"]]:
        raise RefinementError(f"{image}: missing or its checksum does not match {side}")
    mean, layers = read_exr(image)
    problem = _image_problem(mean, layers.get("variance"), settings, image.name)
    if problem:
        raise RefinementError(f"{image}: {problem}")
    merged = Merged(mean.astype(np.float64), layers["variance"].astype(np.float64), int(sidecar["spp"]),
                    int(sidecar["passes"]))
    return merged, sidecar


def pass_tail(pass_sums: dict[str, float]) -> dict:
    """``largest_pass_over_median``: the largest pass's image sum (W km⁻² sr⁻¹ summed over pixels and
    channels) over the median pass's, from the passes that recorded one (at least 3). A heavy-tailed
    estimator shows it there: its per-pixel variance understates its error (docs/multiple-scattering.md)."""
    sums = np.array(list(pass_sums.values()), dtype=np.float64)
    if sums.size < 3 or np.median(sums) <= 0:
        return {}
    return {"largest_pass_over_median": float(sums.max() / np.median(sums)), "summed_passes": int(sums.size)}


def _write(root: Path, key: str, merged: Merged, sidecar: dict) -> dict:
    """Write the merge under a new image name, then the sidecar that names it, then drop the old image."""
    name = f"mean-{merged.spp:09d}spp.exr"
    write_exr(root / name, merged.mean.astype(np.float32), {"variance": merged.variance.astype(np.float32)},
              metadata={"key": key, "spp": merged.spp})
    sidecar = {**sidecar, "key": key, "image": name, "spp": merged.spp, "passes": merged.passes,
               "checksums": {name: file_digest(root / name)},
               "rel_std_error": rel_std_error(merged.mean, merged.variance),
               **pass_tail(sidecar.get("pass_sums", {}))}
    write_json(root / "sidecar.json", sidecar)
    for stale in root.glob("mean-*.exr"):  # the previous image, and any a killed run left unnamed
        if stale.name != name:
            stale.unlink()
    return sidecar


def refine(storm: Storm, settings: ReferenceSettings, root: Path, *, passes: int, spp_per_pass: int,
           seconds: float | None = None, progress=None, command: str | None = None) -> Reference:
    """Add up to ``passes`` passes of ``spp_per_pass`` samples to the merged reference in ``root`` (made if
    absent), stopping early once ``seconds`` have passed; each pass is merged and written before the next
    starts. ``command``, the caller's command line, is kept with this run and as the sidecar's ``command``
    (that of the latest run that gave one: what refines it further). Returns the merged reference."""
    from .reference import render_pass
    key = merged_key(settings, storm.physical_hash)
    found = load_merged(root, key, settings)
    if found is None:
        shape = (settings.height, settings.width, 3)
        found = (Merged(np.zeros(shape), np.zeros(shape), 0, 0), {
            "scene": storm.scene.name, "scene_hash": storm.hash, "physical_hash": storm.physical_hash,
            "settings": {**asdict(settings), "spp": None, "passes": None}, "pass_seeds": [], "wall_time_s": 0.0,
            "units": "radiance W km^-2 sr^-1 at 675/520/460 nm (R/G/B)", "runs": []})
    merged, sidecar = found
    start = merged.passes
    if not 1 <= passes <= MAX_PASSES - start:
        raise RefinementError(f"passes: {start} + {passes} must be in [{start + 1}, {MAX_PASSES}] (the seeds' range)")
    root.mkdir(parents=True, exist_ok=True)  # only once the request is known to be valid
    one = replace(settings, spp=spp_per_pass, passes=1)
    t_run = time.perf_counter()
    run = {"git_commit": _git_commit(), "first_pass": start, "passes": 0, "seconds": 0.0,
           **({"command": command} if command else {})}
    if command:
        sidecar = {**sidecar, "command": command}
    for p in range(start, start + passes):
        res = render_pass(storm.scene, one, p)
        merged = merged.add(res["m1"], res["m2"], res["spp"])  # from N = 0, the first pass's own moments
        run.update(passes=run["passes"] + 1, seconds=time.perf_counter() - t_run, variant=res["variant"])
        sidecar = _write(root, key, merged, {
            **sidecar, "pass_seeds": sidecar["pass_seeds"] + [res["seed"]],
            "pass_sums": {**sidecar.get("pass_sums", {}), str(p): float(np.asarray(res["m1"], np.float64).sum())},
            "wall_time_s": sidecar["wall_time_s"] + res["seconds"],
            "runs": [r for r in sidecar["runs"] if r.get("first_pass") != start] + [dict(run)]})
        if progress:
            progress(merged, sidecar)
        if seconds is not None and time.perf_counter() - t_run >= seconds:
            break
    return Reference(merged.mean.astype(np.float32), merged.variance.astype(np.float32), sidecar, root)


def merged_reference(storm: Storm, settings: ReferenceSettings, folder: Path) -> Reference | None:
    """The merged reference of ``storm`` under ``settings`` in ``folder`` / its key, whatever its spp (None if
    there is none; :class:`RefinementError` if it does not verify)."""
    key = merged_key(settings, storm.physical_hash)
    found = load_merged(folder / key, key, settings)
    if found is None:
        return None
    merged, sidecar = found
    return Reference(merged.mean.astype(np.float32), merged.variance.astype(np.float32), sidecar, folder / key)
