"""The exact fluence around an isotropic point source in an infinite homogeneous medium that scatters
isotropically: the closed-form check of the multiple-scattering references.

The transform solution (Case & Zweifel, "Linear Transport Theory", 1967, ch. 6; d'Eon, "A Hitchhiker's
Guide to Multiple Scattering", 2016, the point-source Green's function): in units where σ_t = 1, a source
of unit power gives the 3D Fourier transform of the fluence φ̂(k) = L(k) / (1 − c L(k)), L(k) = arctan(k)/k,
c the single-scattering albedo; L alone is the uncollided part e^{−r}/(4π r²). So the collided fluence, the
light scattered at least once, is

    φ_c(r) = 1/(2π² r) ∫₀^∞ k sin(k r) c L(k)² / (1 − c L(k)) dk,

a Fourier sine integral done here by QUADPACK's QAWO/QAWF rules. In physical units a source of power P
(W) in a medium of extinction σ_t (km⁻¹) gives P σ_t² φ_c(σ_t r) (W km⁻²), and φ_c is what a camera at r
integrates over its sphere of directions: ∫ L_scattered dω.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import integrate

_K_SPLIT = 40.0
"""The wavenumber above which the sine integral runs on QAWF's rule for an infinite range."""


def _transform(k: float, albedo: float) -> float:
    """k c L(k)² / (1 − c L(k)): the collided fluence's transform times k (sine-integral weight apart)."""
    ell = math.atan(k) / k if k > 1e-8 else 1.0 - k * k / 3.0
    return k * albedo * ell * ell / (1.0 - albedo * ell)


def collided_fluence(r: float, albedo: float) -> float:
    """φ_c(r): the fluence of the light scattered at least once, at r mean free paths from a source of unit
    power in a medium of unit extinction and single-scattering albedo ``albedo`` in [0, 1)."""
    if not 0.0 <= albedo < 1.0:
        raise ValueError(f"albedo = {albedo}: must be in [0, 1)")
    if not r > 0.0:
        raise ValueError(f"r = {r}: must be > 0")
    if albedo == 0.0:
        return 0.0
    f = lambda k: _transform(k, albedo)  # noqa: E731
    # the integrand's peak near k = 0 has width √(3(1 − c)): give QUADPACK its scale
    width = math.sqrt(3.0 * (1.0 - albedo))
    points = sorted({min(_K_SPLIT, w) for w in (0.5 * width, width, 4.0 * width)})
    head, edges = 0.0, [0.0, *points, _K_SPLIT]
    for a, b in zip(edges[:-1], edges[1:]):
        if b > a:
            head += integrate.quad(f, a, b, weight="sin", wvar=r, limit=400, epsabs=0.0, epsrel=1e-10)[0]
    with warnings.catch_warnings():  # QAWF's cycle warnings at small r; the tests bound the whole
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        tail = integrate.quad(f, _K_SPLIT, np.inf, weight="sin", wvar=r, limit=400, epsabs=1e-13)[0]
    return (head + tail) / (2.0 * math.pi ** 2 * r)


def single_scattered_fluence(r: float, albedo: float) -> float:
    """φ₁(r): the fluence of the light scattered exactly once, by a 1D quadrature in the sum u = s₁ + s₂ of a
    scattering point's distances to the source and to r,

        φ₁(r) = c / (4π r) ∫_r^∞ e^{−u}/u · ln((u + r)/(u − r)) du,

    which is φ_c's limit as c → 0 divided by nothing: an independent check of :func:`collided_fluence`."""
    f = lambda u: math.exp(-u) / u * math.log((u + r) / (u - r))  # noqa: E731
    val = integrate.quad(f, r, r + 1.0, limit=200)[0] + integrate.quad(f, r + 1.0, np.inf, limit=200)[0]
    return albedo * val / (4.0 * math.pi * r)


def uncollided_fluence(r: float) -> float:
    """φ₀(r) = e^{−r} / (4π r²): the source's own light at r (unit power, unit extinction)."""
    return math.exp(-r) / (4.0 * math.pi * r * r)
