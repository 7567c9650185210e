"""The camera path of a scene: key frames, validation, hashing."""

import numpy as np
import pytest

import scene
from scene.camera import camera_path
from scene.hashing import physical_hash

PATH = """
[animation]
frames = 7
[[animation.keyframes]]
position = [0.0, -15.0, 0.5]
look_at = [0.0, 0.0, 4.0]
[[animation.keyframes]]
position = [15.0, 0.0, 0.5]
look_at = [0.0, 0.0, 4.0]
[[animation.keyframes]]
position = [8.0, 0.0, 1.0]
look_at = [0.0, 0.0, 4.5]
"""


def test_path_passes_through_its_key_frames():
    s = scene.loads(PATH)
    cams = camera_path(s)
    assert len(cams) == 7
    assert cams[0].position == (0.0, -15.0, 0.5) and cams[-1].position == (8.0, 0.0, 1.0)
    assert np.allclose(cams[3].position, (15.0, 0.0, 0.5))  # the middle key frame at u = 1/2
    assert cams[-1].look_at == (0.0, 0.0, 4.5) and cams[2].width == s.camera.width


def test_no_key_frames_is_the_scene_camera():
    s = scene.Scene()
    assert camera_path(s) == [s.camera]


@pytest.mark.parametrize("text,fragment", [
    ("[animation]\nframes = 0\n", "animation.frames = 0"),
    ("[animation]\n[[animation.keyframes]]\nposition = [0.0, 0.0, 0.0]\nlook_at = [1.0, 0.0, 0.0]\n",
     "at least two key frames"),
    ("[animation]\n[[animation.keyframes]]\nposition = [1.0, 0.0, 0.0]\nlook_at = [1.0, 0.0, 0.0]\n", "must differ"),
])
def test_bad_paths_name_the_field(text, fragment):
    with pytest.raises(scene.SceneError, match=fragment):
        scene.loads(text)


def test_the_path_changes_the_scene_hash_but_not_the_physical_one():
    s, plain = scene.loads(PATH), scene.Scene()
    assert scene.scene_hash(s) != scene.scene_hash(plain)
    assert physical_hash(s) == physical_hash(plain)
    assert scene.loads(scene.dumps(s)) == s
