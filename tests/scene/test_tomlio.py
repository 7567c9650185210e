"""TOML loading is strict and round-trips exactly."""

import numpy as np
import pytest

import scene
from scene import SceneError
from scene.tomlio import to_dict

from ..conftest import SCENES


@pytest.mark.parametrize("name", sorted(p.stem for p in SCENES.glob("*.toml")))
def test_presets_round_trip(name, tmp_path):
    s = scene.load(SCENES / f"{name}.toml")
    scene.save(s, tmp_path / "x.toml")
    again = scene.load(tmp_path / "x.toml")
    assert again == s
    assert scene.loads(scene.dumps(s)) == s


def test_unknown_keys_are_named_with_their_path():
    with pytest.raises(SceneError) as err:
        scene.loads("[camera]\nfov = 40\n")
    assert err.value.field == "camera.fov" and "allowed keys" in str(err.value)
    with pytest.raises(SceneError) as err:
        scene.loads("[[strokes]]\nseed = 1\nwobble = 2\n")
    assert err.value.field == "strokes[0].wobble"
    with pytest.raises(SceneError) as err:
        scene.loads("colour = 1\n")
    assert err.value.field == "colour"


def test_wrong_types_are_rejected():
    with pytest.raises(SceneError, match="must be a number"):
        scene.loads('[camera]\nfov_deg = "wide"\n')
    with pytest.raises(SceneError, match="must be a table"):
        scene.loads("camera = 3\n")
    with pytest.raises(SceneError) as err:
        scene.loads("[[strokes]]\nseed = 1\n[[strokes]]\nratio = 2.0\n")
    assert err.value.field == "strokes[1].ratio"


def test_invalid_toml_and_missing_file(tmp_path):
    with pytest.raises(SceneError, match="not valid TOML"):
        scene.loads("[camera\n")
    with pytest.raises(SceneError, match="existing .toml"):
        scene.load(tmp_path / "nope.toml")


def test_relative_cloud_path_resolves_against_the_scene_file(tmp_path):
    np.save(tmp_path / "c.npy", np.ones((4, 4, 4), dtype=np.float32))
    (tmp_path / "s.toml").write_text('[cloud]\ngenerator = "file"\npath = "c.npy"\nresolution = [4, 4, 4]\n')
    s = scene.load(tmp_path / "s.toml")
    assert s.cloud.path == str((tmp_path / "c.npy").resolve())


def test_defaults_fill_missing_fields():
    s = scene.loads("")
    assert s == scene.Scene()
    assert to_dict(s)["fastpath"]["table_size"] == 128
