"""The NumPy oracle of :mod:`fastpath.paper.cloud_view` (the tests compare its GL pass with it)."""

from __future__ import annotations

import numpy as np
from scene import CameraSpec


def view_oracle(cam: CameraSpec, width: int, height: int, centres: np.ndarray, q: np.ndarray, radius: float,
                source_term: np.ndarray, kappa: float, sigma_air: np.ndarray, glow=None) -> tuple[np.ndarray, np.ndarray]:
    """NumPy oracle of :func:`render_view` (exact chords, same back-to-front order): radiance and transmittance.

    ``glow`` is ``(table, positions, intensities)`` or None; each source's glow
    is split at the pixel's mean extinction depth t̄ and the part beyond it
    attenuated by the cloud's transmittance, as in the GL pass
    (:func:`fastpath.paper.glow_table.glow_between_lookup`).
    """
    from scene.camera import pixel_directions
    from scene.field import segment_integral

    from fastpath.paper.glow_table import glow_between_lookup

    eye = np.asarray(cam.position, dtype=np.float64)
    scaled = type(cam)(**{**vars(cam), "width": width, "height": height}) if (width, height) != (cam.width, cam.height) else cam
    dirs = pixel_directions(scaled).reshape(-1, 3)
    rel = centres - eye
    dist = np.linalg.norm(rel, axis=1)
    t = dirs @ rel.T                                               # (P, M)
    b = np.sqrt(np.maximum(dist[None, :] ** 2 - t * t, 0.0))
    tau = kappa * q[None, :] * segment_integral(b, -t, np.inf, radius)
    alpha = np.exp(-tau)
    emit = source_term[None, :, :] * (1.0 - alpha)[..., None] * np.exp(-dist[None, :, None] * sigma_air)
    # transmittance in front of each metaball: product of α of the nearer ones (ties: the GL order)
    order = np.argsort(-dist, kind="stable")
    a_sorted = alpha[:, order]                                     # far → near
    front = np.concatenate([np.cumprod(a_sorted[:, ::-1], axis=1)[:, ::-1][:, 1:], np.ones((len(dirs), 1))], axis=1)
    L = np.einsum("pm,pmc->pc", front, emit[:, order, :])
    Tc = np.prod(alpha, axis=1)
    if glow is not None:
        table, pos, inten = glow
        D = np.einsum("pm,pm->p", front * (1.0 - a_sorted), np.broadcast_to(dist[order], a_sorted.shape))
        cloudy = Tc <= 0.999999
        tbar = np.where(cloudy, D / np.maximum(1.0 - Tc, 1e-30), 1e30)
        for xk, ik in zip(pos, inten):
            L += (glow_between_lookup(table, eye, dirs, xk, ik, 0.0, tbar)
                  + np.where(cloudy, Tc, 1.0)[:, None] * glow_between_lookup(table, eye, dirs, xk, ik, tbar, 1e30))
    return L.reshape(height, width, 3), Tc.reshape(height, width)
