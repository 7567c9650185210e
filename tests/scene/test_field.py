"""The metaball field: Wyvill's function, its integrals, the lattice evaluation against a brute-force sum."""

import math

import numpy as np
import pytest
from scipy import integrate

from scene.field import (WYVILL_VOLUME_FACTOR, LatticeField, chord_integral, density_bruteforce, wyvill)


def test_wyvill_values_and_smooth_fall_off():
    assert wyvill(0.0) == 1.0
    assert wyvill(1.0) == 0.0 and wyvill(1.5) == 0.0
    np.testing.assert_allclose(wyvill(0.5), 1 - 4 / 9 / 64 + 17 / 9 / 16 - 22 / 9 / 4)
    a = np.linspace(0, 1, 1001)
    f = wyvill(a)
    assert np.all(np.diff(f) <= 1e-15), "f decreases monotonically"
    h = 1e-6
    assert abs((wyvill(1.0) - wyvill(1.0 - h)) / h) < 1e-5, "f'(R) = 0"
    assert abs((wyvill(h) - wyvill(0.0)) / h) < 1e-5, "f'(0) = 0"
    # Second order contact at R: f(1 − δ) ∝ δ².
    assert wyvill(1 - 1e-3) / wyvill(1 - 2e-3) == pytest.approx(0.25, rel=2e-3)


def test_volume_integral_closed_form():
    num, _ = integrate.quad(lambda r: 4 * math.pi * r * r * wyvill(r / 0.7), 0, 0.7)
    assert num == pytest.approx(WYVILL_VOLUME_FACTOR * 0.7**3, rel=1e-10)


@pytest.mark.parametrize("b", [0.0, 0.1, 0.35, 0.69, 0.7, 0.9])
def test_chord_integral_closed_form(b):
    R = 0.7
    w = math.sqrt(max(R * R - b * b, 0.0))  # the integrand is smooth on the chord, zero outside
    num, _ = integrate.quad(lambda t: wyvill(math.hypot(b, t) / R), -w, w, epsabs=1e-14, epsrel=1e-13)
    assert chord_integral(b, R) == pytest.approx(num, abs=1e-12)


@pytest.fixture(scope="module")
def sparse_field():
    rng = np.random.default_rng(7)
    q = rng.uniform(0.1, 2.0, size=(9, 7, 6)).astype(np.float32)
    q[rng.random(q.shape) < 0.5] = 0.0
    return LatticeField(q=q, origin=np.array([-1.0, 0.5, 2.0]), spacing=np.array([0.2, 0.25, 0.3]),
                        radius=0.41)


def test_lattice_field_matches_brute_force(sparse_field):
    rng = np.random.default_rng(8)
    lo, hi = sparse_field.bounds()
    pts = rng.uniform(lo - 0.2, hi + 0.2, size=(20000, 3))
    c, q = sparse_field.centres()
    pts[:2000] = c[rng.integers(0, len(c), 2000)] + rng.normal(0, 0.05, (2000, 3))
    ref = density_bruteforce(pts, c, q, sparse_field.radius)
    got = sparse_field.density(pts, chunk=4096)
    assert ref.max() > 1.0
    np.testing.assert_allclose(got, ref, atol=2e-6 * ref.max())


def test_field_is_zero_outside_its_bounds(sparse_field):
    lo, hi = sparse_field.bounds()
    pts = np.array([lo - 1e-6, hi + 1e-6, [lo[0] - 5, 0, 0], [100.0, 100.0, 100.0]])
    assert np.all(sparse_field.density(pts) == 0)


def test_field_shape_and_large_radius():
    q = np.zeros((4, 4, 4), dtype=np.float32)
    q[1, 2, 3] = 2.0
    fld = LatticeField(q=q, origin=np.zeros(3), spacing=np.full(3, 0.1), radius=0.55)
    c, qq = fld.centres()
    np.testing.assert_allclose(c, [[0.15, 0.25, 0.35]])
    pts = np.random.default_rng(1).uniform(-0.6, 1.0, size=(5, 7, 3))
    got = fld.density(pts)
    assert got.shape == (5, 7)
    np.testing.assert_allclose(got, density_bruteforce(pts, c, qq, 0.55), atol=1e-6)
    assert fld.density(c)[0] == pytest.approx(2.0)


def test_segment_integral_matches_trapezoid_and_chord():
    from scene.field import chord_integral, segment_integral, wyvill
    R, b = 0.3, 0.1
    u = np.linspace(-0.05, 0.2, 200001)
    assert segment_integral(b, -0.05, 0.2, R) == pytest.approx(np.trapezoid(wyvill(np.hypot(b, u) / R), u), rel=1e-9)
    assert segment_integral(b, -np.inf, np.inf, R) == pytest.approx(chord_integral(b, R), rel=1e-12)
    assert segment_integral(0.31, -1, 1, R) == 0.0


def test_line_integral_matches_a_sampled_field():
    from scene.field import density_bruteforce, line_integral
    rng = np.random.default_rng(0)
    c, q = rng.uniform(-1, 1, (50, 3)), rng.uniform(0, 1, 50)
    a, b = np.array([[-1.2, -1.0, -1.0]]), np.array([[1.0, 1.1, 0.9]])
    ts = np.linspace(0, 1, 20001)
    dense = np.trapezoid(density_bruteforce(a + ts[:, None] * (b - a), c, q, 0.3), ts) * np.linalg.norm(b - a)
    assert line_integral(a, b, c, q, 0.3)[0] == pytest.approx(dense, rel=1e-6)
