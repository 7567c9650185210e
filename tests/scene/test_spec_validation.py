"""Every validated field rejects bad input with an error naming field, value and range."""

import math

import pytest

import scene
from scene import SceneError

BAD = [
    ("camera.fov_deg", 0.0, "(0, 180)"),
    ("camera.fov_deg", 180.0, "(0, 180)"),
    ("camera.fov_deg", math.nan, "finite"),
    ("camera.width", 0, "integer"),
    ("camera.height", -5, "integer"),
    ("camera.width", 2.5, "integer"),
    ("camera.look_at", [0.0, -8.0, 0.8], "differ"),
    ("camera.up", [0.0, 0.0, 0.0], "non-zero"),
    ("camera.up", [0.0, 1.0, 0.2], "parallel"),
    ("camera.position", [0.0, 1.0], "3 values"),
    ("air.density", -1.0, "[0, 100]"),
    ("air.haze_beta_550", math.inf, "finite"),
    ("air.haze_albedo", 1.5, "[0, 1]"),
    ("air.haze_g", 1.0, "(-1, 1)"),
    ("air.haze_angstrom", 5.0, "[0, 4]"),
    ("air.rayleigh", 1, "true or false"),
    ("cloud.generator", "fractal", "one of"),
    ("cloud.resolution", [16, 16, 1], "[2, 1024]"),
    ("cloud.box_max", [2.0, 2.0, 1.0], "box_min"),
    ("cloud.kappa", -3.0, "[0, 100000]"),
    ("cloud.albedo", [0.9, 1.2, 0.9], "[0, 1]"),
    ("cloud.g", -1.0, "(-1, 1)"),
    ("cloud.metaball_radius", 0.0, "(0, 100]"),
    ("cloud.size", 3.0, "(0, 2]"),
    ("cloud.density_scale", -1.0, "(0, 100]"),
    ("cloud.seed", -1, "integer"),
    ("strokes.0.target", [0.2, 0.0, 2.2], "zero-length"),
    ("strokes.0.segment_length", 0.0, "(0, 10]"),
    ("strokes.0.length", -1.0, "(0, 100]"),
    ("strokes.0.ratio", 1.5, "(0, 1]"),
    ("strokes.0.branch_probability", 2.0, "[0, 1]"),
    ("strokes.0.branch_levels", 9, "[0, 6]"),
    ("strokes.0.angle_mean_deg", 120.0, "[0, 90]"),
    ("strokes.0.aim", 0.0, "(0, 1]"),
    ("strokes.0.intensity", 0.0, "(0, 1e+12]"),
    ("strokes.0.color", [1.0, -0.1, 1.0], "[0, inf)"),
    ("strokes.0.color", [0.0, 0.0, 0.0], "component > 0"),
    ("strokes.0.width_px", 100.0, "(0, 64]"),
    ("strokes.0.direction", [0.0, 0.0, 0.0], "non-zero"),
    ("strokes.0.start", [0.0, 0.0, -1.0], "stop_z"),
    ("sources.count", 0, "integer"),
    ("fastpath.table_size", 4, "[8, 4096]"),
    ("fastpath.truncation", 0.0, "(0, 1000]"),
    ("fastpath.epsilon", -0.1, "[0, 1e+12]"),
    ("fastpath.transmittance", "exact", "one of"),
    ("fastpath.impostors.c_dist", -1.0, "(0, 1)"),
    ("fastpath.impostors.c_ang_deg", 200.0, "[0, 180]"),
    ("reference.spp", 0, "integer"),
    ("fastpath.lod", "yes", "true or false"),
    ("name", "a b", "without"),
]


@pytest.mark.parametrize("path,value,allowed", BAD, ids=[f"{p}={v!r}" for p, v, _ in BAD])
def test_bad_field_is_rejected_with_its_name_and_range(tiny_scene, path, value, allowed):
    with pytest.raises(SceneError) as err:
        scene.with_overrides(tiny_scene, {path: value})
    msg = str(err.value)
    expected_field = path.replace("strokes.0.", "strokes[0].")
    # Vector fields name the offending component, e.g. cloud.albedo[1].
    assert err.value.field == expected_field or err.value.field.startswith(expected_field + "["), msg
    assert allowed in msg, msg


def test_sources_need_exactly_one_of_spacing_and_count(tiny_scene):
    with pytest.raises(SceneError, match="exactly one"):
        scene.with_overrides(tiny_scene, {"sources.spacing": 0.1})
    s = scene.with_overrides(tiny_scene, {"sources.count": None, "sources.spacing": 0.1})
    assert s.sources.spacing == 0.1 and s.sources.count is None


def test_file_cloud_needs_a_path(tiny_scene):
    with pytest.raises(SceneError) as err:
        scene.with_overrides(tiny_scene, {"cloud.generator": "file"})
    assert err.value.field == "cloud.path"


def test_a_scene_needs_a_stroke():
    with pytest.raises(SceneError, match="at least one"):
        scene.Scene(strokes=())


def test_valid_values_pass(tiny_scene):
    s = scene.with_overrides(tiny_scene, {"camera.fov_deg": 179.0, "fastpath.epsilon": 0.0, "cloud.g": 0.0})
    assert s.camera.fov_deg == 179.0
