"""The largest camera sample of one path-tracer pass, vertex by vertex: where a rare large pass comes from.

Renders the pass of ``convergence``'s seed with Dr.Jit's loops evaluated (the same numbers as the symbolic
loops), finds the sample (lane) with the largest value, renders again recording that lane at each call of
the integrator's next event, and prints one line per vertex: its position, distance to the nearest source, the
cloud's share of σ_s, and the next event's estimate (W km⁻² sr⁻¹) with its direction's closest approach h
to that source and sin α. Diagnostic only (it wraps the integrator's methods for the run); Finding 4 of
docs/multiple-scattering.md was found with it. Usage:

    .venv/bin/python scripts/trace_sample.py fig5 --width 90 --spp 16 --seed 21 [--estimator vpl] [--out F.json]

``--seed`` is the pass seed: ``convergence``'s pass p has seed p + 1 (``experiments.convergence.render_passes``).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


@contextlib.contextmanager
def _calls(cls, name: str, on_call):
    """Wrap ``cls.name`` so that each call also runs ``on_call(args, result)``; the original is back on exit."""
    own = name in cls.__dict__
    f = getattr(cls, name)

    def g(self, *args, **kw):
        out = f(self, *args, **kw)
        on_call(args, out)
        return out
    setattr(cls, name, g)
    try:
        yield
    finally:
        if own:
            setattr(cls, name, f)
        else:
            delattr(cls, name)


def _at(v, lane: int) -> np.ndarray | None:
    """A Dr.Jit value's entries at ``lane`` (None for what is not an array)."""
    try:
        with np.errstate(invalid="ignore"):  # the walk's ended lanes may hold inf or NaN
            a = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError, RuntimeError):
        return None
    return a[..., lane] if a.ndim and a.shape[-1] > lane else a


def trace(scene_name: str, estimator: str, width: int, spp: int, seed: int) -> dict:
    """The largest sample of the pass and its next events, one record per vertex (see the module)."""
    import drjit as dr

    import scene
    from experiments.convergence import _scene
    from experiments.presets import load_scene
    from experiments.verbs.convergence import _estimator
    from groundtruth.backend import use_variant
    use_variant()
    from groundtruth.mitsuba_scene import render_moments
    from groundtruth.volume import converged_cloud
    s = load_scene(scene_name)
    storm = scene.build_storm(s)
    height = round(width * s.camera.height / s.camera.width)
    mscene, keep = _scene(storm, converged_cloud(storm)[0] if storm.n_metaballs else None,
                          _estimator(estimator, s.reference), width, height, spp)
    cls = type(keep[0])
    dr.set_flag(dr.JitFlag.SymbolicLoops, False)
    values: list = []
    with _calls(cls, "sample", lambda args, out: values.append(np.asarray(out[0], np.float64).sum(axis=0))):
        m1, _ = render_moments(mscene, spp, seed)
    lane = int(np.argmax(values[-1]))
    log: list = []
    with _calls(cls, "_estimate", lambda args, out: log.append((_at(args[0], lane), _at(args[1], lane),
                                                                 _at(args[3], lane), _at(out, lane)))):
        render_moments(mscene, spp, seed)
    src = np.asarray(storm.sources.position, dtype=np.float64)
    vertices = []
    for x, w, active, est in log:
        if not active.ravel()[0]:
            continue  # the lane's walk has ended
        rel = src - x.ravel()
        k = int(np.argmin(np.linalg.norm(rel, axis=1)))
        r = float(np.linalg.norm(rel[k]))
        h = float(np.linalg.norm(rel[k] - (rel[k] @ w.ravel()) * w.ravel()))
        vertices.append({"x": x.ravel().tolist(), "nearest_source_km": r, "h_km": h,
                         "sin_alpha": h / max(r, 1e-12), "estimate": float(est.sum())})
    pixel = divmod(lane // spp, width)
    others = np.delete(values[-1][lane - lane % spp: lane - lane % spp + spp], lane % spp)
    sample = float(values[-1][lane])
    typical = float(np.median(np.asarray(m1).sum(axis=-1)[max(0, pixel[0] - 1):pixel[0] + 2,
                                                           max(0, pixel[1] - 1):pixel[1] + 2]))
    return {"scene": scene_name, "scene_hash": storm.hash, "estimator": estimator, "width": width,
            "spp": spp, "seed": seed, "pass_sum": float(np.asarray(m1).sum()), "lane": lane,
            "pixel_row_col": list(pixel), "sample": sample, "pixel_others_mean": float(others.mean()),
            "neighbourhood_median": typical, "sample_over_neighbourhood": sample / max(typical, 1e-30),
            "vertices": vertices}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("--estimator", default="vpl")
    ap.add_argument("--width", type=int, default=90)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    if a.width < 1 or a.spp < 1:
        ap.error("--width and --spp must be at least 1")
    rec = trace(a.scene, a.estimator, a.width, a.spp, a.seed)
    print(f"pass sum {rec['pass_sum']:.4g}; largest sample: pixel (row, col) {tuple(rec['pixel_row_col'])}, "
          f"{rec['sample']:.4g} = {rec['sample_over_neighbourhood']:.3g} × the median pixel of its 3×3 "
          f"(its pixel's other samples' mean {rec['pixel_others_mean']:.3g})")
    for i, v in enumerate(rec["vertices"]):
        print(f"{i:4d}  x {np.round(v['x'], 4)}  source {1e3 * v['nearest_source_km']:8.1f} m  "
              f"h {1e3 * v['h_km']:8.2f} m  sin α {v['sin_alpha']:.3f}  next event {v['estimate']:.4g}")
    if a.out:
        from scene.atomic import write_json
        from experiments.provenance import provenance
        command = [".venv/bin/python", "scripts/trace_sample.py", *sys.argv[1:]]
        write_json(a.out, {**rec, "provenance": provenance(command)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
