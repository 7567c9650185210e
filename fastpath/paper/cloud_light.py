"""Light reaching the cloud's metaballs from the point sources (paper §4.2, Eqs. 9–12).

For each source k the octree cut of Eq. (12) (:mod:`fastpath.paper.lod`) lists the
metaballs used for it; a transmittance kernel (:mod:`fastpath.paper.transmittance`)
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
S_j (1 − α_j) (:mod:`fastpath.paper.cloud_view`).

1/r² is singular for a source inside a metaball; r² is bounded below by
R_j²/3, the metaball-mean of 1/d² for a source at the centre of a uniform
ball (3/R²), so a metaball containing a source stays finite.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from scene import Storm

from fastpath.paper import lod
from fastpath.beyond.multiple_scattering import OctaveSettings, octave_factor
from fastpath.paper.octree import Octree


@dataclass
class CloudLight:
    """Per-leaf source terms and what it took to get them."""

    source_term: np.ndarray
    """(M, 3) S_j in leaf (Morton) order, W km⁻² sr⁻¹."""
    cut_sizes: list[int]
    """Metaballs used per source (Σ = the transmittance evaluations)."""
    times: dict[str, float] = field(default_factory=dict)
    """Seconds: 'lod' (Eq. 12 cuts), 'transmittance' (the kernel), 'gather' (Eq. 9 and the sum)."""
    transport: "LightTransport | None" = None
    """The cuts and optical depths it used (for reuse by later frames)."""


def select_cuts(tree: Octree, storm: Storm, epsilon: float) -> list[lod.Cut]:
    """The Eq. (12) cut of every source (ε ≤ 0: every leaf for every source)."""
    return [lod.select(tree, p, i, epsilon) for p, i in zip(storm.sources.position, storm.sources.intensity)]


@dataclass(frozen=True)
class IncidentLight:
    """Eq. (9) at every cut node of every source, concatenated and sorted by level: what the eye does not change.

    Row i is one (source, cut node) pair; with the eye only the phase
    p_HG(cos θ) is left to evaluate (:func:`gather_incident`).
    """

    level: np.ndarray
    """(N,) octree level of the node (non-decreasing)."""
    node: np.ndarray
    """(N,) index of the node within its level."""
    start: np.ndarray
    """(N,) first leaf the node covers."""
    count: np.ndarray
    """(N,) leaves it covers."""
    centres: np.ndarray
    """(N, 3) float32 node centres, km."""
    direction: np.ndarray
    """(N, 3) float32 unit vectors source → node (0 for a source at the centre)."""
    irradiance: np.ndarray
    """(N, 3) float32 I_k exp(−σ_air r) / r², W km⁻², before the cloud (Eq. 9; r² floored at R²/3)."""
    tau: np.ndarray
    """(N,) float32 τ_kj, the cloud's optical depth from the source to the node (Eq. 10)."""
    source: np.ndarray
    """(N,) index of the pair's point source."""
    floored: np.ndarray
    """(N,) float32 r² / max(r², R²/3): how much the floor on r² lowered ``irradiance`` (1 for a source
    outside the node's metaball; for the power the node takes from the beam, :mod:`fastpath.beyond.cloud_diffusion`)."""
    buildup: np.ndarray
    """(N, 3) float32 the air's buildup factor B(σ_t r) included in ``irradiance`` (1 without one:
    :func:`incident_light`)."""


def incident_light(storm: Storm, cuts: list[lod.Cut], taus: list[np.ndarray], buildup=None) -> IncidentLight:
    """The camera-independent factors of the gather (Eq. 9) for every source's cut. ``buildup``
    (:class:`fastpath.beyond.glow_transport.AirBuildup`, beyond the paper) multiplies Eq. (9)'s I_k e^{−σ_t r} / r²
    by the air's buildup factor B(σ_t r): the light the air scatters on the way that still reaches the node
    (None: the direct light only, the paper's)."""
    sig = storm.air.sigma_t.astype(np.float32)
    parts = []
    for k, (s, I, cut, tau) in enumerate(zip(storm.sources.position, storm.sources.intensity, cuts, taus)):
        d = (cut.centres - s).astype(np.float32)                          # source → node
        r2 = np.einsum("ij,ij->i", d, d)
        u = d / np.sqrt(r2 + np.float32(1e-30))[:, None]
        r2f = np.maximum(r2, (cut.radius ** 2 / 3.0).astype(np.float32))  # see the module docstring
        E = I.astype(np.float32)[None, :] * np.exp(-np.sqrt(r2f)[:, None] * sig[None, :]) / r2f[:, None]
        B = (buildup(np.sqrt(r2f)).astype(np.float32) if buildup is not None
             else np.ones((len(r2f), 3), dtype=np.float32))
        parts.append((cut.level, cut.node, cut.start, cut.count, cut.centres.astype(np.float32), u, E * B,
                      tau.astype(np.float32), np.full(len(tau), k, dtype=np.int32), (r2 / r2f).astype(np.float32), B))
    cat = [np.concatenate([p[i] for p in parts]) if parts else np.zeros(0) for i in range(11)]
    order = np.argsort(cat[0], kind="stable")
    return IncidentLight(*(c[order] for c in cat))


