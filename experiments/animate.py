"""``animate``: the fast path along the scene's camera path (paper §4.3), frame by frame.

Writes ``frame-NNNN.exr`` (the composite, radiance W km⁻² sr⁻¹) and a
tone-mapped ``frame-NNNN.png`` per frame (one exposure for the whole run:
1 / the 99th-percentile luminance of frame 0), and ``frames.json`` with the
cameras and per-frame stage times. The storm is built once; every frame
reuses its precomputations (glow table, octree, density volume) and the
camera-independent cloud lighting (the lights do not move; the phase toward
the eye is gathered per frame). ``--c-dist``/``--c-ang`` draw the cloud with
the hierarchical impostors of §4.3. Resumable: frames already written are kept, a
finished run does nothing (``--force`` redoes it); files are written
atomically.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

import scene
from scene.atomic import write_json, write_via
from scene.camera import camera_path
from scene.colour_space import to_display
from scene.exr import read_exr, write_exr

from .provenance import provenance


def _write_png(path: Path, rgb01: np.ndarray) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    write_via(path, lambda p: plt.imsave(p, np.clip(rgb01, 0.0, 1.0), format="png"))


def run(s: scene.Scene, out: Path, frames: int | None = None, force: bool = False, device: str = "auto",
        width: int | None = None, height: int | None = None, impostors=None) -> dict:
    """``impostors``: :class:`fastpath.impostors.ImpostorSettings` to draw the cloud with the hierarchical
    impostors of §4.3 (None: every leaf). A resumed run starts a new texture cache at its first frame."""
    from fastpath.renderer import FastRenderer

    if frames is not None:
        s = scene.with_overrides(s, {"animation.frames": frames})
    if not s.animation.keyframes:
        raise ValueError(f"scene {s.name!r} has no camera path: give [[animation.keyframes]] (at least two)")
    cams = camera_path(s)
    storm = scene.build_storm(s)
    out.mkdir(parents=True, exist_ok=True)
    index = out / "frames.json"
    done = json.loads(index.read_text())["frames"] if index.exists() and not force else []
    done = {f["frame"]: f for f in done if (out / f["exr"]).is_file()}
    r = None
    exposure = None
    rows = []
    t_all = time.perf_counter()
    for i, cam in enumerate(cams):
        exr = out / f"frame-{i:04d}.exr"
        if i in done:
            rows.append(done[i])
            if exposure is None:
                exposure = done[i]["exposure"]
            continue
        if r is None:
            r = FastRenderer(device=device)
            r.render(storm, width or cam.width, height or cam.height, camera=cams[0], reuse_lighting=True)  # warm
            cache = None if impostors is None else r.impostor_cache(impostors, cam, height or cam.height)
        frame = r.render(storm, width or cam.width, height or cam.height, camera=cam, reuse_lighting=True,
                         impostors=cache)
        img = frame.composite
        if exposure is None:
            first = img if i == 0 else read_exr(out / "frame-0000.exr")[0]
            p = float(np.percentile(first.mean(axis=-1), 99))
            exposure = 1.0 / p if p > 0 else 1.0
        write_exr(exr, img, metadata={"scene_hash": storm.hash, "frame": str(i)})
        _write_png(exr.with_suffix(".png"), to_display(img, exposure))
        rows.append({"frame": i, "exr": exr.name, "position": list(cam.position), "look_at": list(cam.look_at),
                     "times_s": frame.times, "exposure": exposure,
                     **({"impostors": frame.info["impostors"]} if cache is not None else {})})
        write_json(index, {"scene": s.name, "frames": rows})
        print(f"frame {i + 1}/{len(cams)}: {frame.times['total'] * 1e3:.0f} ms", file=sys.stderr)
    res = {"scene": s.name, "scene_hash": storm.hash, "frames": rows, "n_frames": len(cams),
           "impostors": None if impostors is None else vars(impostors),
           "total_render_s": float(sum(f["times_s"]["total"] for f in rows)),
           "wall_s_this_run": time.perf_counter() - t_all,
           "command": "python -m " + " ".join(["experiments"] + sys.argv[1:]), "provenance": provenance()}
    write_json(index, res)
    scene.save(s, out / "scene.toml")
    return res
