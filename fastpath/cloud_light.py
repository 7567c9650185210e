"""Light reaching the cloud's metaballs from the point sources (paper §4.2, Eqs. 9–12).

For each source k the octree cut of Eq. (12) (:mod:`fastpath.lod`) lists the
metaballs used for it; a transmittance kernel (:mod:`fastpath.transmittance`)
gives the optical depth τ from the source to each of them (Eq. 10), and

    I_kj(λ) = I_k(λ) exp(−τ_kj − σ_t,air(λ) r_kj) / r_kj²           # Eq. (9)

(the paper's Eq. 9 with the air's extinction, which the shared physical model
has everywhere). Leaves under a parent take the parent's I_kj (paper: "the
intensities of light reaching the child metaballs are set to the same value
of their parent metaball"). The source term of leaf j toward the eye is the
single-scattering radiance of an optically thick metaball,

    S_j(λ) = ω_c(λ) Σ_k I_kj(λ) p_HG(cos θ_kj),     W km⁻² sr⁻¹,

θ_kj the angle between the light's direction (source → leaf) and the view
direction (leaf → eye) at the leaf's own centre. A billboard then adds
S_j (1 − α_j) (:mod:`fastpath.cloud_view`).

1/r² is singular for a source inside a metaball; r² is bounded below by
R_j²/3, the metaball-mean of 1/d² for a source at the centre of a uniform
ball (3/R²), so a metaball containing a source stays finite.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from scene import Storm
from scene.optics import phase_hg

from . import lod
from .octree import Octree


@dataclass
class CloudLight:
    """Per-leaf source terms and what it took to get them."""

    source_term: np.ndarray
    """(M, 3) S_j in leaf (Morton) order, W km⁻² sr⁻¹."""
    cut_sizes: list[int]
    """Metaballs used per source (Σ = the transmittance evaluations)."""
    times: dict[str, float] = field(default_factory=dict)
    """Seconds: 'lod' (Eq. 12 cuts), 'transmittance' (the kernel), 'gather' (Eq. 9 and the sum)."""


def select_cuts(tree: Octree, storm: Storm, epsilon: float) -> list[lod.Cut]:
    """The Eq. (12) cut of every source (ε ≤ 0: every leaf for every source)."""
    return [lod.select(tree, p, i, epsilon) for p, i in zip(storm.sources.position, storm.sources.intensity)]


def gather(tree: Octree, storm: Storm, cuts: list[lod.Cut], taus: list[np.ndarray], eye: np.ndarray) -> np.ndarray:
    """S_j from the per-cut optical depths (NumPy, float32 per source, in place)."""
    leaves = tree.leaves
    M = len(leaves)
    origin = leaves.centres.mean(axis=0)  # float32 coordinates relative to the cloud's centre
    c = (leaves.centres - origin).astype(np.float32)
    e = (np.asarray(eye, dtype=np.float64) - leaves.centres)
    e /= np.linalg.norm(e, axis=1, keepdims=True)
    e = e.astype(np.float32)
    g = float(storm.cloud.g)
    hg_a, hg_b, hg_c = np.float32((1 - g * g) / (4 * np.pi)), np.float32(1 + g * g), np.float32(2 * g)
    S = np.zeros((M, 3), dtype=np.float32)
    w = np.empty((M, 3), dtype=np.float32)
    cos = np.empty(M, dtype=np.float32)
    inv = np.empty(M, dtype=np.float32)
    for s, cut, I_kj in zip(storm.sources.position, cuts, intensities(storm, cuts, taus)):
        np.subtract(c, (s - origin).astype(np.float32), out=w)                 # source → leaf
        np.einsum("ij,ij->i", w, w, out=inv)
        np.sqrt(inv, out=inv)
        np.einsum("ij,ij->i", w, e, out=cos)
        np.divide(cos, np.maximum(inv, np.float32(1e-12)), out=cos)          # cos θ_kj
        np.multiply(cos, -hg_c, out=cos)
        np.add(cos, hg_b, out=cos)                                            # 1 + g² − 2g cos θ
        np.sqrt(cos, out=inv)
        np.multiply(inv, cos, out=inv)
        np.divide(hg_a, inv, out=inv)                                         # p_HG(cos θ_kj)
        S += cut.to_leaves(I_kj.astype(np.float32)) * inv[:, None]
    return S.astype(np.float64) * storm.cloud.albedo[None, :]


def intensities(storm: Storm, cuts: list[lod.Cut], taus: list[np.ndarray]) -> list[np.ndarray]:
    """I_kj (Eq. 9) of every cut node, per source: (n_k, 3) irradiance at the node, W km⁻²."""
    out = []
    for s, I, cut, tau in zip(storm.sources.position, storm.sources.intensity, cuts, taus):
        r2 = np.maximum(np.sum((cut.centres - s) ** 2, axis=1), cut.radius ** 2 / 3.0)
        out.append(I[None, :] * np.exp(  # Eq. (9)
            -tau[:, None] - storm.air.sigma_t[None, :] * np.sqrt(r2)[:, None]) / r2[:, None])
    return out


def light_cloud(tree: Octree, storm: Storm, kernel, eye: np.ndarray, epsilon: float) -> CloudLight:
    """Cuts, transmittance and source terms for every leaf: the cloud-lighting stage."""
    times = {}
    t0 = time.perf_counter()
    cuts = select_cuts(tree, storm, epsilon)
    times["lod"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    taus = kernel.optical_depth(storm.sources.position, cuts, storm.cloud.kappa)
    times["transmittance"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    S = gather(tree, storm, cuts, taus, eye)
    times["gather"] = time.perf_counter() - t0
    return CloudLight(source_term=S, cut_sizes=[len(c) for c in cuts], times=times)


def source_term_oracle(storm: Storm, eye: np.ndarray, centres: np.ndarray, radius: float,
                       tau: np.ndarray) -> np.ndarray:
    """NumPy reference of S_j without LOD: ``tau[k, j]`` the optical depth from source k to metaball j."""
    S = np.zeros((len(centres), 3))
    to_eye = eye - centres
    to_eye /= np.linalg.norm(to_eye, axis=1, keepdims=True)
    for k, (s, I) in enumerate(zip(storm.sources.position, storm.sources.intensity)):
        d = centres - s
        r2 = np.maximum(np.sum(d * d, axis=1), radius ** 2 / 3.0)
        w = d / np.linalg.norm(d, axis=1, keepdims=True)
        S += (I[None, :] * np.exp(-tau[k][:, None] - storm.air.sigma_t * np.sqrt(r2)[:, None]) / r2[:, None]
              * phase_hg(np.sum(w * to_eye, axis=1), storm.cloud.g)[:, None])
    return S * storm.cloud.albedo
