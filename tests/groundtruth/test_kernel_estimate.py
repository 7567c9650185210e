"""The image-space kernel estimate (groundtruth/kernel_estimate.py): its filter, its variance, its bias
estimate and its radius choice, on synthetic images whose truth is known."""

import numpy as np
import pytest

from groundtruth.kernel_estimate import Blur, estimate, filtered


def _blob(h=60, w=80, s=12.0, cx=None, cy=None):
    """A smooth (H, W, 3) image: a Gaussian of s pixels on a floor."""
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    cx = w / 2 if cx is None else cx
    cy = h / 2 if cy is None else cy
    g = 0.2 + np.exp(-0.5 * ((x - cx) ** 2 + (y - cy) ** 2) / s ** 2)
    return np.repeat(g[..., None], 3, axis=-1) * np.array([1.0, 0.8, 0.6])


def test_blur_keeps_a_constant_image_up_to_the_borders_and_r0_is_the_identity():
    img = np.full((20, 30, 3), 2.5)
    assert np.allclose(Blur(3.0, (20, 30)).apply(img), 2.5, rtol=1e-12)
    rng = np.random.default_rng(0)
    noise = rng.random((20, 30, 3))
    assert np.array_equal(Blur(0.0, (20, 30)).apply(noise), noise)


def test_filtered_variance_matches_the_spread_of_filtered_noise():
    """Var F_r = (1 − 2 k_pp) Var S + G_r² ∗ (Var S + Var A), checked by Monte Carlo over 4000 noisy images
    (S and A independent, per-pixel variances that vary across the image)."""
    rng = np.random.default_rng(1)
    h, w = 12, 16
    truth = _blob(h, w, s=5.0)
    var_s = 0.2 * rng.random((h, w, 3))
    var_a = 0.05 * rng.random((h, w, 3))
    fs = []
    for _ in range(4000):
        s = truth * 0.3 + rng.normal(size=truth.shape) * np.sqrt(var_s)
        a = truth + rng.normal(size=truth.shape) * np.sqrt(var_a)
        fs.append(filtered(s, var_s, a, var_a, 1.5)[0])
    _, var, _ = filtered(truth * 0.3, var_s, truth, var_a, 1.5)
    ratio = np.stack(fs).var(axis=0, ddof=1) / var
    # 4000 samples: the variance ratio's sd is about 0.022 per pixel
    assert abs(np.median(ratio) - 1.0) < 0.02
    assert np.percentile(np.abs(ratio - 1.0), 99) < 0.1


def test_the_semigroup_bias_estimate_matches_the_true_blur_bias_on_a_smooth_image():
    """b̂_r = G_√2r ∗ M − G_r ∗ M against the exact bias G_r ∗ M − M where M is smooth on the kernel's scale."""
    m = _blob(s=12.0)
    s = np.zeros_like(m)
    for r in (1.0, 2.0, 3.0):
        f, _, b = filtered(s, np.zeros_like(m), m, np.zeros_like(m), r)
        true = f - m
        inner = (slice(15, 45), slice(20, 60))  # away from the renormalised borders
        err = np.abs(b[inner] - true[inner]).max() / np.abs(true[inner]).max()
        assert err < 0.15 * r / 3.0 + 0.05, (r, err)


