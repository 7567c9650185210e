"""What the truncation T keeps of the glow, and the T that keeps a given share (glow-study, compare)."""

import math

import numpy as np

from experiments.truncation import kept_fraction, truncation_keeping


def test_the_share_kept_grows_with_T_to_the_whole_ray(tiny_storm):
    shares = [kept_fraction(tiny_storm, T).min() for T in (0.5, 1.5, 5.0, 50.0)]
    assert all(a < b for a, b in zip(shares, shares[1:]))
    assert shares[-1] > 0.9999


def test_the_T_found_is_the_smallest_that_keeps_the_share(tiny_storm):
    T = truncation_keeping(tiny_storm, 0.99, rel_tol=0.01)
    assert 1.5 < T < 50.0
    assert np.all(kept_fraction(tiny_storm, T) >= 0.99)
    assert np.any(kept_fraction(tiny_storm, T / 1.02) < 0.99)
    assert truncation_keeping(tiny_storm, 0.99, T_max=2.0) == math.inf
