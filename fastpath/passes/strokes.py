"""The strokes pass: the lightning channels themselves (paper §3), radiance W km⁻² sr⁻¹.

Each segment is a screen-space quad of its width with radiance I / width (so its power does not depend on the
width; :mod:`fastpath.paper.strokes`), attenuated by the air and by the cloud between its midpoint and the eye
(Eq. 10 along the eye ray, :func:`.cloud.eye_tau`). The composite is ``view + strokes``.
"""

from __future__ import annotations

import time

import numpy as np

from fastpath.paper.strokes import render_strokes
from .cloud import eye_tau
from .frame import FrameContext


class StrokesPass:
    """The ``strokes`` layer (``times["strokes"]``)."""

    name = "strokes"

    def applies(self, fc: FrameContext) -> bool:
        return True

    def run(self, fc: FrameContext) -> None:
        t0 = time.perf_counter()
        storm = fc.storm
        seg = storm.segments
        mid = 0.5 * (seg.p0 + seg.p1)
        tau = eye_tau(storm, fc.kernel, fc.eye, mid) if fc.has_cloud else np.zeros(len(mid))
        fc.layers["strokes"] = render_strokes(fc.gl, seg, fc.cam, storm.air.sigma_t, fc.width, fc.height,
                                              transmittance=np.exp(-tau))
        fc.gl.finish()
        fc.times["strokes"] = time.perf_counter() - t0
