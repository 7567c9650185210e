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
    """S_j from the per-cut optical depths, at a cost ∝ the cuts (NumPy).

    Each cut node's term I_kj p_HG(cos θ_kj) is evaluated at the node's own
    centre and summed into its level's array; one push-down at the end adds
    every level's sums to the leaves below (a leaf in a cut is its own node,
    so ε = 0 is exact per leaf). Children thus inherit their parent's light
    *and* phase, the paper's "set to the same value of their parent metaball".
    """
    eye = np.asarray(eye, dtype=np.float64)
    g = float(storm.cloud.g)
    hg_a, hg_b, hg_c = np.float32((1 - g * g) / (4 * np.pi)), np.float32(1 + g * g), np.float32(2 * g)
    sig = storm.air.sigma_t.astype(np.float32)
    acc = [np.zeros((len(lv), 3), dtype=np.float32) for lv in tree.levels]
    for s, I, cut, tau in zip(storm.sources.position, storm.sources.intensity, cuts, taus):
        d = (cut.centres - s).astype(np.float32)                          # source → node
        e = (eye - cut.centres).astype(np.float32)                        # node → eye
        r2 = np.einsum("ij,ij->i", d, d)
        cos = np.einsum("ij,ij->i", d, e) / np.sqrt(r2 * np.einsum("ij,ij->i", e, e) + np.float32(1e-30))
        r2 = np.maximum(r2, (cut.radius ** 2 / 3.0).astype(np.float32))  # see the module docstring
        den = hg_b - hg_c * cos
        w = hg_a / (den * np.sqrt(den) * r2)                              # p_HG / r²
        # Eq. (9) × phase: I_k exp(−τ − σ_air r) / r² p_HG(cos θ)
        val = (I.astype(np.float32)[None, :] * np.exp(-tau.astype(np.float32)[:, None] - np.sqrt(r2)[:, None] * sig[None, :])
               * w[:, None])
        if cut.level.max(initial=0) == 0:
            acc[0][cut.node] += val  # a cut holds every node once: plain fancy-index addition is safe
            continue
        for l in np.unique(cut.level):
            m = cut.level == l
            acc[l][cut.node[m]] += val[m]
    S = acc[0]
    for l in range(1, len(acc)):
        if acc[l].any():
            S = S + np.repeat(acc[l], tree.levels[l].count, axis=0)
    return S.astype(np.float64) * storm.cloud.albedo[None, :]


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
