"""The fast path's units of work as executor tasks (:mod:`experiments.executors`): plain data in and out.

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


def fastpath_point(scene_text: str, width: int, height: int, device: str = "auto") -> dict:
    """One sweep point: the scene rendered after a warm-up of its own settings. Returns the ``view`` and
    ``transmittance`` layers (float32 (H, W, 3)), the stage times and the frame's info."""
    import scene
    st = scene.build_storm(scene.loads(scene_text))
    r = _renderer(device)
    r.render(st, width, height)  # warm: this value's table, shaders
    f = r.render(st, width, height)
    return {"view": np.asarray(f.layers["view"], dtype=np.float32),
            "transmittance": np.asarray(f.layers["transmittance"], dtype=np.float32),
            "times": f.times, "info": f.info}
