"""The content hash keys cached references: stable, and sensitive to every physical field."""

import shutil

import numpy as np
import pytest

import scene
from scene.hashing import HASH_SCHEME


def test_golden_hash_of_the_default_scene():
    # Changing this value invalidates every cached reference: bump HASH_SCHEME
    # deliberately when a field's meaning changes, and update the value here.
    assert HASH_SCHEME == "lightning-scene-v1"
    assert scene.scene_hash(scene.Scene()) == "aaaba6ebc8242c96"


def test_hash_is_stable_across_a_toml_round_trip(fig5_scene):
    assert scene.scene_hash(scene.loads(scene.dumps(fig5_scene))) == scene.scene_hash(fig5_scene)


@pytest.mark.parametrize("path,value", [
    ("camera.width", 65), ("air.density", 1.01), ("cloud.seed", 3), ("cloud.kappa", 10.5),
    ("strokes.0.seed", 2), ("strokes.0.color", [1.0, 0.5, 0.8]), ("sources.count", 11),
    ("fastpath.epsilon", 0.3), ("fastpath.table_size", 32),
])
def test_any_field_changes_the_hash(tiny_scene, path, value):
    assert scene.scene_hash(scene.with_overrides(tiny_scene, {path: value})) != scene.scene_hash(tiny_scene)


def test_name_and_description_do_not_change_the_hash(tiny_scene):
    other = scene.with_overrides(tiny_scene, {"name": "renamed", "description": "another text"})
    assert scene.scene_hash(other) == scene.scene_hash(tiny_scene)


def test_file_clouds_hash_their_content_not_their_path(tmp_path):
    a = tmp_path / "a"
    a.mkdir()
    np.save(a / "c.npy", np.arange(64, dtype=np.float32).reshape(4, 4, 4))
    (a / "s.toml").write_text('[cloud]\ngenerator = "file"\npath = "c.npy"\n')
    b = tmp_path / "b"
    shutil.copytree(a, b)
    ha, hb = scene.scene_hash(scene.load(a / "s.toml")), scene.scene_hash(scene.load(b / "s.toml"))
    assert ha == hb
    np.save(b / "c.npy", np.zeros((4, 4, 4), dtype=np.float32))
    assert scene.scene_hash(scene.load(b / "s.toml")) != ha


def test_physical_hash_ignores_fast_path_settings(tiny_scene):
    from scene.hashing import physical_hash
    tuned = scene.with_overrides(tiny_scene, {"fastpath.epsilon": 0.5, "fastpath.table_size": 32, "name": "x"})
    assert physical_hash(tuned) == physical_hash(tiny_scene)
    assert physical_hash(scene.with_overrides(tiny_scene, {"air.density": 2.0})) != physical_hash(tiny_scene)
