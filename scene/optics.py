"""Optical properties of air and cloud at the paper's three wavelength samples.

The paper samples λ at 675, 520 and 460 nm "corresponding to RGB" (§4.1); every
spectral quantity here is a length-3 array in that order, and both renderers
carry exactly these three channels (conversion to display RGB only for
previews: :mod:`scene.colour_space`).

Conventions:
* Coefficients σ_s, σ_t in km⁻¹; phase functions in sr⁻¹, normalised so that
  ∫ p dω = 1, as functions of cos θ, θ the scattering angle between the
  direction light travelled before and after scattering (θ = 0: forward).
* Paper Eq. 1's ρ_a F_λ(cos α) is σ_s,air(λ) p_air(λ, cos θ) and ρ_a κ_a is
  σ_t,air(λ); paper Eq. 10's κ_c ρ_c is σ_t,cloud.

Sources:
* Rayleigh cross-section: Bucholtz, "Rayleigh-scattering calculations for the
  terrestrial atmosphere", Appl. Opt. 34 (1995), Eq. 2,
  σ(λ) = 24π³ (n_s² − 1)² / (λ⁴ N_s² (n_s² + 2)²) · F_K(λ), with
  N_s = 2.54743×10¹⁹ cm⁻³ (288.15 K, 1013.25 hPa);
  refractive index of standard air: Peck & Reeder, J. Opt. Soc. Am. 62 (1972);
  King factor of air from its N₂, O₂, Ar, CO₂ parts: Bates (1984) as combined
  by Bodhaine et al., J. Atmos. Oceanic Technol. 16 (1999), Eqs. 23–27.
* Rayleigh phase function 3/(16π)(1 + cos²θ) (Chandrasekhar 1960; the small
  depolarisation correction is neglected).
* Henyey & Greenstein, Astrophys. J. 93 (1941):
  p(cos θ) = (1 − g²) / (4π (1 + g² − 2g cos θ)^{3/2}).
* Aerosol extinction spectral dependence: Ångström (1929), β ∝ λ^(−α).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .spec import AirSpec, CloudSpec

WAVELENGTHS_NM = np.array([675.0, 520.0, 460.0])
"""The paper's wavelength samples (§4.1), in the channel order of every image."""

N_S_CM3 = 2.54743e19
"""Molecular number density of standard air (288.15 K, 1013.25 hPa), cm⁻³ (Bucholtz 1995)."""

INV_4PI = 1.0 / (4.0 * math.pi)


def refractive_index_air(lambda_nm):
    """n_s of standard air (15 °C, 101325 Pa, 300 ppm CO₂), Peck & Reeder (1972)."""
    s2 = (1000.0 / np.asarray(lambda_nm, dtype=np.float64)) ** 2  # σ² in μm⁻²
    return 1.0 + 1e-8 * (8060.51 + 2480990.0 / (132.274 - s2) + 17455.7 / (39.32957 - s2))


def king_factor_air(lambda_nm):
    """Depolarisation (King) factor F_K of air, Bodhaine et al. (1999) Eqs. 23–27, 360 ppm CO₂."""
    l2 = (np.asarray(lambda_nm, dtype=np.float64) / 1000.0) ** 2  # μm²
    f_n2 = 1.034 + 3.17e-4 / l2
    f_o2 = 1.096 + 1.385e-3 / l2 + 1.448e-4 / l2**2
    c_co2 = 0.036
    return (78.084 * f_n2 + 20.946 * f_o2 + 0.934 * 1.0 + c_co2 * 1.15) / (78.084 + 20.946 + 0.934 + c_co2)


def rayleigh_cross_section(lambda_nm):
    """Rayleigh scattering cross-section per molecule of standard air, cm² (Bucholtz 1995, Eq. 2)."""
    n = refractive_index_air(lambda_nm)
    lam_cm = np.asarray(lambda_nm, dtype=np.float64) * 1e-7
    return (24.0 * math.pi**3 * (n * n - 1.0) ** 2 / (lam_cm**4 * N_S_CM3**2 * (n * n + 2.0) ** 2)
            * king_factor_air(lambda_nm))


def rayleigh_beta(lambda_nm):
    """β_R(λ): Rayleigh scattering coefficient of sea-level standard air, km⁻¹."""
    return rayleigh_cross_section(lambda_nm) * N_S_CM3 * 1e5  # cm⁻¹ → km⁻¹


def phase_isotropic(cos_theta):
    """1 / (4π), sr⁻¹."""
    return np.full_like(np.asarray(cos_theta, dtype=np.float64), INV_4PI)


