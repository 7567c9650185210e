"""The flash schedule of Fig. 7's flight simulation."""

import numpy as np
import pytest

import scene
from scene.flashes import frame_scene, schedule


@pytest.fixture
def flight(tiny_scene):
    return scene.with_overrides(tiny_scene, {"flashes.count": 6, "flashes.fps": 5.0, "animation.frames": 20})


def test_schedule_is_deterministic_and_within_the_spec(flight):
    a, b = schedule(flight), schedule(flight)
    assert a == b and len(a) == 6
    grid = scene.build_storm(flight).grid
    lo, hi = np.array(flight.cloud.box_min), np.array(flight.cloud.box_max)
    cell = (hi - lo) / np.array(grid.shape)
    for f in a:
        assert 0.0 <= f.start_s < 20 / 5.0 and 0.1 <= f.duration_s <= 0.4
        ijk = np.floor((np.array(f.stroke.start) - lo) / cell).astype(int)
        assert np.allclose(lo + (ijk + 0.5) * cell, f.stroke.start)  # a voxel centre
        assert grid[tuple(ijk)] >= 0.5 * grid.max()
        assert f.stroke.target[2] == flight.strokes[0].stop_z
        assert np.hypot(f.stroke.target[0] - f.stroke.start[0], f.stroke.target[1] - f.stroke.start[1]) <= 2.0


def test_frame_scene_holds_the_lit_flashes(flight):
    flashes = schedule(flight)
    for frame in range(20):
        t = frame / 5.0
        lit = [f.stroke for f in flashes if f.start_s <= t < f.start_s + f.duration_s]
        fs = frame_scene(flight, frame, flashes)
        assert (fs is None) == (not lit)
        if fs is not None:
            assert list(fs.strokes) == lit
    assert frame_scene(scene.with_overrides(flight, {"flashes.count": 0}), 3) is not None


def test_flashes_do_not_change_the_physical_hash(tiny_scene, flight):
    assert scene.build_storm(tiny_scene).physical_hash == scene.build_storm(flight).physical_hash
    assert scene.scene_hash(tiny_scene) != scene.scene_hash(flight)


@pytest.mark.parametrize("field, value, fragment", [("duration_max_s", 0.5, "duration_max_s"),
                                                    ("duration_min_s", 0.0, "duration_min_s"),
                                                    ("fps", 0.0, "fps"), ("count", -1, "count")])
def test_bad_flashes_are_errors(tiny_scene, field, value, fragment):
    with pytest.raises(scene.SceneError, match=fragment):
        scene.with_overrides(tiny_scene, {f"flashes.{field}": value})


def test_between_flashes_the_storm_is_unlit_under_a_sky_and_absent_without(flight):
    from scene.flashes import frame_storm
    flashes = schedule(flight)
    dark = next(i for i in range(20) if not any(f.lit(i / 5.0) for f in flashes))
    assert frame_storm(flight, dark, flashes) is None  # a night without a sky: nothing emits
    sky = scene.with_overrides(flight, {"atmosphere.bounded": True, "atmosphere.extent": 50.0,
                                        "atmosphere.sky_radiance": [0.1, 0.1, 0.1]})
    st = frame_storm(sky, dark, flashes)
    lit = scene.build_storm(sky)
    assert not st.sources.intensity.any() and not st.segments.intensity.any()
    np.testing.assert_array_equal(st.sources.position, lit.sources.position)
    assert st.hash != lit.hash and st.physical_hash != lit.physical_hash


def test_a_still_of_the_flight_is_its_frames_camera_and_lit_strokes(flight):
    from scene.camera import camera_path
    from scene.flashes import still_scene
    keys = ({"position": [0.0, -8.0, 0.8], "look_at": [0.0, 0.0, 2.4]}, {"position": [6.0, -5.0, 0.8], "look_at": [0.0, 0.0, 2.4]})
    flight = scene.with_overrides(flight, {"animation.keyframes": list(keys)})
    flashes = schedule(flight)
    frame = next(i for i in range(20) if frame_scene(flight, i, flashes) is not None)
    s = still_scene(flight, frame)
    assert s.name == f"{flight.name}-frame{frame:04d}" and s.camera == camera_path(flight)[frame]
    assert s.strokes == frame_scene(flight, frame, flashes).strokes and s.flashes.count == 0
    assert scene.loads(scene.dumps(s)) == s  # a still round-trips through its TOML
