"""Point sources: count, spacing, placement on segments, intensity I_k = (linear intensity) × Δl."""

import numpy as np
import pytest

from scene.sources import place_sources
from scene.spec import SourcesSpec, StrokeSpec
from scene.strokes import grow_stroke


@pytest.fixture
def stroke():
    return grow_stroke(StrokeSpec(seed=3, branch_probability=0.3, ratio=0.5, intensity=10.0))


@pytest.mark.parametrize("n", [1, 7, 50, 500])
def test_count_is_exact_and_spacing_covers_the_strokes(stroke, n):
    src = place_sources(stroke, SourcesSpec(count=n))
    assert len(src) == n
    np.testing.assert_allclose(src.spacing * n, stroke.lengths.sum(), rtol=1e-12)


def test_spacing_mode_rounds_the_count(stroke):
    total = stroke.lengths.sum()
    src = place_sources(stroke, SourcesSpec(spacing=0.1, count=None))
    assert len(src) == round(total / 0.1)
    assert abs(src.spacing - 0.1) <= 0.1 / len(src)


def test_sources_lie_on_their_segments(stroke):
    src = place_sources(stroke, SourcesSpec(count=200))
    a, b = stroke.p0[src.segment], stroke.p1[src.segment]
    ab = b - a
    t = np.sum((src.position - a) * ab, axis=1) / np.sum(ab * ab, axis=1)
    assert np.all((t >= -1e-9) & (t <= 1 + 1e-9))
    np.testing.assert_allclose(a + t[:, None] * ab, src.position, atol=1e-9)


def test_adjacent_sources_on_one_segment_are_delta_l_apart():
    seg = grow_stroke(StrokeSpec(seed=1, branch_probability=0.0, segment_length=1.0, length=4.0,
                                 start=(0, 0, 10.0)))
    src = place_sources(seg, SourcesSpec(count=40))
    same = src.segment[1:] == src.segment[:-1]
    gaps = np.linalg.norm(np.diff(src.position, axis=0), axis=1)[same]
    np.testing.assert_allclose(gaps, src.spacing, rtol=1e-9)


def test_intensity_is_linear_intensity_times_spacing(stroke):
    src = place_sources(stroke, SourcesSpec(count=300))
    np.testing.assert_allclose(src.intensity, stroke.intensity[src.segment] * src.spacing)
    # Total power converges to the integral of the linear intensity along the strokes.
    exact = np.sum(stroke.intensity[:, 0] * stroke.lengths)
    fine = place_sources(stroke, SourcesSpec(count=20000)).intensity[:, 0].sum()
    assert abs(fine - exact) / exact < 1e-3


def test_uniform_channel_conserves_power_exactly():
    seg = grow_stroke(StrokeSpec(seed=2, branch_probability=0.0, intensity=7.0))
    src = place_sources(seg, SourcesSpec(count=13))
    np.testing.assert_allclose(src.intensity[:, 1].sum(), 7.0 * seg.lengths.sum(), rtol=1e-12)
