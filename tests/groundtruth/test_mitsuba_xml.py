"""The Mitsuba XML export: it loads, uses stock plugins only, its grids round-trip, and where stock plugins are
exact it renders the reference's own scene (groundtruth.mitsuba_scene) within Monte Carlo noise."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

import scene
from groundtruth.mitsuba_xml import STOCK_PLUGINS, export_xml, plugin_types, read_vol, render_xml_moments, write_vol
from groundtruth.volume import medium_grids, sample_cloud

from ..stats import assert_same_mean

W, H = 24, 18
TAGS = {"scene", "default", "integrator", "medium", "shape", "bsdf", "emitter", "sensor", "film", "rfilter",
        "sampler", "phase", "volume", "transform", "scale", "translate", "lookat", "ref", "float", "integer",
        "string", "rgb", "point", "vector"}
EXACT = {"air.rayleigh": False, "air.haze_g": 0.85}
"""Haze and cloud share HG g = 0.85 and there is no Rayleigh: every lobe is one HG, so stock plugins are exact."""
SUNSET = {"atmosphere.bounded": True, "atmosphere.top": 12.0, "atmosphere.extent": 50.0,
          "atmosphere.sky_radiance": [0.001, 0.002, 0.004], "sun.enabled": True, "sun.elevation_deg": 10.0,
          "sun.irradiance": [0.5, 0.5, 0.5], "ground.enabled": True, "ground.extent": 40.0,
          "ground.albedo": [0.10, 0.13, 0.08]}
"""The tiny scene under a bounded atmosphere with sky, sun and ground: every element the export writes."""


@pytest.fixture(scope="module")
def exact_storm(tiny_scene):
    return scene.build_storm(scene.with_overrides(tiny_scene, {**EXACT, **SUNSET}))


def _var(m1, m2, spp):
    return np.maximum(m2 - m1 * m1, 0.0) / (spp - 1)


def _dict_render(storm, vol, scattering, spp, seed):
    import mitsuba as mi

    from groundtruth.mitsuba_scene import render_moments, storm_scene_dict
    m1, m2 = render_moments(mi.load_dict(storm_scene_dict(storm, vol, scattering=scattering, width=W, height=H,
                                                          spp=spp, seed=seed)), spp, seed)
    return m1, _var(m1, m2, spp)


def test_xml_loads_and_uses_only_stock_plugins(mitsuba_variant, tiny_storm, exact_storm, tmp_path):
    import mitsuba as mi
    for name, storm in (("tiny", tiny_storm), ("sunset", exact_storm)):
        e = export_xml(storm, tmp_path / name, scattering="single", width=W, height=H, spp=4,
                       volume=sample_cloud(storm, 2))
        root = ET.parse(e.xml).getroot()
        assert {el.tag for el in root.iter()} <= TAGS
        types = plugin_types(e.xml)
        assert types <= STOCK_PLUGINS, f"non-stock plugins: {types - STOCK_PLUGINS}"
        ms = mi.load_file(str(e.xml))
        extra = 2 if name == "sunset" else 0  # sky and sun
        assert len(ms.emitters()) == len(storm.sources) + extra
        assert len(ms.shapes()) == (3 if name == "sunset" else 1)  # cloud box (+ ground, air box)
        film = ms.sensors()[0].film()
        assert list(film.size()) == [W, H]
        ms = mi.load_file(str(e.xml), resx="8", resy="6", spp="2")  # the defaults are parameters
        assert list(ms.sensors()[0].film().size()) == [8, 6]
    assert {"rectangle", "diffuse", "constant", "directional"} <= types


def test_what_is_approximated_is_said(tmp_path, tiny_storm, exact_storm):
    vol = sample_cloud(tiny_storm, 1)
    e = export_xml(tiny_storm, tmp_path / "tiny", scattering="multiple", volume=vol)
    text = e.xml.read_text()
    assert not e.exact and any("w_R" in a for a in e.approximations) and any("w_c" in a for a in e.approximations)
    head = text[:text.index("<scene")]
    assert "Approximated" in head and all(a in head for a in e.approximations)
    assert 'name="max_depth" value="-1"' in text
    for c in range(3):  # one channel's weights: exact for that channel
        ec = export_xml(tiny_storm, tmp_path / f"c{c}", scattering="single", volume=vol, channel=c)
        assert ec.exact and f"channel {c}" in ec.xml.read_text()
    e = export_xml(exact_storm, tmp_path / "exact", volume=sample_cloud(exact_storm, 1))
    assert e.exact and plugin_types(e.xml) & {"blendphase", "rayleigh"} == set()
    clear = scene.build_storm(scene.with_overrides(tiny_storm.scene, {"cloud.generator": "none",
                                                                      "air.haze_beta_550": 0.0}))
    e = export_xml(clear, tmp_path / "rayleigh")
    assert e.exact and e.volumes == {} and "rayleigh" in plugin_types(e.xml) and "hg" not in plugin_types(e.xml)


def test_volume_files_round_trip(mitsuba_variant, tiny_storm, tmp_path):
    import mitsuba as mi
    vol = sample_cloud(tiny_storm, 2)
    e = export_xml(tiny_storm, tmp_path, volume=vol)
    want = medium_grids(tiny_storm, vol)
    want["cloud_weight"] = want["cloud_weight"].astype(np.float64).mean(axis=-1, keepdims=True)
    assert set(e.volumes) == set(want)
    nx, ny, nz = vol.rho.shape
    for name, path in e.volumes.items():
        g = mi.VolumeGrid(str(path))
        c = want[name].shape[-1]
        assert list(g.size()) == [nx, ny, nz] and g.channel_count() == c
        got = np.array(g).reshape(nz, ny, nx, c)
        np.testing.assert_array_equal(got, want[name].astype(np.float32))
        assert g.max() == pytest.approx(float(want[name].max()), rel=1e-6)
        data, lo, hi = read_vol(path)
        np.testing.assert_array_equal(data, got)
        np.testing.assert_allclose(lo, vol.lo, rtol=1e-6)
        np.testing.assert_allclose(hi, vol.hi, rtol=1e-6)
    with pytest.raises(ValueError):
        write_vol(tmp_path / "bad.vol", np.zeros((2, 2, 2, 2)), (0, 0, 0), (1, 1, 1))


@pytest.mark.parametrize("scattering", ["single", "multiple"])
def test_exact_scene_renders_the_reference(mitsuba_variant, exact_storm, tmp_path, scattering):
    """Cloud (from .vol files), air, sky, sun and ground with one HG lobe everywhere: the XML is the reference.

    Same seed: the same estimator on the same grids gives the same image up to float rounding. Another seed:
    independent noise, a z-test on the image sum (per-pixel variances) and per pixel."""
    import mitsuba as mi

    from groundtruth.backend import use_variant
    use_variant(mitsuba_variant)
    vol = sample_cloud(exact_storm, 2)
    spp, seed = (64 if scattering == "single" else 32), 5
    e = export_xml(exact_storm, tmp_path, scattering=scattering, width=W, height=H, spp=spp, seed=seed, volume=vol)
    assert e.exact
    d, vd = _dict_render(exact_storm, vol, scattering, spp, seed)
    x1, x2 = render_xml_moments(e.xml, scattering, spp, seed)
    assert d.sum() > 0
    assert abs(x1.sum() / d.sum() - 1.0) < 1e-3, "same seed, same estimator: equal up to rounding"
    if scattering == "single":  # the XML's own integrator gives the image render_xml_moments measures
        own = np.asarray(mi.render(mi.load_file(str(e.xml)), spp=spp, seed=seed), dtype=np.float64)
        np.testing.assert_allclose(own, x1, rtol=1e-4, atol=1e-6 * x1.max())
    x1, x2 = render_xml_moments(e.xml, scattering, spp, seed + 17)
    assert_same_mean(d, x1, _var(x1, x2, spp), vd)


def test_channel_export_is_exact_for_its_channel(mitsuba_variant, tiny_storm, tmp_path):
    """The tiny preset (Rayleigh + haze + cloud), single scattering, same seed: there the phase function enters
    only through its value at the next-event estimate, so the file for channel c gives the reference's channel c
    up to float rounding, while the channel-mean file is off in R and B by more than rounding."""
    from groundtruth.backend import use_variant
    use_variant(mitsuba_variant)
    vol = sample_cloud(tiny_storm, 2)
    spp, seed = 32, 1
    d, _ = _dict_render(tiny_storm, vol, "single", spp, seed)
    ratio = {}
    for c in (None, 0, 2):
        e = export_xml(tiny_storm, tmp_path / str(c), scattering="single", width=W, height=H, spp=spp, seed=seed,
                       volume=vol, channel=c)
        x, _ = render_xml_moments(e.xml, "single", spp, seed)
        ratio[c] = x.sum(axis=(0, 1)) / d.sum(axis=(0, 1))
    assert abs(ratio[0][0] - 1.0) < 1e-4 and abs(ratio[2][2] - 1.0) < 1e-4, ratio
    assert abs(ratio[None][0] - 1.0) > 1e-3 and abs(ratio[None][2] - 1.0) > 1e-3, ratio
