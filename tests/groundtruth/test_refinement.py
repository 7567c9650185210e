"""Merged references refined across runs (groundtruth.refinement): the merge is that of all passes, two runs
equal one, and a damaged or foreign folder is refused, never overwritten."""

import json

import numpy as np
import pytest

from groundtruth.reference import ReferenceSettings, merge_passes, split_halves
from groundtruth.refinement import (Merged, RefinementError, halves_check, load_merged, merged_key, merged_reference,
                                    pass_tail, refine)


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


def _merge(m1, m2, counts):
    shape = m1[0].shape
    merged = Merged(np.zeros(shape), np.zeros(shape), 0, 0, np.zeros(shape), 0)
    for a, b, n in zip(m1, m2, counts):
        merged = merged.add(a, b, n)
    return merged


def test_the_halves_are_the_even_and_the_odd_passes():
    m1, m2 = _passes(5)
    counts = [4, 4, 8, 4, 16]
    even, odd = _merge(m1, m2, counts).halves()
    np.testing.assert_allclose(even, (4 * m1[0] + 8 * m1[2] + 16 * m1[4]) / 28, rtol=1e-12)
    np.testing.assert_allclose(odd, (4 * m1[1] + 4 * m1[3]) / 8, rtol=1e-12)
    assert _merge(m1[:1], m2[:1], counts[:1]).halves() is None  # one pass: no odd half
    old = Merged(m1[0], m2[0], 4, 1).add(m1[1], m2[1], 4)  # begun without halves: they stay unknown
    assert old.even is None and old.halves() is None


def test_the_halves_check_reads_one_where_the_variance_is_right():
    rng = np.random.default_rng(3)
    mu = rng.uniform(1.0, 2.0, (40, 60, 3))
    counts = [16] * 6
    samples = [mu + 0.5 * rng.standard_normal((n,) + mu.shape) for n in counts]
    m1 = [s.mean(axis=0) for s in samples]
    m2 = [(s * s).mean(axis=0) for s in samples]
    merged = _merge(m1, m2, counts)
    got = halves_check(merged)
    assert got["halves_spp"] == [48, 48]
    assert 0.95 < got["halves_z_rms"] < 1.05 and 0.93 < got["halves_z_mad"] < 1.07  # 7200 values
    understated = Merged(merged.mean, merged.variance / 4, merged.spp, merged.passes, merged.even, merged.even_spp)
    assert 1.9 < halves_check(understated)["halves_z_rms"] < 2.1


def test_a_merged_reference_keeps_its_halves_across_runs(mitsuba_variant, tiny_storm, settings, tmp_path):
    key = merged_key(settings, tiny_storm.physical_hash)
    refine(tiny_storm, settings, tmp_path / key, passes=1, spp_per_pass=2)
    ref = refine(tiny_storm, settings, tmp_path / key, passes=2, spp_per_pass=2)
    assert ref.sidecar["even_spp"] == 4 and ref.sidecar["halves_spp"] == [4, 2]
    a, b = split_halves(ref)
    np.testing.assert_allclose((4 * a + 2 * b) / 6, ref.mean, rtol=1e-5, atol=1e-12)
    assert not np.allclose(a, b)
    merged, _ = load_merged(tmp_path / key, key, settings)
    np.testing.assert_array_equal(merged.even, a.astype(np.float32))


def test_a_merge_without_its_named_halves_is_refused(mitsuba_variant, tiny_storm, settings, tmp_path):
    from scene.exr import read_exr, write_exr
    from scene.hashing import file_digest
    key = merged_key(settings, tiny_storm.physical_hash)
    root = tmp_path / key
    ref = refine(tiny_storm, settings, root, passes=2, spp_per_pass=2)
    image = root / ref.sidecar["image"]
    mean, layers = read_exr(image)
    write_exr(image, mean, {"variance": layers["variance"]})
    side = json.loads((root / "sidecar.json").read_text())
    side["checksums"][image.name] = file_digest(image)
    (root / "sidecar.json").write_text(json.dumps(side))
    with pytest.raises(RefinementError, match="even"):
        load_merged(root, key, settings)
    del side["even_spp"]  # a merge made before halves were kept: read, without them
    (root / "sidecar.json").write_text(json.dumps(side))
    merged, _ = load_merged(root, key, settings)
    assert merged.even is None and split_halves(merged_reference(tiny_storm, settings, tmp_path)) is None
