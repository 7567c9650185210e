"""The octree (parent metaballs) and the level selection of Eq. (12) against brute-force NumPy."""

import numpy as np
import pytest

import scene
from fastpath.paper import lod
from fastpath.paper.octree import build_octree, morton3


@pytest.fixture(scope="module")
def tree(tiny_storm):
    return build_octree(tiny_storm.field)


def test_morton_codes_interleave_bits():
    assert morton3(np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [3, 3, 3]])).tolist() == [1, 2, 4, 63]


def test_parents_have_the_mean_density_of_eight_children_and_twice_the_radius(tiny_storm, tree):
    q = tiny_storm.grid.astype(np.float64)
    for l in range(1, tree.depth + 1):
        n = 2**l
        pad = [(0, (-s) % n) for s in q.shape]
        g = np.pad(q, pad)
        blocks = g.reshape(g.shape[0] // n, n, g.shape[1] // n, n, g.shape[2] // n, n).mean(axis=(1, 3, 5))
        lv = tree.levels[l]
        np.testing.assert_allclose(lv.q, blocks[tuple(lv.index.T)], rtol=1e-12)
        assert np.count_nonzero(blocks) == len(lv)
        assert lv.radius == pytest.approx(tiny_storm.field.radius * n)
        # every level carries the same ∫ρ dV ∝ Σ q R³
        assert np.sum(lv.q * lv.radius**3) == pytest.approx(np.sum(tree.leaves.q * tree.leaves.radius**3), rel=1e-12)


def test_nodes_cover_contiguous_leaf_ranges(tree):
    for l, lv in enumerate(tree.levels):
        assert lv.start[0] == 0 and np.all(lv.start[1:] == lv.start[:-1] + lv.count[:-1])
        assert lv.count.sum() == len(tree.leaves)
        anc = tree.ancestors(l)
        # the leaves of a node lie inside its voxel
        np.testing.assert_array_equal(tree.leaves.index >> l, lv.index[anc])


@pytest.mark.parametrize("eps", [0.0, 0.02, 0.2, 2.0])
def test_cut_matches_the_bruteforce_level_choice(tiny_storm, tree, eps):
    src = tiny_storm.sources
    for k in range(len(src)):
        cut = lod.select(tree, src.position[k], src.intensity[k], eps)
        assert cut.count.sum() == len(tree.leaves)
        np.testing.assert_array_equal(cut.to_leaves(cut.level),
                                      lod.select_bruteforce(tree, src.position[k], src.intensity[k], eps))
        # every chosen parent satisfies Eq. (12) at the nearest point of its sphere
        par = cut.level > 0
        r = np.linalg.norm(cut.centres[par] - src.position[k], axis=1) - cut.radius[par]
        assert np.all(src.intensity[k].max() / r**2 < eps)


def test_no_lod_uses_every_leaf(tiny_storm, tree):
    cut = lod.select(tree, tiny_storm.sources.position[0], tiny_storm.sources.intensity[0], 0.0)
    assert len(cut) == len(tree.leaves) and np.all(cut.level == 0)


def test_lod_coarsens_far_from_the_source(fig5_scene):
    st = scene.build_storm(fig5_scene)
    t = build_octree(st.field)
    cut = lod.select(t, st.sources.position[25], st.sources.intensity[25], 0.2)
    r = np.linalg.norm(cut.centres - st.sources.position[25], axis=1)
    assert len(cut) < len(t.leaves) / 5
    assert r[cut.level > 0].min() > r[cut.level == 0].min()
