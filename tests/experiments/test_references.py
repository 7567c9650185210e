"""The verbs' reference lookup (experiments.references): a merged reference refined across runs is taken when
it holds enough samples, and a missing one names the command that makes it."""

from dataclasses import replace

import pytest

from experiments.references import MissingReference, ReferenceSettings, merged_root, reference
from groundtruth.refinement import merged_key, refine


def test_a_merged_reference_with_enough_samples_is_taken(mitsuba_variant, tiny_storm, tiny_scene, tmp_path,
                                                          monkeypatch):
    monkeypatch.setenv("TESTBED_RESULTS", str(tmp_path / "results"))
    monkeypatch.setenv("TESTBED_CACHE", str(tmp_path / "cache"))
    st = replace(ReferenceSettings.of(tiny_scene.reference, 8, 6), spp=4, passes=2)
    refine(tiny_storm, st, merged_root() / merged_key(st, tiny_storm.physical_hash), passes=2, spp_per_pass=2)
    got = reference(tiny_storm, st, allow_render=False)
    assert got.summary()["merged"] and got.sidecar["spp"] == 4 and got.summary()["rel_std_error"]["median"] > 0
    with pytest.raises(MissingReference, match="--spp 8"):
        reference(tiny_storm, replace(st, spp=8), allow_render=False)
