"""Level of detail for cloud lighting: the octree cut of Eq. (12) per point source (paper §4.2).

For source k, a metaball of level l ≥ 1 is used for the intensity calculation
when

    max_λ I_k(λ) / r² < ε                                           # Eq. (12)

and otherwise its children are examined; the leaves (level 0) are used where
no ancestor qualifies. This is the paper's "coarsest level that satisfies
Condition (12)", searched top-down.

Our reading of r for a parent: the distance from the source to the nearest
point of the parent's bounding sphere, max(|c − s| − R_l, 0), so that the
condition holds for every child it stands for (Eq. 12 speaks of the energy
received by a metaball; at the centre of a large parent the condition could
pass while the parent contains the source). ε = 0 disables the LOD (every
source uses every leaf).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fastpath.paper.octree import Octree


@dataclass(frozen=True)
class Cut:
    """The metaballs used for one source: a cut of the octree, in leaf (Morton) order."""

    level: np.ndarray
    """(n,) octree level of each node."""
    node: np.ndarray
    """(n,) index of each node within its level."""
    centres: np.ndarray
    """(n, 3) centres, km."""
    q: np.ndarray
    """(n,) centre densities."""
    radius: np.ndarray
    """(n,) effective radii, km."""
    start: np.ndarray
    """(n,) first leaf covered (increasing)."""
    count: np.ndarray
    """(n,) leaves covered; Σ count = number of leaves."""

    def __len__(self) -> int:
        return len(self.q)

    def to_leaves(self, values: np.ndarray) -> np.ndarray:
        """Per-node ``values`` (n, ...) inherited by the leaves they cover (M, ...): children take their parent's value."""
        return np.repeat(values, self.count, axis=0)


def eq12_holds(centres: np.ndarray, radius, source: np.ndarray, imax: float, epsilon: float) -> np.ndarray:
    """Condition (12) at every node: max I_k / r² < ε with r to the nearest point of the node's sphere."""
    r = np.maximum(np.linalg.norm(centres - source, axis=-1) - radius, 0.0)
    if imax <= 0.0:  # a dark source (scene.storm.unlit): any cut serves, the coarsest is cheapest
        return np.ones(r.shape, dtype=bool)
    with np.errstate(divide="ignore"):
        return imax / (r * r) < epsilon


def select(tree: Octree, source: np.ndarray, intensity: np.ndarray, epsilon: float) -> Cut:
    """The cut of Eq. (12) for a source at ``source`` (km) with intensity I_k(λ) (W sr⁻¹, (3,))."""
    imax = float(np.max(intensity))
    if epsilon <= 0.0 or tree.depth == 0:
        return all_leaves(tree)
    return top_down(tree, lambda lv, nodes: eq12_holds(lv.centres[nodes], lv.radius, source, imax, epsilon))


def top_down(tree: Octree, holds, min_level: int = 1) -> Cut:
    """The cut of the coarsest nodes (level ≥ ``min_level``) for which ``holds(level, nodes)`` is true,
    searched from the root; leaves where no ancestor qualifies. ``holds`` returns a mask over ``nodes``."""
    chosen = []
    L = tree.depth
    active = np.arange(len(tree.levels[L]))
    for l in range(L, 0, -1):
        lv = tree.levels[l]
        ok = holds(lv, active) if l >= min_level else np.zeros(len(active), bool)
        chosen.append((l, active[ok]))
        refine = active[~ok]
        # children of the refined nodes: contiguous ranges in the level below
        cs, cc = lv.child_start[refine], lv.child_count[refine]
        active = np.repeat(cs - np.cumsum(cc) + cc, cc) + np.arange(cc.sum())
    chosen.append((0, active))
    return _cut(tree, chosen)


def all_leaves(tree: Octree) -> Cut:
    """The cut of every leaf (no LOD); it does not depend on the source, so the tree keeps it."""
    return tree.all_leaves_cut


def _cut(tree: Octree, chosen: list[tuple[int, np.ndarray]]) -> Cut:
    chosen = [(l, n) for l, n in chosen if len(n)]
    lv = [tree.levels[l] for l, _ in chosen]
    start = np.concatenate([v.start[n] for v, (_, n) in zip(lv, chosen)]) if chosen else np.zeros(0, np.int64)
    order = np.argsort(start, kind="stable")

    def cat(f):
        return np.concatenate([f(v, l, n) for v, (l, n) in zip(lv, chosen)])[order] if chosen else np.zeros(0)
    return Cut(level=cat(lambda v, l, n: np.full(len(n), l)), node=cat(lambda v, l, n: n),
               centres=cat(lambda v, l, n: v.centres[n]).reshape(-1, 3), q=cat(lambda v, l, n: v.q[n]),
               radius=cat(lambda v, l, n: np.full(len(n), v.radius)), start=start[order],
               count=cat(lambda v, l, n: v.count[n]))


def select_bruteforce(tree: Octree, source: np.ndarray, intensity: np.ndarray, epsilon: float) -> np.ndarray:
    """NumPy oracle: for every leaf, the coarsest level whose ancestor satisfies Eq. (12) (0 if none); (M,) ints."""
    M = len(tree.leaves)
    out = np.zeros(M, dtype=np.int64)
    if epsilon <= 0.0:
        return out
    imax = float(np.max(intensity))
    for l in range(1, tree.depth + 1):  # coarser levels overwrite finer ones
        lv = tree.levels[l]
        anc = tree.ancestors(l)
        ok = eq12_holds(lv.centres[anc], lv.radius, source, imax, epsilon)
        out[ok] = l
    return out