def phase_rayleigh(cos_theta):
    """Rayleigh phase function 3/(16π) (1 + cos²θ), sr⁻¹."""
    c = np.asarray(cos_theta, dtype=np.float64)
    return 3.0 / (16.0 * math.pi) * (1.0 + c * c)


def phase_hg(cos_theta, g):
    """Henyey–Greenstein phase function, sr⁻¹; g > 0 scatters forward."""
    c = np.asarray(cos_theta, dtype=np.float64)
    denom = 1.0 + g * g - 2.0 * g * c
    return INV_4PI * (1.0 - g * g) / (denom * np.sqrt(denom))


@dataclass(frozen=True)
class AirOptics:
    """Uniform air at the three wavelength samples (arrays of shape (3,), km⁻¹)."""

    sigma_s_rayleigh: np.ndarray
    """Molecular scattering coefficient ρ_a β_R(λ)."""
    sigma_s_haze: np.ndarray
    """Aerosol scattering coefficient ρ_a ω_M β_M(λ)."""
    sigma_t: np.ndarray
    """Total extinction ρ_a κ_a = ρ_a (β_R + β_M) (Rayleigh absorption is zero)."""
    haze_g: float
    """HG asymmetry of the aerosol."""

    @property
    def sigma_s(self) -> np.ndarray:
        """Total scattering coefficient σ_s,air(λ), km⁻¹."""
        return self.sigma_s_rayleigh + self.sigma_s_haze

    @property
    def rayleigh_fraction(self) -> np.ndarray:
        """σ_s,R / σ_s per channel: the weight of the Rayleigh lobe in the mixture phase."""
        s = self.sigma_s
        return np.divide(self.sigma_s_rayleigh, s, out=np.zeros(3), where=s > 0)

    def phase(self, cos_theta) -> np.ndarray:
        """p_air(λ, cos θ) = (σ_s,R p_R + σ_s,M p_HG) / σ_s, sr⁻¹, shape (..., 3)."""
        c = np.asarray(cos_theta, dtype=np.float64)[..., None]
        w = self.rayleigh_fraction
        return w * phase_rayleigh(c) + (1.0 - w) * phase_hg(c, self.haze_g)

    def scattering_phase(self, cos_theta) -> np.ndarray:
        """σ_s,air(λ) p_air(λ, cos θ): the paper's ρ_a F_λ(cos α) (Eq. 1), km⁻¹ sr⁻¹."""
        c = np.asarray(cos_theta, dtype=np.float64)[..., None]
        return self.sigma_s_rayleigh * phase_rayleigh(c) + self.sigma_s_haze * phase_hg(c, self.haze_g)


def air_optics(air: AirSpec) -> AirOptics:
    """Resolve an :class:`AirSpec` to coefficients at :data:`WAVELENGTHS_NM`."""
    lam = WAVELENGTHS_NM
    b_r = rayleigh_beta(lam) if air.rayleigh else np.zeros(3)
    b_m = air.haze_beta_550 * (lam / 550.0) ** (-air.haze_angstrom)
    rho = air.density
    return AirOptics(
        sigma_s_rayleigh=rho * b_r,
        sigma_s_haze=rho * air.haze_albedo * b_m,
        sigma_t=rho * (b_r + b_m),
        haze_g=air.haze_g,
    )


@dataclass(frozen=True)
class CloudOptics:
    """Cloud droplets: σ_t,c = κ_c ρ_c (paper Eq. 10), σ_s,c = ω_c σ_t,c, HG phase."""

    kappa: float
    """κ_c: extinction per unit density, km⁻¹."""
    albedo: np.ndarray
    """ω_c per wavelength sample, shape (3,)."""
    g: float
    """HG asymmetry."""

    def sigma_t(self, rho) -> np.ndarray:
        """σ_t,c(λ) = κ_c ρ_c, km⁻¹, shape (..., 3) (grey)."""
        return self.kappa * np.asarray(rho, dtype=np.float64)[..., None] * np.ones(3)

    def sigma_s(self, rho) -> np.ndarray:
        """σ_s,c(λ) = ω_c κ_c ρ_c, km⁻¹, shape (..., 3)."""
        return self.albedo * self.kappa * np.asarray(rho, dtype=np.float64)[..., None]

    def phase(self, cos_theta) -> np.ndarray:
        """HG phase function of the droplets, sr⁻¹."""
        return phase_hg(cos_theta, self.g)


def cloud_optics(cloud: CloudSpec) -> CloudOptics:
    return CloudOptics(kappa=cloud.kappa, albedo=np.asarray(cloud.albedo, dtype=np.float64), g=cloud.g)
