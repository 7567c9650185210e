"""The multiple-scattering references against the exact fluence in grey air (experiments.infinite_medium):
the probe's solid angles, and each estimator's collided fluence against Case & Zweifel's solution."""

import math

import numpy as np
import pytest

from experiments.infinite_medium import Estimator, face_solid_angles, grey_air, measure


def test_cube_faces_cover_the_sphere():
    for n in (1, 4, 16):
        assert 6 * face_solid_angles(n).sum() == pytest.approx(4 * math.pi, rel=1e-12)
    om = face_solid_angles(8)
    assert om.max() == pytest.approx(om[3, 3]) and om.min() == pytest.approx(om[0, 0])


def test_grey_air_is_grey_and_isotropic(tiny_scene):
    import scene
    st = scene.build_storm(grey_air(tiny_scene, 0.9))
    np.testing.assert_allclose(st.air.sigma_t, 1.0, rtol=1e-12)
    np.testing.assert_allclose(st.air.sigma_s, 0.9, rtol=1e-12)
    assert st.n_metaballs == 0 and st.air.haze_g == 0.0


def test_volpath_cannot_take_a_survival_cap():
    with pytest.raises(ValueError, match="rr_max"):
        Estimator(integrator="volpath", rr_max=0.99)


@pytest.mark.parametrize("albedo, r, spp", [(0.9, 1.0, 16), (0.99, 3.0, 32)])
def test_reference_reaches_the_exact_fluence(mitsuba_variant, tiny_scene, albedo, r, spp):
    """Every order of the product path tracer around the source, within 4 standard errors of its passes
    and 4 %: the deficit of the 0.95 survival cap is gone (docs/multiple-scattering.md)."""
    row = measure(tiny_scene, albedo, r, Estimator(), face=8, spp=spp, passes=16)
    assert abs(row["z"]) < 4.0
    assert row["ratio"] == pytest.approx(1.0, abs=0.04)


@pytest.mark.slow
@pytest.mark.parametrize("est", [Estimator(), Estimator(sampling="directed")], ids=lambda e: e.name)
def test_reference_at_albedo_0999(mitsuba_variant, tiny_scene, est):
    row = measure(tiny_scene, 0.999, 3.0, est, face=8, spp=32, passes=16)
    assert abs(row["z"]) < 4.0 and row["ratio"] == pytest.approx(1.0, abs=0.04)


def test_directed_next_events_keep_the_exact_fluence_at_albedo_0999(mitsuba_variant, tiny_scene):
    """The light-directed density in the path's throughput made the variance infinite over ~1000 vertices
    (docs/multiple-scattering.md, Finding 3); as each vertex's next event it cannot."""
    row = measure(tiny_scene, 0.999, 1.0, Estimator(sampling="directed"), face=8, spp=32, passes=16)
    # measured 0.9987 ± 0.0048; the old path tracer 0.948 ± 0.0088 (z −5.9)
    assert abs(row["z"]) < 4.0 and row["ratio"] == pytest.approx(1.0, abs=0.015)
