"""The ground pass (Fig. 7's terrain): an opaque Lambertian square lit by the point sources, radiance
W km⁻² sr⁻¹ (:mod:`fastpath.beyond.ground`).

Each source lights the ground through the air and, one number per source, through the cloud's transmittance
straight down from it (Eq. 10 to the point below it: the cloud's shadow on the ground). The ground lies behind
every metaball (the cloud is above it), so its layer is times the cloud's transmittance along the pixel ray
and added to ``view``: what the reference sees, all but the strokes.
"""

from __future__ import annotations

import time

import numpy as np

from fastpath.beyond.ground import render_ground
from .cloud import eye_tau
from .frame import FrameContext


class GroundPass:
    """The ``ground`` layer, added to ``view`` (``times["ground"]``, ``info["ground_source_visibility_mean"]``)."""

    name = "ground"

    def applies(self, fc: FrameContext) -> bool:
        return fc.storm.scene.ground.enabled

    def run(self, fc: FrameContext) -> None:
        t0 = time.perf_counter()
        storm, g, src = fc.storm, fc.storm.scene.ground, fc.storm.sources
        below = src.position.copy()
        below[:, 2] = g.height
        vis = np.exp(-eye_tau(storm, fc.kernel, src.position, below)) if fc.has_cloud else np.ones(len(src))
        ground = render_ground(fc.gl, fc.cam, fc.width, fc.height, g, storm.air.sigma_t, src.position,
                               src.intensity * vis[:, None], scene=storm.scene)
        fc.layers["ground"] = ground * fc.cloud_transmittance[..., None]
        fc.layers["view"] = fc.layers["view"] + fc.layers["ground"]
        fc.gl.finish()
        fc.times["ground"] = time.perf_counter() - t0
        fc.info["ground_source_visibility_mean"] = float(vis.mean()) if len(vis) else 1.0
