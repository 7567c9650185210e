"""The sunlight's higher orders in a bounded atmosphere (fastpath.beyond.sky_transport) and the sky pass that adds them."""

import numpy as np
import pytest

import scene

from .test_sky import SUNSET


def _first_order_exact(storm, src):
    """σ_s E_s(z) / 4π averaged over each shell, E_s(z) = E_s,0 e^{−σ_t (top − z) / sin el} (the slab)."""
    e = src.z_edges
    top = e[-1]
    sun = storm.scene.sun
    k = storm.air.sigma_t / np.asarray(sun.direction())[2]
    E0 = np.asarray(sun.irradiance)
    return (storm.air.sigma_s * E0 / (4 * np.pi) * (np.exp(-k * (top - e[1:, None])) - np.exp(-k * (top - e[:-1, None])))
            / (k * (e[1:, None] - e[:-1, None])))


def _first_order_sky_exact(storm, src):
    """σ_s L_sky/(4π) ∫ e^{−σ_t ℓ} dω = ½ σ_s L_sky [E₂(σ_t(top − z)) + E₂(σ_t(z − bottom))] (an open slab),
    averaged over each shell with ∫ E₂ = −E₃."""
    from scipy.special import expn
    e = src.z_edges[:, None]
    top, bottom = e[-1], e[0]
    s = storm.air.sigma_t
    up = expn(3, s * (top - e[1:])) - expn(3, s * (top - e[:-1]))
    down = expn(3, s * (e[:-1] - bottom)) - expn(3, s * (e[1:] - bottom))
    return 0.5 * storm.air.sigma_s * np.asarray(storm.scene.atmosphere.sky_radiance) * (up + down) / (s * (e[1:] - e[:-1]))


def test_first_collisions_are_the_single_scattering_of_the_slab(tiny_scene):
    from fastpath.beyond.sky_transport import sun_source
    st = scene.build_storm(scene.with_overrides(tiny_scene, {**SUNSET, "sun.elevation_deg": 30.0}))
    src = sun_source(st, n_z=16, photons=200_000, first_order=True, sky=False)
    want = _first_order_exact(st, src)
    z = (src.J - want) / src.stderr
    assert np.all(np.abs(z) < 5.0), np.abs(z).max()  # measured 2.9
    np.testing.assert_allclose(src.J, want, rtol=0.06)  # measured 4.0 % (the lowest shell, fewest photons)


def test_the_skys_first_collisions_are_its_single_scattering(tiny_scene):
    """The sky's photons (cosine-distributed through the top and the open bottom) against the slab's closed form:
    the normalisation π L_sky per unit area each way."""
    from fastpath.beyond.sky_transport import sun_source
    st = scene.build_storm(scene.with_overrides(tiny_scene, {**SUNSET, "sun.elevation_deg": 30.0}))
    both = sun_source(st, n_z=16, photons=200_000, first_order=True)
    sun = sun_source(st, n_z=16, photons=200_000, first_order=True, sky=False)
    sky = both.J - sun.J          # the sun's photons have the same seeds either way
    want = _first_order_sky_exact(st, both)
    z = (sky - want) / np.sqrt(np.maximum(both.stderr ** 2 - sun.stderr ** 2, 1e-300))
    assert np.all(np.abs(z) < 5.0), np.abs(z).max()  # measured 2.7
    np.testing.assert_allclose(sky, want, rtol=0.05)  # measured 2.8 %


def test_under_a_sky_alone_the_higher_orders_are_the_skys_part(tiny_scene):
    """No sun (fig7's night sky): J̄ is the sky's share of the sun-and-sky J̄, photon for photon; no light at all
    is refused."""
    from fastpath.beyond.sky_transport import sun_source
    lit = scene.build_storm(scene.with_overrides(tiny_scene, SUNSET))
    night = scene.build_storm(scene.with_overrides(tiny_scene, {**SUNSET, "sun.enabled": False}))
    both, sun = sun_source(lit, photons=20_000), sun_source(lit, photons=20_000, sky=False)
    sky = sun_source(night, photons=20_000)
    assert sky.J.max() > 0
    np.testing.assert_allclose(sky.J, both.J - sun.J, rtol=1e-9, atol=1e-12 * both.J.max())
    with pytest.raises(ValueError, match="a sun or a sky"):
        sun_source(night, photons=1000, sky=False)


