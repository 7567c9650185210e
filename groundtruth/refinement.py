"""References refined across runs: one merged image per reference that later runs add passes to.

A reference that takes longer than one sitting cannot live in a local cache alone: the next session may be
on a fresh machine. So a *merged* reference is a folder (committed with the results) holding its mean,
the variance of that mean and its sample count N; a later run renders new passes (new seeds, continuing
the pass index) and merges each into it by sample counts,

    M2 = var · (N − 1) + mean²                       (the stored moments, recovered)
    mean' = (N mean + n m1) / (N + n),  M2' = (N M2 + n m2) / (N + n),
    var' = (M2' − mean'²) / (N + n − 1),

which is exactly the merge of all its passes (:func:`groundtruth.reference.merge_passes`); the passes
themselves are not kept. The mean of its even-numbered passes is kept beside it (``even``, with its sample
count), so the merge also holds two independent halves, even and odd passes: the reference's own noise
floor (:func:`groundtruth.reference.split_halves`) and a held-out check of its per-pixel variance
(:func:`halves_check`), which a heavy-tailed estimator understates.

Writes are ordered so that a kill at any point leaves the previous merge readable: the new image is
written under a new name, then the sidecar (atomic) names it and its checksum, then the old image is
removed. Units: radiance W km⁻² sr⁻¹ (R, G, B at 675/520/460 nm).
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

from .reference import Reference, ReferenceSettings, _git_commit, _image_problem, lit_pixels, rel_std_error

MAX_PASSES = 1000
"""Passes a merged reference may hold: its seeds are ``seed · 1000 + p``, unique while p < 1000."""


class RefinementError(ValueError):
    """A merged reference that cannot be refined as asked (its folder holds another reference, or it is
    damaged)."""


@dataclass(frozen=True)
class Merged:
    """A merged reference's state: mean (H, W, 3), the variance of the mean, samples per pixel N, passes, and
    the mean of the even-numbered passes with its samples per pixel (None for a merge begun before halves
    were kept: they cannot be recovered from it)."""

    mean: np.ndarray
    variance: np.ndarray
    spp: int
    passes: int
    even: np.ndarray | None = None
    even_spp: int = 0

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
        even, even_spp = self.even, self.even_spp
        if even is not None and self.passes % 2 == 0:
            even_spp = self.even_spp + n
            even = (self.even_spp * self.even + n * m1) / even_spp
        return Merged(mean, var, total, self.passes + 1, even, even_spp)

    def halves(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The means of the even and of the odd passes (None without both): the odd one is recovered as
        (N mean − N_even even) / (N − N_even)."""
        odd_spp = self.spp - self.even_spp
        if self.even is None or self.even_spp == 0 or odd_spp <= 0:
            return None
        return self.even, (self.spp * self.mean - self.even_spp * self.even) / odd_spp


def halves_check(merged: Merged) -> dict:
    """How well the merge's per-pixel variance predicts the difference of its halves, over the lit pixels
    (:func:`~.reference.lit_pixels`) and channels: z = (even − odd) / √(var · N² / (N_even N_odd)), since
    var(even − odd) = σ² (1/N_even + 1/N_odd) and var = σ² / N. ``halves_z_rms`` is √(mean z²) and
    ``halves_z_mad`` the median |z| over the normal's 0.6745; both are 1 where the variance is right. A
    heavy tail shows as a typical pixel (the MAD) near 1 and its rare pixels far out. Empty without halves."""
    got = merged.halves()
    if got is None:
        return {}
    even, odd = got
    n_e, n_o = merged.even_spp, merged.spp - merged.even_spp
    lit = lit_pixels(merged.mean.sum(axis=-1))
    scale = np.sqrt(merged.variance * merged.spp ** 2 / (n_e * n_o))[lit]
    ok = scale > 0
    if not ok.any():
        return {}
    z = ((even - odd)[lit])[ok] / scale[ok]
    return {"halves_spp": [int(n_e), int(n_o)], "halves_z_rms": float(np.sqrt(np.mean(z * z))),
            "halves_z_mad": float(np.median(np.abs(z)) / 0.6745)}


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
    even = None
    if "even_spp" in sidecar:
        if layers.get("even") is None or layers["even"].shape != mean.shape:
            raise RefinementError(f"{image}: no 'even' layer of its shape, which {side} names (even_spp)")
        even = layers["even"].astype(np.float64)
    merged = Merged(mean.astype(np.float64), layers["variance"].astype(np.float64), int(sidecar["spp"]),
                    int(sidecar["passes"]), even, int(sidecar.get("even_spp", 0)))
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
    layers = {"variance": merged.variance.astype(np.float32)}
    halves = {}
    if merged.even is not None:
        layers["even"] = merged.even.astype(np.float32)
        halves = {"even_spp": merged.even_spp, **halves_check(merged)}
    write_exr(root / name, merged.mean.astype(np.float32), layers, metadata={"key": key, "spp": merged.spp})
    sidecar = {**sidecar, "key": key, "image": name, "spp": merged.spp, "passes": merged.passes,
               "checksums": {name: file_digest(root / name)},
               "rel_std_error": rel_std_error(merged.mean, merged.variance),
               **pass_tail(sidecar.get("pass_sums", {})), **halves}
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
        found = (Merged(np.zeros(shape), np.zeros(shape), 0, 0, np.zeros(shape), 0), {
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


def merged_halves(ref: Reference) -> tuple[np.ndarray, np.ndarray] | None:
    """The even and odd passes' means of a merged reference (:meth:`Merged.halves`; None for another kind of
    reference or a merge without halves)."""
    if "even_spp" not in ref.sidecar or "image" not in ref.sidecar or ref.path is None:
        return None
    _, layers = read_exr(ref.path / ref.sidecar["image"])
    merged = Merged(ref.mean.astype(np.float64), ref.variance.astype(np.float64), int(ref.sidecar["spp"]),
                    int(ref.sidecar["passes"]), layers["even"].astype(np.float64), int(ref.sidecar["even_spp"]))
    return merged.halves()