def gather_incident(tree: Octree, storm: Storm, inc: IncidentLight, eye: np.ndarray,
                    needed: np.ndarray | None = None, octaves: OctaveSettings | None = None) -> np.ndarray:
    """S_j = ω_c Σ_k I_kj p_HG(cos θ_kj) per leaf (M, 3), W km⁻² sr⁻¹, from :class:`IncidentLight`.

    Each (source, node) term is evaluated at the node's own centre and summed
    into its level's array; one push-down at the end adds every level's sums
    to the leaves below (a leaf in a cut is its own node, so ε = 0 is exact
    per leaf). Children thus inherit their parent's light *and* phase, the
    paper's "set to the same value of their parent metaball". ``needed``
    (bool per leaf) skips the nodes that cover no needed leaf; the other
    leaves' S_j are then 0. ``octaves`` replaces e^{−τ} p_HG by the octave sum of
    :mod:`fastpath.beyond.multiple_scattering` (None: the paper's single scattering).
    """
    g = float(storm.cloud.g)
    level, node, centres, u, E, tau = inc.level, inc.node, inc.centres, inc.direction, inc.irradiance, inc.tau
    if needed is not None:
        csum = np.concatenate([[0], np.cumsum(needed)])
        keep = csum[inc.start + inc.count] > csum[inc.start]
        level, node, centres, u, E, tau = level[keep], node[keep], centres[keep], u[keep], E[keep], tau[keep]
    e = np.asarray(eye, dtype=np.float32)[None, :] - centres               # node → eye
    cos = np.einsum("ij,ij->i", u, e) / np.sqrt(np.einsum("ij,ij->i", e, e) + np.float32(1e-30))
    val = E * octave_factor(tau, cos, g, octaves)[:, None]                   # Eq. (9) × p_HG
    bounds = np.searchsorted(level, np.arange(len(tree.levels) + 1))
    S = np.zeros((len(tree.leaves), 3), dtype=np.float64)
    for l in range(len(tree.levels)):
        a, b = bounds[l], bounds[l + 1]
        if a == b:
            continue
        n_l = len(tree.levels[l])
        acc = np.stack([np.bincount(node[a:b], weights=val[a:b, c], minlength=n_l) for c in range(3)], axis=1)
        S += acc if l == 0 else np.repeat(acc, tree.levels[l].count, axis=0)
    return S * storm.cloud.albedo[None, :]


def gather(tree: Octree, storm: Storm, cuts: list[lod.Cut], taus: list[np.ndarray], eye: np.ndarray,
           needed: np.ndarray | None = None, octaves: OctaveSettings | None = None) -> np.ndarray:
    """S_j from the per-cut optical depths (:func:`incident_light` then :func:`gather_incident`), NumPy,
    at a cost ∝ the cuts."""
    return gather_incident(tree, storm, incident_light(storm, cuts, taus), eye, needed, octaves)


@dataclass
class LightTransport:
    """The camera-independent part of the cloud lighting: each source's cut and optical depths (Eqs. 10, 12)."""

    cuts: list[lod.Cut]
    taus: list[np.ndarray]
    times: dict[str, float]
    incident: IncidentLight | None = None
    """The gather's camera-independent factors, kept when the transport is reused across frames."""


def light_transport(tree: Octree, storm: Storm, kernel, epsilon: float) -> LightTransport:
    """Cuts (Eq. 12) and the kernel's optical depths (Eq. 10) of every source: what does not depend on the eye."""
    times = {}
    t0 = time.perf_counter()
    cuts = select_cuts(tree, storm, epsilon)
    times["lod"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    taus = kernel.optical_depth(storm.sources.position, cuts, storm.cloud.kappa)
    times["transmittance"] = time.perf_counter() - t0
    return LightTransport(cuts, taus, times)


def light_cloud(tree: Octree, storm: Storm, kernel, eye: np.ndarray, epsilon: float,
                transport: LightTransport | None = None, needed: np.ndarray | None = None,
                octaves: OctaveSettings | None = None, buildup=None) -> CloudLight:
    """Cuts, transmittance and source terms for every leaf: the cloud-lighting stage.

    ``transport`` reuses the cuts and optical depths of an earlier frame (the
    lights have not moved; their times are then reported as 0); ``needed``
    restricts the gather (:func:`gather`); ``buildup``: see :func:`incident_light` (a reused transport keeps
    the incident light it was made with).
    """
    fresh = transport is None
    transport = light_transport(tree, storm, kernel, epsilon) if fresh else transport
    times = dict(transport.times) if fresh else {k: 0.0 for k in transport.times}
    t0 = time.perf_counter()
    if transport.incident is None:
        transport.incident = incident_light(storm, transport.cuts, transport.taus, buildup)
    S = gather_incident(tree, storm, transport.incident, eye, needed, octaves)
    times["gather"] = time.perf_counter() - t0
    return CloudLight(source_term=S, cut_sizes=[len(c) for c in transport.cuts], times=times, transport=transport)

