"""Merged references refined across runs (groundtruth.refinement): the merge is that of all passes, two runs
equal one, and a damaged or foreign folder is refused, never overwritten."""

import numpy as np
import pytest

from groundtruth.reference import ReferenceSettings, merge_passes
from groundtruth.refinement import (Merged, RefinementError, load_merged, merged_key, merged_reference, pass_tail,
                                    refine)


def _passes(k, shape=(3, 4, 3), seed=1):
    rng = np.random.default_rng(seed)
    m1 = [rng.gamma(2.0, 1.0, shape) for _ in range(k)]
    m2 = [m * m * (1.0 + rng.uniform(0.1, 2.0, shape)) for m in m1]
    return m1, m2


def test_merging_one_pass_at_a_time_is_merging_all():
    m1, m2 = _passes(5)
    counts = [4, 4, 8, 4, 16]
    mean, var = merge_passes(counts, m1, m2)
    first = Merged(m1[0], np.maximum(m2[0] - m1[0] ** 2, 0) / (counts[0] - 1), counts[0], 1)
    for a, b, n in zip(m1[1:], m2[1:], counts[1:]):
        first = first.add(a, b, n)
    np.testing.assert_allclose(first.mean, mean, rtol=1e-12)
    np.testing.assert_allclose(first.variance, var, rtol=1e-10)
    assert (first.spp, first.passes) == (36, 5)


@pytest.fixture
def settings(tiny_scene):
    return ReferenceSettings.of(tiny_scene.reference, 8, 6)


def test_two_runs_are_one(mitsuba_variant, tiny_storm, settings, tmp_path):
    """Four passes in two runs give the image of four passes in one (the same seeds), up to the float32 of
    the stored merge."""
    key = merged_key(settings, tiny_storm.physical_hash)
    a = refine(tiny_storm, settings, tmp_path / "a" / key, passes=2, spp_per_pass=2)
    a = refine(tiny_storm, settings, tmp_path / "a" / key, passes=2, spp_per_pass=2)
    b = refine(tiny_storm, settings, tmp_path / "b" / key, passes=4, spp_per_pass=2)
    assert a.sidecar["spp"] == b.sidecar["spp"] == 8 and a.sidecar["pass_seeds"] == b.sidecar["pass_seeds"]
    np.testing.assert_allclose(a.mean, b.mean, rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(a.variance, b.variance, rtol=1e-4, atol=1e-15)
    assert len(list((tmp_path / "a" / key).glob("mean-*.exr"))) == 1  # the repository holds one image
    assert [r["passes"] for r in a.sidecar["runs"]] == [2, 2]
    assert a.sidecar["pass_sums"] == pytest.approx(b.sidecar["pass_sums"], rel=1e-6)
    assert list(a.sidecar["pass_sums"]) == ["0", "1", "2", "3"] and a.sidecar["summed_passes"] == 4
    sums = np.array(list(a.sidecar["pass_sums"].values()))
    assert a.sidecar["largest_pass_over_median"] == pytest.approx(sums.max() / np.median(sums))
    got = merged_reference(tiny_storm, settings, tmp_path / "a")
    np.testing.assert_array_equal(got.mean, a.mean)


def test_damaged_or_foreign_merges_are_refused(mitsuba_variant, tiny_storm, settings, tmp_path):
    key = merged_key(settings, tiny_storm.physical_hash)
    root = tmp_path / key
    ref = refine(tiny_storm, settings, root, passes=1, spp_per_pass=2)
    image = root / ref.sidecar["image"]
    with pytest.raises(RefinementError, match="holds reference"):
        load_merged(root, key + "x", settings)
    image.write_bytes(image.read_bytes()[:-10])
    with pytest.raises(RefinementError, match="checksum"):
        refine(tiny_storm, settings, root, passes=1, spp_per_pass=2)
    assert image.exists()  # refused, not replaced: it may be committed


def test_the_seeds_stay_distinct(tiny_storm, settings, tmp_path):
    with pytest.raises(RefinementError, match="1000"):
        refine(tiny_storm, settings, tmp_path / "x", passes=1001, spp_per_pass=1)
    assert not (tmp_path / "x").exists()  # refused before anything is written


def test_pass_tail_needs_three_passes():
    assert pass_tail({"0": 1.0, "1": 4.0}) == {}
    assert pass_tail({"0": 1.0, "1": 4.0, "2": 2.0, "3": 2.0}) == {"largest_pass_over_median": 2.0,
                                                                    "summed_passes": 4}
