"""The NumPy oracle of :mod:`fastpath.paper.impostors` (the tests compare its GL pass with it)."""

from __future__ import annotations

import numpy as np
from fastpath.paper.impostors import ViewPlan
from scene import CameraSpec


def impostor_view_oracle(cam: CameraSpec, width: int, height: int, vp: ViewPlan, leaves, source_term: np.ndarray,
                         kappa: float, sigma_air: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """NumPy oracle of the view pass with impostors made from this eye (fresh textures, no resampling):
    each impostor's leaves composited exactly per pixel (:func:`fastpath.oracles.cloud_view.view_oracle`), then the
    impostors and the direct leaves composited back to front by centre distance. Radiance and transmittance."""
    from fastpath.oracles.cloud_view import view_oracle

    eye = np.asarray(cam.position, dtype=np.float64)
    groups = [np.array([j]) for j in vp.direct_leaves]
    centres = [leaves.centres[j] for j in vp.direct_leaves]
    for j in vp.impostors:
        a, n = int(vp.cut.start[j]), int(vp.cut.count[j])
        groups.append(np.arange(a, a + n))
        centres.append(vp.cut.centres[j])
    order = np.argsort(-np.linalg.norm(np.asarray(centres).reshape(-1, 3) - eye, axis=1), kind="stable")
    L = np.zeros((height, width, 3))
    T = np.ones((height, width))
    for g in order:  # far to near: dst = src + T_g dst
        idx = groups[g]
        Lg, Tg = view_oracle(cam, width, height, leaves.centres[idx], leaves.q[idx], leaves.radius,
                             source_term[idx], kappa, sigma_air)
        L = Lg + Tg[..., None] * L
        T = Tg * T
    return L, T
