"""Sample space (675/520/460 nm) <-> linear sRGB, through colour-science."""

import colour
import numpy as np
import pytest

from scene.colour_space import (linear_srgb_to_samples, samples_to_linear_srgb, samples_to_srgb_matrix,
                                to_display)
from scene.optics import WAVELENGTHS_NM


def test_flat_spectrum_is_neutral():
    np.testing.assert_allclose(samples_to_linear_srgb(np.ones(3)), np.ones(3), atol=1e-12)
    np.testing.assert_allclose(linear_srgb_to_samples([1.0, 1.0, 1.0]), np.ones(3), atol=1e-12)


def test_columns_are_the_monochromatic_colours_up_to_white_balance():
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    m = samples_to_srgb_matrix()
    for c, lam in enumerate(WAVELENGTHS_NM):
        rgb = colour.XYZ_to_RGB(cmfs[float(lam)], colour.RGB_COLOURSPACES["sRGB"])
        ratio = m[:, c] / rgb
        np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9)
        assert ratio[0] > 0
    # 675 nm is red, 520 nm green, 460 nm blue.
    assert np.argmax(m[:, 0]) == 0 and np.argmax(m[:, 1]) == 1 and np.argmax(m[:, 2]) == 2


@pytest.mark.parametrize("rgb", [(1.0, 0.5, 0.8), (0.8, 0.9, 1.0), (0.3, 0.3, 0.2)])
def test_round_trip_of_reachable_colours(rgb):
    s = linear_srgb_to_samples(rgb)
    assert np.all(s >= 0)
    np.testing.assert_allclose(samples_to_linear_srgb(s, clip=False), rgb, atol=1e-12)


def test_unreachable_colour_is_clipped_to_non_negative_samples():
    s = linear_srgb_to_samples([0.0, 1.0, 0.0])
    assert np.all(s >= 0)


def test_display_is_srgb_encoded_and_clipped():
    out = to_display(np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [0.5, 0.5, 0.5], [9.0, 9.0, 9.0]]))
    np.testing.assert_allclose(out[:3, 0], [0.0, 1.0, colour.cctf_encoding(0.5, function="sRGB")], atol=1e-9)
    np.testing.assert_allclose(out[3], 1.0)
