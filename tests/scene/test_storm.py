"""The resolved model."""

import numpy as np

import scene


def test_build_is_deterministic_and_summarised(tiny_scene):
    a = scene.build_storm(tiny_scene)
    b = scene.storm._build.__wrapped__(a.hash, tiny_scene)  # uncached rebuild
    np.testing.assert_array_equal(a.grid, b.grid)
    np.testing.assert_array_equal(a.sources.position, b.sources.position)
    s = a.summary()
    assert s["point_sources"] == 10 and s["grid"] == [16, 16, 16] and s["metaballs"] == a.n_metaballs > 0
    assert s["hash"] == scene.scene_hash(tiny_scene)


def test_scene_package_imports_no_renderer():
    import subprocess
    import sys
    code = ("import sys, scene; scene.build_storm(scene.Scene()); "
            "bad = [m for m in ('mitsuba', 'drjit', 'moderngl', 'fastpath', 'groundtruth') if m in sys.modules]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_fig6_presets_carry_their_strokes_and_colours():
    from scene.colour_space import linear_srgb_to_samples

    from ..conftest import SCENES
    a = scene.build_storm(scene.load(SCENES / "fig6a.toml"))
    assert len(a.scene.strokes) == 2 and len(a.sources) == 100
    assert set(np.unique(a.segments.stroke)) == {0, 1}
    c = scene.build_storm(scene.load(SCENES / "fig6c.toml"))
    want = linear_srgb_to_samples(c.scene.strokes[0].color)
    got = c.sources.intensity.sum(axis=0)
    np.testing.assert_allclose(got / got.max(), want / want.max(), rtol=1e-9)


def test_with_fastpath_shares_the_physics(tiny_storm):
    import pytest

    import scene
    st = scene.with_fastpath(tiny_storm, truncation=15.0)
    assert st.scene.fastpath.truncation == 15.0 and st.physical_hash == tiny_storm.physical_hash
    assert st.hash != tiny_storm.hash and st.hash == scene.scene_hash(st.scene)
    assert st.field is tiny_storm.field and st.sources is tiny_storm.sources
    assert st.physical_hash == scene.build_storm(st.scene).physical_hash
    with pytest.raises(scene.SceneError, match="truncation"):
        scene.with_fastpath(tiny_storm, truncation=0.0)
    with pytest.raises(TypeError):
        scene.with_fastpath(tiny_storm, density=2.0)  # not a fast-path setting
