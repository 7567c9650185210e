"""The bounded atmosphere and the sun (scene.atmosphere, Fig. 6e,f): geometry, reddening, bad input, hashes."""

import numpy as np
import pytest

import scene
from scene.atmosphere import exit_distance, sun_irradiance

SUNSET = {"atmosphere.bounded": True, "atmosphere.top": 12.0, "atmosphere.extent": 300.0,
          "sun.enabled": True, "sun.elevation_deg": 4.0}


def test_exit_distance_of_a_box():
    lo, hi = np.array([-1.0, -2.0, 0.0]), np.array([1.0, 2.0, 10.0])
    x = np.array([[0.0, 0.0, 5.0]] * 4)
    d = np.array([[0, 0, 1.0], [1.0, 0, 0], [0, -1.0, 0], [0.6, 0, 0.8]])
    assert np.allclose(exit_distance(lo, hi, x, d), [5.0, 1.0, 2.0, 1.0 / 0.6])


def test_the_sun_is_reddened_by_the_air(tiny_scene):
    s = scene.with_overrides(tiny_scene, SUNSET)
    st = scene.build_storm(s)
    x = np.array([[0.0, 0.0, 2.0]])
    E = sun_irradiance(s, st.air.sigma_t, x)[0]
    ell = (12.0 - 2.0) / np.sin(np.radians(4.0))
    assert np.allclose(E, np.exp(-st.air.sigma_t * ell))  # irradiance 1 before the air
    assert E[0] > 2 * E[2]  # Rayleigh's λ⁻⁴ takes the blue first: a red sun (measured 1.9e8: tiny's haze over 143 km)
    high = sun_irradiance(scene.with_overrides(s, {"sun.elevation_deg": 80.0}), st.air.sigma_t, x)[0]
    assert np.all(high > E) and high[0] / high[2] < E[0] / E[2]


def test_defaults_keep_the_hash(tiny_scene):
    a = scene.scene_hash(tiny_scene)
    b = scene.scene_hash(scene.with_overrides(tiny_scene, {"atmosphere.top": 20.0, "sun.azimuth_deg": 10.0}))
    assert a == b  # unbounded air and no sun: their fields change no image
    assert scene.scene_hash(scene.with_overrides(tiny_scene, SUNSET)) != a


@pytest.mark.parametrize("over, match", [
    ({"sun.elevation_deg": -2.0}, "below the horizon"),
    ({"sun.elevation_deg": 0.0}, "below the horizon"),
    ({"atmosphere.bounded": False}, "atmosphere.bounded"),
    ({"atmosphere.top": 4.0}, "cloud box"),
    ({"camera.position": [0.0, -400.0, 1.0]}, "camera.position"),
    ({"atmosphere.sky_radiance": [0.1, -1.0, 0.0]}, r"sky_radiance\[1\]"),
    ({"atmosphere.bottom": 13.0}, "atmosphere.bottom"),
    ({"ground.enabled": True, "ground.extent": 500.0}, "ground.extent"),
    # on the box's floor a ray's exit and its ground hit tie up to rounding: both renderers lost bounces
    ({"ground.enabled": True, "atmosphere.bottom": -1.0, "ground.height": -1.0}, "ground.height.*> atmosphere.bottom"),
    ({"sun.irradiance": [1.0, 1.0, -0.1]}, r"irradiance\[2\]"),
])
def test_bad_sunsets(tiny_scene, over, match):
    with pytest.raises(scene.SceneError, match=match):
        scene.with_overrides(tiny_scene, {**SUNSET, **over})


def test_sky_needs_bounded_air(tiny_scene):
    with pytest.raises(scene.SceneError, match="sky_radiance"):
        scene.with_overrides(tiny_scene, {"atmosphere.sky_radiance": [0.1, 0.1, 0.1]})


def test_strokes_must_stay_in_the_air(tiny_scene):
    s = scene.with_overrides(tiny_scene, {**SUNSET, "atmosphere.extent": 2.5, "cloud.generator": "none",
                                          "strokes.0.target": [3.0, 0.0, 0.0], "camera.position": [0.0, -2.0, 0.8]})
    with pytest.raises(scene.SceneError, match="atmosphere.extent"):
        scene.build_storm(s)
