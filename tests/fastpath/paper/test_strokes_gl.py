"""The strokes layer carries the channel's power whatever its drawn width."""

import numpy as np
import pytest

import scene
from fastpath.paper.strokes import render_strokes
from scene.strokes import Segments

CAM = scene.CameraSpec(position=(0.0, -5.0, 0.0), look_at=(0.0, 0.0, 0.0), fov_deg=40.0, width=200, height=150)


def _segments(p0, p1, width, intensity, level=0):
    n = len(p0)
    return Segments(p0=np.asarray(p0, float), p1=np.asarray(p1, float), level=np.full(n, level),
                    stroke=np.zeros(n, int), parent=np.full(n, -1), width_px=np.full(n, float(width)),
                    intensity=np.asarray(intensity, float).reshape(-1, 3) * np.ones((n, 3)))


@pytest.mark.parametrize("width", [1.0, 3.0, 7.0])
def test_irradiance_at_the_eye_equals_the_line_source(gl_ctx, width):
    # A segment of length 1 km at distance 5 km, perpendicular to the view; vacuum (σ_t = 0).
    seg = _segments([[-0.5, 0.0, 0.0]], [[0.5, 0.0, 0.0]], width, [2.0, 1.0, 0.5])
    img = render_strokes(gl_ctx, seg, CAM, np.zeros(3), CAM.width, CAM.height)
    pixel_sr = (2 * np.tan(np.radians(20.0)) / CAM.height) ** 2  # near the image centre
    E = img.sum(axis=(0, 1)) * pixel_sr
    # Irradiance of a line source of linear intensity I at distance r (small angle): ∫ I cos³ / r² dl.
    x = np.linspace(-0.5, 0.5, 20001)
    expected = np.trapezoid(1.0 / (25.0 + x * x) * (5.0 / np.sqrt(25.0 + x * x)) ** 3, x) * np.array([2.0, 1.0, 0.5])
    # Measured +2.76 % at widths 1, 3 and 7 px (the 41-px line gains about one pixel of length where its
    # ends are rasterised); the width independence is the point, the 4 % bound leaves that margin.
    np.testing.assert_allclose(E, expected, rtol=0.04)


def test_air_attenuates_and_dimmer_branches_are_dimmer(gl_ctx):
    main = _segments([[-0.5, 0.0, 0.3]], [[0.5, 0.0, 0.3]], 3.0, [1.0, 1.0, 1.0])
    clear = render_strokes(gl_ctx, main, CAM, np.zeros(3), 100, 75)
    hazy = render_strokes(gl_ctx, main, CAM, np.array([0.1, 0.2, 0.3]), 100, 75)
    ratio = hazy.sum(axis=(0, 1)) / clear.sum(axis=(0, 1))
    # Each point of the line is attenuated over its own distance r(x) = √(5² + 0.3² + x²).
    x = np.linspace(-0.5, 0.5, 2001)
    r = np.sqrt(25.0 + 0.09 + x * x)
    w = np.ones_like(x)  # pixel values along a line at constant depth weigh every x alike
    expected = [(np.exp(-s * r) * w).sum() / w.sum() for s in (0.1, 0.2, 0.3)]
    np.testing.assert_allclose(ratio, expected, rtol=2e-3)
    branch = _segments([[-0.5, 0.0, 0.3]], [[0.5, 0.0, 0.3]], 3.0, [0.25, 0.25, 0.25], level=2)
    np.testing.assert_allclose(render_strokes(gl_ctx, branch, CAM, np.zeros(3), 100, 75), 0.25 * clear, rtol=1e-5)


def test_overlapping_segments_do_not_add(gl_ctx):
    one = _segments([[-0.5, 0.0, 0.0]], [[0.5, 0.0, 0.0]], 3.0, [1.0, 1.0, 1.0])
    two = _segments([[-0.5, 0.0, 0.0]] * 2, [[0.5, 0.0, 0.0]] * 2, 3.0, [1.0, 1.0, 1.0])
    a = render_strokes(gl_ctx, one, CAM, np.zeros(3), 100, 75)
    b = render_strokes(gl_ctx, two, CAM, np.zeros(3), 100, 75)
    np.testing.assert_allclose(a, b)


def test_segments_behind_the_eye_are_clipped(gl_ctx):
    behind = _segments([[0.0, -6.0, 0.0]], [[0.3, -7.0, 0.0]], 3.0, [1.0, 1.0, 1.0])
    assert render_strokes(gl_ctx, behind, CAM, np.zeros(3), 50, 40).max() == 0
    crossing = _segments([[0.0, -6.0, 0.2]], [[0.0, 2.0, 0.2]], 3.0, [1.0, 1.0, 1.0])
    img = render_strokes(gl_ctx, crossing, CAM, np.zeros(3), 50, 40)
    assert np.isfinite(img).all() and img.max() > 0