def test_the_radius_stops_at_an_edge_and_widens_on_the_flat_side():
    rng = np.random.default_rng(2)
    h, w = 40, 80
    truth = np.ones((h, w, 3))
    truth[:, w // 2:] = 3.0
    var = np.full((h, w, 3), 0.05)
    a = truth + rng.normal(size=truth.shape) * np.sqrt(var)
    s = np.zeros_like(a)
    est = estimate(s, np.zeros_like(a), a, var)
    assert np.median(est.radius[:, w // 2 - 2:w // 2 + 2]) <= 1.0
    assert np.median(est.radius[:, 5:15]) >= 4.0
    assert np.median(est.radius[:, 5:15]) > 3 * np.median(est.radius[:, w // 2 - 2:w // 2 + 2])


def test_the_reported_error_covers_the_actual_error():
    """z = (F − truth) / error over pixels of a smooth blob with noise: about 95 % within 2."""
    rng = np.random.default_rng(3)
    truth = _blob(s=10.0)
    single = 0.3 * truth
    var_a = 0.05 * truth ** 2
    zs = []
    for _ in range(8):
        a = truth + rng.normal(size=truth.shape) * np.sqrt(var_a)
        est = estimate(single, np.zeros_like(single), a, var_a)
        zs.append(((est.mean - truth).sum(-1) / est.sum_error()).ravel())  # the error the estimate reports
    z = np.abs(np.concatenate(zs))
    assert np.mean(z <= 2.0) > 0.9  # measured 0.948
    assert np.median(z) < 1.0  # measured 0.84


@pytest.mark.parametrize("scale", [1e-2, 1e-4, 1e-6])
def test_the_estimate_is_consistent_the_radii_shrink_as_the_noise_falls(scale):
    """With the noise → 0, F → M + S (the radii fall where the image is curved)."""
    rng = np.random.default_rng(4)
    truth = _blob(s=6.0)
    var = scale * truth ** 2
    a = truth + rng.normal(size=truth.shape) * np.sqrt(var)
    est = estimate(np.zeros_like(a), np.zeros_like(a), a, var)
    rel = np.abs(est.mean - truth).sum(-1) / truth.sum(-1)
    # measured: median 0.11–0.40 √scale, 99th percentile 0.95–3.0 √scale over the three scales
    assert np.median(rel) < 3.0 * np.sqrt(scale)
    assert np.percentile(rel, 99) < 30.0 * np.sqrt(scale) + 1e-6


def test_the_spread_of_passes_gives_the_variance_of_correlated_noise():
    """Passes whose noise is correlated across pixels (a light tracer's splats: here blobs of 3 px): the
    variance from the passes' spread (spread_variance) matches the spread of F over repeated renders, where
    the per-pixel variances (filtered's, pixels taken as independent) read several times low."""
    from scipy.ndimage import gaussian_filter

    from groundtruth.kernel_estimate import spread_variance
    rng = np.random.default_rng(3)
    h, w, n_pass = 16, 20, 8
    truth = _blob(h, w, s=6.0)
    var_s = np.full(truth.shape, 1e-4)
    radius = np.where(np.arange(w)[None, :] < w // 2, 2.0, 4.0) * np.ones((h, 1))  # two radii, as chosen

    def noise():  # unit-variance per pixel, correlated over ~3 px
        z = gaussian_filter(rng.normal(size=truth.shape), (3.0, 3.0, 0.0))
        return z / z.std()
    counts = [1, 2] * (n_pass // 2)
    fs, spread, pixelwise = [], [], []
    for _ in range(400):
        passes = [truth + 0.1 * noise() / np.sqrt(c) for c in counts]
        mean = sum(c * a for c, a in zip(counts, passes)) / sum(counts)
        s = 0.3 * truth + rng.normal(size=truth.shape) * np.sqrt(var_s)
        f = np.zeros_like(truth)
        for r in (2.0, 4.0):
            f = np.where((radius == r)[..., None], filtered(s, var_s, mean, 0.01 / sum(counts), r)[0], f)
        fs.append(f)
        spread.append(spread_variance(var_s, passes, counts, radius))
    for r in (2.0, 4.0):
        pixelwise.append(filtered(s, var_s, mean, np.full(truth.shape, 0.01 / sum(counts)), r)[1])
    truth_var = np.stack(fs).var(axis=0, ddof=1)
    ratio = np.mean(spread, axis=0) / truth_var
    assert abs(np.median(ratio) - 1.0) < 0.06  # measured 1.02 (400 renders of 8 passes)
    assert np.median(pixelwise[1] / truth_var) < 0.3  # independent pixels: measured 0.19
    with pytest.raises(ValueError, match="at least 2"):
        spread_variance(var_s, passes[:1], counts[:1], radius)
