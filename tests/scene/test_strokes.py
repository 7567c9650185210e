"""Reed–Wyvill strokes: determinism, branching ratios, aiming, connectivity, the ground."""

import numpy as np
import pytest

from scene.spec import StrokeSpec
from scene.strokes import grow_stroke, grow_strokes


def _same(a, b):
    for f in ("p0", "p1", "level", "parent", "width_px", "intensity"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


def test_same_seed_same_stroke_other_seed_other_stroke():
    spec = StrokeSpec(seed=11, branch_probability=0.3)
    _same(grow_stroke(spec), grow_stroke(spec))
    other = grow_stroke(StrokeSpec(seed=12, branch_probability=0.3))
    assert len(other) != len(grow_stroke(spec)) or not np.allclose(other.p1, grow_stroke(spec).p1)


def test_width_and_intensity_scale_by_ratio_per_level():
    spec = StrokeSpec(seed=4, branch_probability=0.6, branch_levels=3, ratio=0.4, width_px=5.0,
                      intensity=100.0, stop_z=-100.0)
    seg = grow_stroke(spec)
    assert seg.level.max() >= 2, "the test needs branches of level 2"
    np.testing.assert_allclose(seg.width_px, 5.0 * 0.4 ** seg.level)
    np.testing.assert_allclose(seg.intensity[:, 0], 100.0 * 0.4 ** seg.level)
    # A child is exactly one level below its parent (or on the same channel).
    child = seg.parent >= 0
    dl = seg.level[child] - seg.level[seg.parent[child]]
    assert set(np.unique(dl)) <= {0, 1}


def test_segments_are_connected_to_their_parents():
    seg = grow_stroke(StrokeSpec(seed=5, branch_probability=0.4, stop_z=-100.0))
    child = np.flatnonzero(seg.parent >= 0)
    np.testing.assert_allclose(seg.p0[child], seg.p1[seg.parent[child]], atol=1e-12)
    assert np.sum(seg.parent < 0) == 1


@pytest.mark.parametrize("seed", range(8))
def test_aimed_main_channel_ends_on_its_target(seed):
    target = (2.0, 1.0, 0.5)
    spec = StrokeSpec(start=(0.0, 0.0, 4.0), target=target, seed=seed, branch_probability=0.2)
    seg = grow_stroke(spec)
    main = np.flatnonzero(seg.level == 0)
    np.testing.assert_allclose(seg.p1[main[-1]], target, atol=1e-9)
    assert np.all(seg.p0[main[0]] == np.array(spec.start))


def test_free_channel_has_its_length_and_stops_at_the_ground():
    spec = StrokeSpec(start=(0.0, 0.0, 50.0), length=3.0, seed=2, branch_probability=0.0)
    seg = grow_stroke(spec)
    np.testing.assert_allclose(seg.lengths.sum(), 3.0, rtol=1e-9)
    low = grow_stroke(StrokeSpec(start=(0, 0, 1.0), length=20.0, seed=2, branch_probability=0.3))
    assert np.all(low.p1[:, 2] >= -1e-12) and np.all(low.p0[:, 2] >= -1e-12)
    assert np.isclose(low.p1[low.level == 0][-1, 2], 0.0)


def test_mean_turning_angle_follows_the_spec():
    spec = StrokeSpec(start=(0, 0, 200.0), length=90.0, segment_length=0.2, seed=1, branch_probability=0.0,
                      angle_mean_deg=16.0, angle_sd_deg=4.0, aim=0.01)
    seg = grow_stroke(spec)
    d = (seg.p1 - seg.p0) / seg.lengths[:, None]
    ang = np.degrees(np.arccos(np.clip(np.sum(d[1:] * d[:-1], axis=1), -1, 1)))
    assert abs(np.median(ang) - 16.0) < 1.0


def test_several_strokes_are_indexed(fig5_scene):
    two = (fig5_scene.strokes[0], StrokeSpec(seed=9, start=(3.0, 0.0, 3.0)))
    seg = grow_strokes(two)
    assert set(np.unique(seg.stroke)) == {0, 1}
    first = np.flatnonzero(seg.stroke == 1)[0]
    assert seg.parent[first] == -1
    child = seg.parent >= 0
    assert np.all(seg.stroke[child] == seg.stroke[seg.parent[child]])


def test_colour_goes_through_the_sample_conversion():
    white = grow_stroke(StrokeSpec(seed=0, color=(1.0, 1.0, 1.0), intensity=2.0))
    np.testing.assert_allclose(white.intensity[0], [2.0, 2.0, 2.0], rtol=1e-9)
    pink = grow_stroke(StrokeSpec(seed=0, color=(1.0, 0.5, 0.8), intensity=2.0))
    assert pink.intensity[0, 0] > pink.intensity[0, 1] and np.all(pink.intensity > 0)
