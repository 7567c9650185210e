"""Statistical comparison of Monte Carlo images (as Mitsuba 3's ``testing.py`` does).

Per pixel and channel, z = |test − expected| / sqrt(var_test + var_expected);
two-sided p-values; Šidák correction over all pixels and channels so that the
whole image is tested at ``alpha``. Heavy-tailed estimators (point lights in
media) occasionally underestimate a pixel's variance, so, like Mitsuba, a small
fraction of rejected pixels is tolerated; a global test on the image sum
catches small biases that no single pixel shows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import special


@dataclass
class ZTest:
    p_min: float
    alpha_sidak: float
    reject_fraction: float
    global_z: float
    z: np.ndarray

    def summary(self) -> str:
        return (f"min p = {self.p_min:.3g} (Šidák α = {self.alpha_sidak:.3g}), rejected {self.reject_fraction:.2%}, "
                f"global z = {self.global_z:.2f}")


def z_test(expected: np.ndarray, test: np.ndarray, var_test: np.ndarray, var_expected: np.ndarray | float = 0.0,
           mask: np.ndarray | None = None, alpha: float = 0.01, var_sum: float | None = None) -> ZTest:
    """Compare ``test`` (with the variance of its mean) to ``expected``, over ``mask`` pixels (H, W).
    ``var_sum``: the variance of the difference of the image sums where the pixels are not independent
    (photons shared by many pixels); by default the sum of the pixels' variances."""
    expected = np.asarray(expected, dtype=np.float64)
    test = np.asarray(test, dtype=np.float64)
    var = np.asarray(var_test, dtype=np.float64) + np.asarray(var_expected, dtype=np.float64)
    if mask is None:
        mask = np.ones(expected.shape[:2], dtype=bool)
    e, t, v = expected[mask], test[mask], np.maximum(var[mask], 1e-30)
    z = np.abs(t - e) / np.sqrt(v)
    p = special.erfc(z / np.sqrt(2.0))
    n = z.size
    alpha_s = 1.0 - (1.0 - alpha) ** (1.0 / n)
    global_z = float(abs(t.sum() - e.sum()) / np.sqrt(v.sum() if var_sum is None else var_sum))
    return ZTest(float(p.min()), alpha_s, float(np.mean(p < alpha_s)), global_z, z)


def assert_same_mean(expected, test, var_test, var_expected=0.0, mask=None, alpha=0.01,
                     max_reject_fraction=0.005, max_global_z=4.0, var_sum=None) -> ZTest:
    r = z_test(expected, test, var_test, var_expected, mask, alpha, var_sum)
    assert r.reject_fraction <= max_reject_fraction and r.global_z <= max_global_z, r.summary()
    return r
