"""The exact fluence around a point source in an infinite medium (groundtruth.infinite_medium) against two
independent facts: its single-scattering limit (a 1D quadrature) and energy conservation."""

import math

import pytest
from scipy import integrate

from groundtruth.infinite_medium import collided_fluence, single_scattered_fluence, uncollided_fluence


@pytest.mark.parametrize("r", [0.3, 1.0, 3.0, 5.0])
def test_small_albedo_is_single_scattering(r):
    """As c → 0 the collided fluence is the once-scattered one; the second order adds about c (measured ratio
    1.0001–1.0002 at c = 1e-4)."""
    c = 1e-4
    assert collided_fluence(r, c) / single_scattered_fluence(r, c) == pytest.approx(1.0, abs=5e-4)


@pytest.mark.parametrize("c", [0.5, 0.9, 0.99, 0.999])
def test_collided_energy_is_absorbed_power(c):
    """Absorption takes all the source's power: (1 − c) ∫ φ dV = 1, so ∫ φ_c dV = c / (1 − c). Near c = 1
    the fluence reaches far (its diffusion length is about 1 / √(3 (1 − c)) mean free paths), so the
    integral runs in pieces out to 60 diffusion lengths."""
    far = 60.0 / math.sqrt(3.0 * (1.0 - c))
    edges = [1e-6] + [e for e in (1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0) if e < far] + [far]
    e = sum(integrate.quad(lambda r: 4 * math.pi * r * r * collided_fluence(r, c), a, b, limit=400)[0]
            for a, b in zip(edges[:-1], edges[1:]))
    assert e == pytest.approx(c / (1 - c), rel=1e-6)


def test_fluence_grows_with_albedo_and_falls_with_distance():
    vals = [collided_fluence(3.0, c) for c in (0.5, 0.9, 0.99, 0.999)]
    assert vals == sorted(vals)
    assert collided_fluence(1.0, 0.99) > collided_fluence(3.0, 0.99) > collided_fluence(5.0, 0.99)
    assert uncollided_fluence(1.0) == pytest.approx(math.exp(-1) / (4 * math.pi))


@pytest.mark.parametrize("r, c", [(1.0, 1.0), (1.0, -0.1), (0.0, 0.5), (-1.0, 0.5)])
def test_refuses_what_has_no_solution(r, c):
    with pytest.raises(ValueError):
        collided_fluence(r, c)
