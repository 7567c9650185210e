"""The fast path's units of work as executor tasks (:mod:`experiments.executors`): scenes in, arrays out.

A worker process keeps one :class:`fastpath.renderer.FastRenderer` (its GL
context and per-storm precomputations) for all the tasks it runs.
"""

from __future__ import annotations

import numpy as np

_RENDERERS: dict = {}


def _renderer(device: str):
    from fastpath.renderer import FastRenderer
    if device not in _RENDERERS:
        _RENDERERS[device] = FastRenderer(device=device)
    return _RENDERERS[device]


def fastpath_point(s, width: int, height: int, device: str = "auto") -> dict:
    """One sweep point: the scene rendered after a warm-up of its own settings. Returns the ``view`` and
    ``transmittance`` layers (float32 (H, W, 3)), the stage times and the frame's info."""
    import scene
    st = scene.build_storm(s)
    r = _renderer(device)
    r.render(st, width, height)  # warm: this value's table, shaders
    f = r.render(st, width, height)
    return {"view": np.asarray(f.layers["view"], dtype=np.float32),
            "transmittance": np.asarray(f.layers["transmittance"], dtype=np.float32),
            "times": f.times, "info": f.info}


_WARM: set = set()


def animation_frame(s, i: int, width: int | None, height: int | None, device: str = "auto") -> dict:
    """Frame ``i`` of the scene's camera path, with the flashes lit at its time (none lit: the sky and the sun
    alone, or a black frame where there are none; :func:`scene.flashes.frame_storm`). Returns the composite
    (float32 (H, W, 3)), the stage times, the frame's info and the lit flashes. A worker warms its renderer once
    per storm and reuses the camera-independent cloud lighting across its frames."""
    from scene.camera import camera_path
    from scene.flashes import frame_storm, schedule
    cam = camera_path(s)[i]
    flashes = schedule(s)
    w, h = width or cam.width, height or cam.height
    lit = [k for k, f in enumerate(flashes) if f.lit(i / s.flashes.fps)]
    st = frame_storm(s, i, flashes)
    if st is None:  # no flash lit and no sky: nothing emits at night
        return {"image": np.zeros((h, w, 3), dtype=np.float32), "times": {"total": 0.0}, "info": {}, "lit": lit}
    r = _renderer(device)
    if (st.physical_hash, w, h) not in _WARM:
        r.render(st, w, h, camera=cam, reuse_lighting=True)  # warm: table, octree, volume, lighting
        _WARM.add((st.physical_hash, w, h))
    f = r.render(st, w, h, camera=cam, reuse_lighting=True)
    return {"image": np.asarray(f.composite, dtype=np.float32), "times": f.times, "info": f.info, "lit": lit}
