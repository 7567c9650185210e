"""Optics against published values and closed forms."""

import math

import numpy as np
import pytest
from scipy import integrate

from scene.optics import (WAVELENGTHS_NM, air_optics, cloud_optics, king_factor_air, phase_hg,
                          phase_isotropic, phase_rayleigh, rayleigh_beta, rayleigh_cross_section)
from scene.spec import AirSpec, CloudSpec


def test_rayleigh_cross_section_matches_bucholtz_1995():
    # Bucholtz, Appl. Opt. 34 (1995), Table 2: σ(0.55 μm) = 4.513e-27 cm² for standard air;
    # scattering coefficient at sea level 1.15e-2 km⁻¹ (0.0115 km⁻¹ ≈ τ 0.097 over the 8.4 km scale height).
    assert rayleigh_cross_section(550.0) == pytest.approx(4.513e-27, rel=0.01)
    assert rayleigh_beta(550.0) == pytest.approx(1.15e-2, rel=0.01)


def test_rayleigh_wavelength_dependence_is_close_to_lambda_minus_4():
    # Dispersion of n and F_K makes the exponent about 4.05–4.1 in the visible (Bucholtz 1995).
    b = rayleigh_beta(np.array([450.0, 650.0]))
    exponent = math.log(b[0] / b[1]) / math.log(650 / 450)
    assert 4.0 < exponent < 4.15


def test_king_factor_of_air_is_about_1_05():
    # Bodhaine et al. (1999), Table 1: F_air(550 nm) ≈ 1.0490 at 360 ppm CO₂.
    assert king_factor_air(550.0) == pytest.approx(1.049, abs=0.002)


def _sphere_integral(p):
    val, _ = integrate.quad(lambda mu: 2 * math.pi * p(mu), -1, 1, epsabs=1e-12, limit=200)
    return val


@pytest.mark.parametrize("g", [-0.5, 0.0, 0.3, 0.85, 0.95])
def test_hg_is_normalised_with_mean_cosine_g(g):
    assert _sphere_integral(lambda mu: phase_hg(mu, g)) == pytest.approx(1.0, rel=1e-8)
    assert _sphere_integral(lambda mu: mu * phase_hg(mu, g)) == pytest.approx(g, abs=1e-8)


def test_rayleigh_and_isotropic_are_normalised():
    assert _sphere_integral(phase_rayleigh) == pytest.approx(1.0, rel=1e-12)
    assert _sphere_integral(phase_isotropic) == pytest.approx(1.0, rel=1e-12)
    assert phase_rayleigh(1.0) == pytest.approx(3 / (8 * math.pi))


def test_air_mixture():
    air = air_optics(AirSpec(density=2.0, haze_beta_550=0.2, haze_angstrom=1.3, haze_albedo=0.8, haze_g=0.6))
    np.testing.assert_allclose(air.sigma_s_rayleigh, 2.0 * rayleigh_beta(WAVELENGTHS_NM))
    np.testing.assert_allclose(air.sigma_t - air.sigma_s_rayleigh,
                               2.0 * 0.2 * (WAVELENGTHS_NM / 550) ** -1.3)
    np.testing.assert_allclose(air.sigma_s_haze, 0.8 * (air.sigma_t - air.sigma_s_rayleigh))
    assert np.all(air.sigma_s <= air.sigma_t)
    for c in range(3):
        assert _sphere_integral(lambda mu: air.phase(mu)[..., c]) == pytest.approx(1.0, rel=1e-8)
    mu = np.linspace(-1, 1, 7)
    np.testing.assert_allclose(air.scattering_phase(mu), air.sigma_s * air.phase(mu))
    # Blue scatters more (Rayleigh + Ångström).
    assert air.sigma_s[2] > air.sigma_s[1] > air.sigma_s[0]


def test_rayleigh_only_and_vacuum():
    ray = air_optics(AirSpec(haze_beta_550=0.0))
    np.testing.assert_allclose(ray.sigma_s, ray.sigma_t)
    np.testing.assert_allclose(ray.phase(0.3), phase_rayleigh(0.3) * np.ones(3))
    vac = air_optics(AirSpec(density=0.0))
    assert np.all(vac.sigma_t == 0) and np.all(np.isfinite(vac.phase(0.2)))


def test_cloud_optics():
    c = cloud_optics(CloudSpec(kappa=30.0, albedo=(0.9, 0.95, 1.0), g=0.8))
    np.testing.assert_allclose(c.sigma_t(0.5), [15.0, 15.0, 15.0])
    np.testing.assert_allclose(c.sigma_s(np.array([0.5, 1.0])), [[13.5, 14.25, 15.0], [27.0, 28.5, 30.0]])
    assert c.phase(1.0) == pytest.approx(phase_hg(1.0, 0.8))
