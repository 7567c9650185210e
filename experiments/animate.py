"""``animate``: the fast path along the scene's camera path (paper §4.3), frame by frame.

Writes ``frame-NNNN.exr`` (the composite, radiance W km⁻² sr⁻¹) and a
tone-mapped ``frame-NNNN.png`` per frame (one exposure for the whole run, set by the
frames with lightning: :func:`_run_exposure`),
``animation.gif`` and ``animation.mp4`` (all frames at the scene's ``flashes.fps``), and
``frames.json`` with the cameras and per-frame stage times. With
``[flashes]`` (Fig. 7's flight simulation) each frame's strokes are the
flashes lit at its time (:mod:`scene.flashes`); a frame with none shows the sky's and the sun's light alone
(black where the scene has neither). The storm is built once; every frame
reuses its precomputations (glow table, octree, density volume) and the
camera-independent cloud lighting (the lights do not move; the phase toward
the eye is gathered per frame). ``--c-dist``/``--c-ang`` draw the cloud with
the hierarchical impostors of §4.3. Resumable: frames already written are kept, a
finished run does nothing (``--force`` redoes it); files are written
atomically.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

import scene
from scene.integrity import read_json
from scene.atomic import write_json, write_via
from scene.camera import camera_path
from scene.colour_space import to_display
from scene.exr import write_exr
from scene.flashes import frame_storm, schedule

from .provenance import provenance


def _write_png(path: Path, rgb01: np.ndarray) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    write_via(path, lambda p: plt.imsave(p, np.clip(rgb01, 0.0, 1.0), format="png"))


def _write_gif(path: Path, pngs: list[Path], fps: float) -> None:
    """The frames as one looping GIF at ``fps`` (Pillow, matplotlib's own dependency)."""
    from PIL import Image
    images = [Image.open(p).convert("RGB") for p in pngs]
    write_via(path, lambda p: images[0].save(p, format="GIF", save_all=True, append_images=images[1:],
                                            duration=max(int(round(1000.0 / fps)), 20), loop=0))


def _write_mp4(path: Path, pngs: list[Path], fps: float) -> None:
    """The frames as an H.264 MP4 at ``fps`` (imageio-ffmpeg's bundled ffmpeg; yuv420p, so even sizes: an
    odd width or height is padded by one black pixel)."""
    import imageio_ffmpeg
    from PIL import Image
    images = [np.asarray(Image.open(p).convert("RGB")) for p in pngs]
    h, w = images[0].shape[:2]
    H, W = h + h % 2, w + w % 2

    def write(p: Path) -> None:
        gen = imageio_ffmpeg.write_frames(str(p), (W, H), fps=float(fps), codec="libx264", pix_fmt_out="yuv420p",
                                          macro_block_size=1, output_params=["-f", "mp4"])
        gen.send(None)
        for im in images:
            frame = np.zeros((H, W, 3), dtype=np.uint8)
            frame[:h, :w] = im
            gen.send(np.ascontiguousarray(frame))
        gen.close()
    write_via(path, write)


def _frame_image(out: Path, row: dict) -> np.ndarray:
    from scene.exr import read_exr
    return read_exr(out / row["exr"])[0]


def _run_exposure(out: Path, rows: dict, flashes: bool) -> float:
    """One exposure for the run: 1 / the median over the frames with lightning (every frame without
    ``[flashes]``) of their 99th-percentile luminance, so the flashes set the white and the sky-lit frames
    between them keep their brightness relative to it. Each frame's percentile is kept in its row (a row
    from an older run without one is read back once)."""
    for row in rows.values():
        if "p99_luminance" not in row:
            row["p99_luminance"] = float(np.percentile(_frame_image(out, row).mean(axis=-1), 99))
    lit = [r["p99_luminance"] for r in rows.values() if (r.get("flashes_lit") or not flashes)]
    lit = [p for p in lit if p > 0]
    return 1.0 / float(np.median(lit)) if lit else 1.0


def run(s: scene.Scene, out: Path, frames: int | None = None, force: bool = False, device: str = "auto",
        width: int | None = None, height: int | None = None, impostors=None, executor=None) -> dict:
    """``impostors``: :class:`scene.ImpostorSettings` to draw the cloud with the hierarchical
    impostors of §4.3 (None: every leaf). A resumed run starts a new texture cache at its first frame.
    ``executor`` (:mod:`experiments.executors`) renders the frames as tasks (None: in this process);
    frames with impostors depend on the frames before them and are always rendered here, in order."""
    from .executors import InlineExecutor, Task
    from .tasks import animation_frame

    if frames is not None:
        s = scene.with_overrides(s, {"animation.frames": frames})
    if not s.animation.keyframes:
        raise ValueError(f"scene {s.name!r} has no camera path: give [[animation.keyframes]] (at least two)")
    cams = camera_path(s)
    flashes = schedule(s)
    storm = scene.build_storm(s)
    out.mkdir(parents=True, exist_ok=True)
    index = out / "frames.json"
    done = (read_json(index) or {}).get("frames", []) if not force else []
    done = {f["frame"]: f for f in done if (out / f["exr"]).is_file()}
    rows = dict(done)
    t_all = time.perf_counter()
    if impostors is not None:
        results = _with_impostors(s, cams, flashes, done, width, height, device, impostors)
        executor = None
    else:
        tasks = [Task(f"frame-{i:04d}", animation_frame, (s, i, width, height, device))
                 for i in range(len(cams)) if i not in done]
        results = (executor or InlineExecutor()).run(tasks)
    fresh = {}  # this run's frames: their images, kept for their PNGs
    for task, res in results:
        i = int(task.key.split("-")[1])
        cam = cams[i]
        exr = out / f"frame-{i:04d}.exr"
        write_exr(exr, res["image"], metadata={"scene_hash": storm.hash, "frame": str(i)})
        rows[i] = {"frame": i, "exr": exr.name, "position": list(cam.position), "look_at": list(cam.look_at),
                   "times_s": res["times"], "exposure": None,
                   "p99_luminance": float(np.percentile(np.asarray(res["image"]).mean(axis=-1), 99)),
                   **({"flashes_lit": res["lit"]} if flashes else {}),
                   **({"impostors": res["info"]["impostors"]} if "impostors" in res["info"] else {})}
        fresh[i] = res["image"]
        write_json(index, {"scene": s.name, "frames": [rows[k] for k in sorted(rows)]})
        print(f"frame {i + 1}/{len(cams)}: {res['times']['total'] * 1e3:.0f} ms"
              + (f", flashes lit {res['lit']}" if flashes else ""), file=sys.stderr)
    exposure = _run_exposure(out, rows, bool(flashes))
    for i in sorted(rows):
        if i in fresh or not (out / f"frame-{i:04d}.png").is_file() or rows[i].get("exposure") != exposure:
            img = fresh[i] if i in fresh else _frame_image(out, rows[i])
            _write_png(out / f"frame-{i:04d}.png", to_display(img, exposure))
        rows[i]["exposure"] = exposure
    rows = [rows[k] for k in sorted(rows)]
    gif = out / "animation.gif"
    _write_gif(gif, [out / f"frame-{i:04d}.png" for i in range(len(cams))], s.flashes.fps)
    mp4 = out / "animation.mp4"
    _write_mp4(mp4, [out / f"frame-{i:04d}.png" for i in range(len(cams))], s.flashes.fps)
    res = {"scene": s.name, "scene_hash": storm.hash, "frames": rows, "n_frames": len(cams),
           "fps": s.flashes.fps, "gif": gif.name, "mp4": mp4.name,
           "flashes": [{"start_s": f.start_s, "duration_s": f.duration_s, "start_km": list(f.stroke.start),
                        "ground_km": list(f.stroke.target)} for f in flashes],
           "impostors": None if impostors is None else vars(impostors),
           "total_render_s": float(sum(f["times_s"]["total"] for f in rows)),
           "executor": (executor or InlineExecutor()).describe(),
           "wall_s_this_run": time.perf_counter() - t_all,
           "command": "python -m " + " ".join(["experiments"] + sys.argv[1:]), "provenance": provenance()}
    write_json(index, res)
    scene.save(s, out / "scene.toml")
    return res


def _with_impostors(s, cams, flashes, done, width, height, device, impostors):
    """The frames drawn with impostors, in order, in this process: (task-like key, result) pairs."""
    from fastpath.renderer import FastRenderer

    from .executors import Task
    r = cache = None
    for i, cam in enumerate(cams):
        if i in done:
            continue
        w, h = width or cam.width, height or cam.height
        fstorm = frame_storm(s, i, flashes)
        lit = [k for k, f in enumerate(flashes) if f.lit(i / s.flashes.fps)]
        if fstorm is None:  # no flash lit and no sky: nothing emits at night
            res = {"image": np.zeros((h, w, 3), dtype=np.float32), "times": {"total": 0.0}, "info": {}, "lit": lit}
        else:
            if r is None:
                r = FastRenderer(device=device)
                r.render(fstorm, w, h, camera=cam, reuse_lighting=True)  # warm
                cache = r.impostor_cache(impostors, cam, h)
            frame = r.render(fstorm, w, h, camera=cam, reuse_lighting=True, impostors=cache)
            res = {"image": frame.composite, "times": frame.times, "info": frame.info, "lit": lit}
        yield Task(f"frame-{i:04d}", None), res
