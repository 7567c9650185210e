"""The cloud's octree of metaballs (paper §4.2, Fig. 3b).

Level 0 holds the voxel metaballs of :class:`scene.field.LatticeField`
(centre density q = the voxel density, effective radius R). Eight
neighbouring voxels of level l are grouped into one voxel of level l + 1
whose *parent metaball* has the mean density of its eight children (empty
children count as zero) and twice their radius:

    q_{l+1} = (1/8) Σ_children q_l,     R_{l+1} = 2 R_l.

Recursively q_l = Σ_leaves q_0 / 8^l, so every level carries the same total
∫ρ dV = Σ q W R³ (W = :data:`scene.field.WYVILL_VOLUME_FACTOR`): a parent
metaball has its children's mass.

Leaves are stored in Morton (Z-curve) order, so every node of every level
covers one contiguous range ``[start, start + count)`` of leaves, and the
nodes of a level are in Morton order too: pushing a value from a cut of the
tree down to the leaves is one ``np.repeat``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from scene.field import LatticeField


def morton3(idx: np.ndarray) -> np.ndarray:
    """Morton codes of (N, 3) non-negative integer coordinates (< 2²¹ each), uint64."""
    out = np.zeros(len(idx), dtype=np.uint64)
    v = np.asarray(idx, dtype=np.uint64)
    for bit in range(21):
        for axis in range(3):
            out |= ((v[:, axis] >> np.uint64(bit)) & np.uint64(1)) << np.uint64(3 * bit + axis)
    return out


@dataclass(frozen=True)
class Level:
    """The non-empty metaballs of one octree level, in Morton order."""

    centres: np.ndarray
    """(N, 3) float64 centres, km."""
    q: np.ndarray
    """(N,) float64 centre densities (mean of the eight children)."""
    radius: float
    """Effective radius R_l = 2^l R, km."""
    index: np.ndarray
    """(N, 3) int voxel coordinates at this level."""
    start: np.ndarray
    """(N,) first leaf (Morton order) under each node."""
    count: np.ndarray
    """(N,) number of leaves under each node."""
    child_start: np.ndarray
    """(N,) first child in the level below (level 0: the node itself)."""
    child_count: np.ndarray
    """(N,) number of non-empty children (level 0: 0)."""

    def __len__(self) -> int:
        return len(self.q)


@dataclass(frozen=True)
class Octree:
    """Levels 0 … L of metaballs; ``levels[0]`` are the leaves (the voxel metaballs)."""

    levels: list[Level]
    leaf_order: np.ndarray
    """Permutation: ``levels[0]`` element i is ``field.centres()`` element ``leaf_order[i]``."""
    spacing: np.ndarray
    """Level-0 voxel edge lengths, km."""

    @property
    def leaves(self) -> Level:
        return self.levels[0]

    @property
    def depth(self) -> int:
        """Number of levels above the leaves."""
        return len(self.levels) - 1

    @cached_property
    def all_leaves_cut(self):
        """The :class:`fastpath.paper.lod.Cut` of every leaf (ε = 0), built once per tree."""
        from fastpath.paper.lod import _cut
        return _cut(self, [(0, np.arange(len(self.leaves)))])

    def ancestors(self, level: int) -> np.ndarray:
        """(M,) index into ``levels[level]`` of every leaf's ancestor at that level."""
        lv = self.levels[level]
        return np.repeat(np.arange(len(lv)), lv.count)


def build_octree(field: LatticeField, max_depth: int | None = None) -> Octree:
    """The octree of ``field``'s metaballs, up to the level with a single node (or ``max_depth``)."""
    idx = np.argwhere(field.q > 0)
    q0 = field.q[tuple(idx.T)].astype(np.float64)
    codes = morton3(idx)
    order = np.argsort(codes, kind="stable")
    idx, q0, codes = idx[order], q0[order], codes[order]
    h = np.asarray(field.spacing, dtype=np.float64)
    origin = np.asarray(field.origin, dtype=np.float64)
    M = len(q0)
    levels = [Level(centres=origin + (idx + 0.5) * h, q=q0, radius=float(field.radius), index=idx,
                    start=np.arange(M), count=np.ones(M, dtype=np.int64),
                    child_start=np.arange(M), child_count=np.zeros(M, dtype=np.int64))]
    top = int(np.ceil(np.log2(max(field.q.shape)))) if M else 0
    depth = top if max_depth is None else min(top, max_depth)
    leaf_mass = q0
    for l in range(1, depth + 1):
        prev = levels[-1]
        pcodes = codes >> np.uint64(3 * l)  # leaf codes at this level; runs are nodes
        uniq, first, cnt = np.unique(pcodes, return_index=True, return_counts=True)
        sums = np.add.reduceat(leaf_mass, first) if M else np.zeros(0)
        nidx = idx[first] >> l
        # children: runs of equal code in the previous level's nodes
        prev_codes = codes[prev.start] >> np.uint64(3 * l)
        _, cfirst, ccnt = np.unique(prev_codes, return_index=True, return_counts=True)
        levels.append(Level(centres=origin + (nidx + 0.5) * h * 2**l, q=sums / 8.0**l, radius=float(field.radius) * 2**l,
                            index=nidx, start=first, count=cnt, child_start=cfirst, child_count=ccnt))
    return Octree(levels=levels, leaf_order=order, spacing=h)
