"""How rare the light tracer's contributions to a pixel are: the weight windows' pilot on a preset, summarised.

Walks the pilot of ``reference.weight_windows`` (:func:`groundtruth.estimators.weight_window.pilot_walks`, the
vpl estimator's light tracer) and prints, of the vertices' splats relative to their pixels' values: how many
vertices a photon makes, the share of them that splat anything, the share of the total carried by the largest
0.1 % and 1 % of the nonzero splats, and per pixel the number of nonzero splats and the share of the largest
(medians over the pixels with any). Why the windows found little to move: docs/multiple-scattering.md, "Weight
windows for the light tracer". Usage:

    .venv/bin/python scripts/pilot_splats.py fig5 --width 90 [--out F.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def summary(records: np.ndarray, image: np.ndarray, photons: int) -> dict:
    from groundtruth.estimators.weight_window import relative_contributions
    rel = relative_contributions(records, image)
    nz = np.sort(rel[rel > 0])[::-1]
    share = np.cumsum(nz) / nz.sum()
    pix = records[rel > 0, 7].astype(np.int64)
    n = np.bincount(pix, minlength=image.shape[0] * image.shape[1])
    tot = np.bincount(pix, rel[rel > 0], minlength=n.size)
    top = np.zeros(n.size)
    np.maximum.at(top, pix, rel[rel > 0])
    hit = n > 0
    return {"photons": photons, "vertices_per_photon": len(records) / photons,
            "splatting_vertices": float(np.mean(rel > 0)),
            "share_of_largest_0.1pct": float(share[max(0, int(0.001 * nz.size) - 1)]),
            "share_of_largest_1pct": float(share[max(0, int(0.01 * nz.size) - 1)]),
            "pixels_with_splats": int(hit.sum()), "pixels": int(n.size),
            "splats_per_pixel_median": float(np.median(n[hit])),
            "largest_splat_share_median": float(np.median(top[hit] / tot[hit]))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene")
    ap.add_argument("--width", type=int, default=90)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args(argv)
    from groundtruth.backend import use_variant
    use_variant("llvm_ad_rgb")
    import scene
    from experiments.presets import load_scene
    from experiments.provenance import provenance
    from groundtruth.equiangular import equiangular_scene, scene_options
    from groundtruth.estimators.weight_window import PILOT_PHOTONS, PILOT_SPP, pilot_walks, seed_of_pilot
    from groundtruth.mitsuba_scene import render_moments
    from groundtruth.volume import converged_cloud
    s = load_scene(args.scene)
    cam = s.camera
    w, h = args.width, max(1, round(args.width * cam.height / cam.width))
    storm = scene.build_storm(s)
    if not storm.n_metaballs:
        ap.error(f"scene {args.scene} has no cloud: the light tracer's windows have nothing to learn")
    vol = converged_cloud(storm)[0]
    mscene, keep = equiangular_scene(storm, vol, scattering="multiple", width=w, height=h, spp=PILOT_SPP,
                                     sampling="vpl", options=scene_options(storm, vol, "vpl"))
    # the pilot of a reference with seed 0, as groundtruth.equiangular.equiangular_scene walks it
    path_traced = render_moments(mscene, PILOT_SPP, seed_of_pilot(0, 0))[0]
    records, image = pilot_walks(keep[0], path_traced, storm.scene.camera, w, h, 0)
    out = {"scene": s.name, "scene_hash": storm.hash, "width": w, "height": h,
           **summary(records, image, PILOT_PHOTONS),
           "provenance": provenance([".venv/bin/python", "scripts/pilot_splats.py", *sys.argv[1:]])}
    print(json.dumps({k: v for k, v in out.items() if k != "provenance"}, indent=1))
    if args.out:
        from scene.atomic import write_json
        write_json(args.out, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