def test_the_skys_higher_orders_add_most_in_blue(tiny_scene):
    from fastpath.beyond.sky_transport import sun_source
    st = scene.build_storm(scene.with_overrides(tiny_scene, SUNSET))
    both, sun = sun_source(st, photons=50_000), sun_source(st, photons=50_000, sky=False)
    extra = (both.J - sun.J).sum(axis=0)
    assert np.all(extra > 0) and extra[2] > extra[1] > extra[0]
    # over the sky's own single scattering: the bluer, the more it scatters again
    single = _first_order_sky_exact(st, both).sum(axis=0)
    ratio = extra / single
    assert ratio[2] > ratio[1] > ratio[0]  # measured 0.28 / 0.50 / 0.71


def test_higher_orders_are_positive_and_largest_where_the_direct_sun_is_weakest(tiny_scene):
    """At a 4° sun the direct light low in the air has crossed the most air; the diffuse light has not."""
    from fastpath.beyond.sky_transport import sun_source
    st = scene.build_storm(scene.with_overrides(tiny_scene, SUNSET))
    ms = sun_source(st, photons=100_000)
    single = _first_order_exact(st, ms)
    assert np.all(ms.J >= 0) and ms.J.max() > 0
    ratio = ms.J / single
    assert ratio[:8, 2].mean() > ratio[-8:, 2].mean()          # blue: bottom over top
    assert np.all(ratio[:8].mean(axis=0)[1:] > ratio[:8].mean(axis=0)[:-1])  # and R < G < B


def test_a_ground_adds_the_light_it_reflects(tiny_scene):
    from fastpath.beyond.sky_transport import sun_source
    dark = scene.build_storm(scene.with_overrides(tiny_scene, {**SUNSET, "ground.enabled": True,
                                                              "ground.albedo": [0.0, 0.0, 0.0]}))
    bright = scene.build_storm(scene.with_overrides(tiny_scene, {**SUNSET, "ground.enabled": True,
                                                                "ground.albedo": [0.8, 0.8, 0.8]}))
    a, b = sun_source(dark, photons=50_000), sun_source(bright, photons=50_000)
    assert b.J[:8].sum() > 1.2 * a.J[:8].sum()


@pytest.mark.parametrize("n_z", [64, 16])
def test_sky_pass_with_the_higher_orders_matches_its_oracle(gl_ctx, tiny_scene, n_z):
    from fastpath.beyond.sky import render_sky
    from fastpath.oracles.sky import sky_oracle
    from fastpath.beyond.sky_transport import sun_source
    st = scene.build_storm(scene.with_overrides(tiny_scene, {**SUNSET, "camera.look_at": [0.0, 0.0, 0.8]}))
    src = sun_source(st, n_z=n_z, photons=50_000)
    cam = st.scene.camera
    gl = render_sky(gl_ctx, st, cam, 40, 30, sun_ms=src)
    ref = sky_oracle(st, cam, 40, 30, sun_ms=src)
    plain = sky_oracle(st, cam, 40, 30)
    assert np.all(ref > plain)
    assert np.max(np.abs(gl - ref) / ref) < 1e-5


def test_sun_source_needs_a_sun_or_a_sky(tiny_storm, tiny_scene):
    from fastpath.beyond.sky_transport import sun_source
    with pytest.raises(ValueError, match="a sun or a sky"):
        sun_source(tiny_storm)
    with pytest.raises(ValueError, match=r"n_z = 512: must be in \[8, 256\]"):
        sun_source(scene.build_storm(scene.with_overrides(tiny_scene, SUNSET)), n_z=512)


def test_renderer_adds_the_sunlight_higher_orders_to_the_sky_layer(gl_ctx, tiny_scene):
    from fastpath.renderer import FastRenderer
    st = scene.build_storm(scene.with_overrides(tiny_scene, SUNSET))
    r = FastRenderer(ctx=gl_ctx)
    plain = r.render(st, 32, 24)
    ms = r.render(scene.with_fastpath(st, multiple_scattering=scene.MultipleScatteringSettings(sky=True)), 32, 24)
    assert ms.info["sky_multiple_scattering"] and not plain.info["sky_multiple_scattering"]
    assert np.all(ms.layers["sky"] >= plain.layers["sky"]) and ms.layers["sky"].sum() > 1.05 * plain.layers["sky"].sum()
    assert np.array_equal(ms.layers["strokes"], plain.layers["strokes"])
