"""The sky's in-scattering table (fastpath.beyond.sky_light) against the slab's closed form, and its bilinear lookup."""

import numpy as np
import pytest
from scipy.special import expn

import scene

from .test_sky import SUNSET


def test_the_tables_mean_over_directions_is_the_slabs_closed_form(tiny_scene):
    """Averaged over the view direction, ∫ p dω = 1 leaves σ_s/(4π) ∫ e^{−σ_t ℓ} dω, which for a slab (the box's
    sides 300 km out) is ½ σ_s [E₂(σ_t(top − z)) + E₂(σ_t(z − bottom))]."""
    from fastpath.beyond.sky_light import sky_table
    st = scene.build_storm(scene.with_overrides(tiny_scene, SUNSET))
    tab = sky_table(st, n_z=9, n_mu=257)
    mean = np.trapezoid(tab.K, tab.mu, axis=1) / 2.0
    lo, hi = st.scene.atmosphere.box()
    z = np.clip(tab.z, lo[2] + 1e-6, hi[2] - 1e-6)[:, None]
    s = st.air.sigma_t[None, :]
    want = 0.5 * st.air.sigma_s * (expn(2, s * (hi[2] - z)) + expn(2, s * (z - lo[2])))
    np.testing.assert_allclose(mean, want, rtol=2e-3)  # measured 4.6e-4 (the trapezoid over μ)


def test_a_ground_hides_the_sky_below(tiny_scene):
    from fastpath.beyond.sky_light import sky_table
    open_ = sky_table(scene.build_storm(scene.with_overrides(tiny_scene, SUNSET)), n_z=8)
    ground = sky_table(scene.build_storm(scene.with_overrides(tiny_scene, {**SUNSET, "ground.enabled": True,
                                                                              "ground.extent": 300.0})), n_z=8)
    assert ground.z[0] == 0.0 and open_.z[0] < 0.0
    # looking up from the ground, what scatters toward the eye came mostly from above: little changes; looking
    # down, the light would come from below, which the ground now hides
    up, down = ground.lookup(np.full(2, 0.5), np.array([1.0, -1.0])), open_.lookup(np.full(2, 0.5), np.array([1.0, -1.0]))
    assert np.all(up[1] < down[1]) and np.all(up >= 0)


def test_lookup_is_bilinear_between_the_nodes(tiny_scene):
    from fastpath.beyond.sky_light import sky_table
    tab = sky_table(scene.build_storm(scene.with_overrides(tiny_scene, SUNSET)), n_z=8, n_mu=9)
    np.testing.assert_allclose(tab.lookup(tab.z[3], tab.mu[5]), tab.K[3, 5], rtol=1e-12)
    zm, mm = 0.5 * (tab.z[3] + tab.z[4]), 0.5 * (tab.mu[5] + tab.mu[6])
    np.testing.assert_allclose(tab.lookup(zm, mm), tab.K[3:5, 5:7].mean(axis=(0, 1)), rtol=1e-12)
    np.testing.assert_allclose(tab.lookup(tab.z[-1] + 5.0, 2.0), tab.K[-1, -1], rtol=1e-12)  # clamped


def test_sky_table_needs_a_bounded_atmosphere(tiny_storm):
    from fastpath.beyond.sky_light import sky_table
    with pytest.raises(ValueError, match="atmosphere.bounded"):
        sky_table(tiny_storm)
