"""The sunlit air's light on the cloud (fastpath.beyond.air_light): its bins, its S_j against the formula and a
closed form, its diffusion sources, and the frame that uses it."""

import numpy as np
import pytest

import scene
from fastpath.beyond.air_light import AXES, air_light, air_light_reduced, air_light_term, face_of
from fastpath.beyond.sky import air_radiance

from .test_sky import SUNSET


@pytest.fixture(scope="module")
def sunset_storm(tiny_scene):
    return scene.build_storm(scene.with_overrides(tiny_scene, SUNSET))


def test_faces_partition_the_sphere():
    from fastpath.beyond.cloud_diffusion import fibonacci_directions
    np.testing.assert_array_equal(face_of(AXES), np.arange(6))
    f = face_of(fibonacci_directions(4096))
    assert np.bincount(f, minlength=6).min() > 4096 / 6 * 0.95


def test_air_light_is_the_mean_radiance_of_each_face(sunset_storm):
    """L_f at an altitude node is the mean of the pass's integral over the face's directions, from the
    cloud's horizontal centre; Ω_f sums to 4π."""
    from fastpath.beyond.cloud_diffusion import fibonacci_directions
    light = air_light(sunset_storm, n_directions=256, n_heights=3, n_steps=32)
    assert light.omega.sum() == pytest.approx(4 * np.pi)
    lo, hi = sunset_storm.field.bounds()
    d = fibonacci_directions(256)
    x = np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), light.z[1]])
    rad = air_radiance(sunset_storm, x, d, 32)
    f = face_of(d)
    np.testing.assert_allclose(light.L[1], np.stack([rad[f == k].mean(axis=0) for k in range(6)]), rtol=1e-12)
    np.testing.assert_allclose(light.at(np.array([light.z[1]]))[0], light.L[1], rtol=1e-12)
    # the sun's side is the brightest: the haze's forward peak around the sun
    sun = np.asarray(sunset_storm.scene.sun.direction())
    assert np.argmax(light.L[1].sum(axis=1)) == face_of(sun)


def test_air_light_term_of_an_isotropic_unshadowed_leaf_is_the_mean_radiance(sunset_storm):
    """With an isotropic phase and no cloud in the way, S_j = ω_c (1/4π) Σ_f Ω_f L_f: ω_c times the air's
    radiance averaged over the sphere, whatever the bins (the bins' phase approximation drops out)."""
    st = scene.build_storm(scene.with_overrides(sunset_storm.scene, {"cloud.g": 0.0}))
    light = air_light(st, n_directions=256, n_heights=2, n_steps=16)
    c = np.array([[0.2, 0.1, light.z[0]]])
    S = air_light_term(st, c, np.array([0.0, -9.0, 0.8]), np.zeros((6, 1)), light)[0]
    mean = (light.omega[:, None] * light.L[0]).sum(axis=0) / (4 * np.pi)
    np.testing.assert_allclose(S, st.cloud.albedo * mean, rtol=1e-6)


def test_air_light_term_formula(sunset_storm):
    """S_j^air for one metaball against Eq. (9) written out for six parallel lights, with the octave sum."""
    from fastpath.beyond.multiple_scattering import OctaveSettings
    from fastpath.oracles.multiple_scattering import octave_oracle
    light = air_light(sunset_storm, n_directions=128, n_heights=2, n_steps=16)
    c = np.array([[0.3, -0.2, 0.5 * (light.z[0] + light.z[1])]])
    eye = np.array([0.0, -8.0, 0.8])
    tau = np.array([[0.7], [1.9], [0.1], [3.0], [0.4], [2.2]])
    octaves = OctaveSettings(n=3, a=0.5, b=0.7, c=0.5)
    S = air_light_term(sunset_storm, c, eye, tau, light, octaves)[0]
    e = (eye - c[0]) / np.linalg.norm(eye - c[0])
    L = 0.5 * (light.L[0] + light.L[1])
    want = sum(light.omega[f] * L[f] * octave_oracle(tau[f, 0], float(e @ -AXES[f]), sunset_storm.cloud.g, octaves)
               for f in range(6))
    np.testing.assert_allclose(S, sunset_storm.cloud.albedo * want, rtol=1e-5)


def test_air_light_reduced_is_six_parallel_beams(sunset_storm):
    """On a thin chord (x → 0) the fluence is Σ_f Ω_f L_f e^{−τ_f} and the flux Σ_f Ω_f L_f e^{−τ_f} (−a_f)."""
    light = air_light(sunset_storm, n_directions=128, n_heights=2, n_steps=16)
    c = np.array([[0.0, 0.0, light.z[0]]])
    tau = np.arange(6, dtype=np.float64)[:, None] * 0.3
    phi, flux = air_light_reduced(c, tau, light, np.array([1e-9]))
    beams = light.omega[:, None] * light.L[0] * np.exp(-tau)
    np.testing.assert_allclose(phi[0], beams.sum(axis=0), rtol=1e-9)
    np.testing.assert_allclose(flux[0], np.einsum("fc,fk->ck", beams, -AXES), rtol=1e-9, atol=1e-15)


def test_the_frame_lights_the_cloud_by_the_air_only_with_the_sunlights_higher_orders(gl_ctx, sunset_storm):
    """``sky_ms`` adds the air's light to the cloud (a higher order of the sun) and leaves the paper's single
    scattering as it was; the air itself is the same pass in both."""
    from fastpath.renderer import FastRenderer
    r = FastRenderer(ctx=gl_ctx)
    # no sky beyond the air: the cloud's light from the air is then the sunlit air's alone
    st = scene.build_storm(scene.with_overrides(sunset_storm.scene, {"atmosphere.sky_radiance": [0.0, 0.0, 0.0]}))
    plain = r.render(scene.with_fastpath(st, multiple_scattering=scene.MultipleScatteringSettings(cloud="octaves")))
    lit = r.render(scene.with_fastpath(st, multiple_scattering=scene.MultipleScatteringSettings(cloud="octaves",
                                                                                               sky=True)))
    assert "air_light" in lit.times and "air_light" not in plain.times
    opaque = lit.layers["transmittance"][..., 0] < 0.05
    assert opaque.sum() > 20
    cloud_plain = plain.layers["view"] - plain.layers["sky"]
    cloud_lit = lit.layers["view"] - lit.layers["sky"]
    added = (cloud_lit - cloud_plain)[opaque]
    assert np.mean(added.sum(axis=-1) > 0) > 0.9  # measured 1.0
    # tiny's cloud is the lightning's: the air adds 0.7–1.1 % (R/G/B) to it
    assert np.all(added.sum(axis=0) > 0.004 * cloud_plain[opaque].sum(axis=0))
    clear = lit.layers["transmittance"][..., 0] > 0.999
    np.testing.assert_allclose(lit.layers["view"][clear], plain.layers["view"][clear] - plain.layers["sky"][clear]
                               + lit.layers["sky"][clear], rtol=1e-3)  # measured 6.7e-5: a metaball's faint fringe
