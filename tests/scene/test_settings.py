"""The settings model: the ``[fastpath]`` and ``[reference]`` blocks, their fragments and their hash."""

import dataclasses

import pytest

import scene
from scene.errors import SceneError
from scene.settings import ABLATIONS, MS_MODELS, fragment_names

FORMER_RENDER_BLOCK = """
[render]
table_size = 64
truncation = 1.5
epsilon = 0.2
transmittance = "raymarch"
spp = 64
"""


def test_every_fragment_validates_and_names_a_model():
    assert set(fragment_names()) == {f"ms-{n}" for n in MS_MODELS + ABLATIONS}
    for name in MS_MODELS + ABLATIONS:
        ms = scene.multiple_scattering_model(name)
        assert ms.active and ms.min_truncation_km == 15.0
    assert not scene.multiple_scattering_model("none").active


@pytest.mark.parametrize("name,cloud,glow,sky,air", [
    ("octaves", "octaves", "octaves", False, False), ("transport", "octaves", "transport", True, False),
    ("diffusion", "octaves", "transport", True, True), ("diffusion-cloud", "diffusion", "transport", True, True)])
def test_named_models(name, cloud, glow, sky, air):
    ms = scene.multiple_scattering_model(name)
    assert (ms.cloud, ms.glow, ms.sky, ms.cloud_lights_air) == (cloud, glow, sky, air)


def test_an_ablation_changes_one_part_of_its_model():
    a, d = scene.multiple_scattering_model("diffusion-buildup"), scene.multiple_scattering_model("diffusion")
    assert a.diffusion.air_buildup and not d.diffusion.air_buildup
    assert dataclasses.replace(a, diffusion=d.diffusion) == d


def test_an_unknown_fragment_is_refused(tiny_scene):
    with pytest.raises(SceneError, match="must be one of"):
        scene.with_fragment(tiny_scene, "ms-photons")


def test_the_table_truncation_is_raised_only_under_an_approximation(tiny_scene):
    f = tiny_scene.fastpath
    assert f.table_truncation == f.truncation == 1.5
    ms = scene.with_fragment(tiny_scene, "ms-octaves").fastpath
    assert ms.truncation == 1.5 and ms.table_truncation == 15.0


@pytest.mark.parametrize("path,value,allowed", [
    ("fastpath.multiple_scattering.octaves.n", 0, "[1, 16]"),
    ("fastpath.multiple_scattering.cloud", "photons", "one of"),
    ("fastpath.multiple_scattering.diffusion.look", "front", "one of"),
    ("fastpath.multiple_scattering.transport.photons", 10, "[1000, 100000000]"),
    ("fastpath.kernels.march_step", 0.0, "(0, 4]"),
    ("fastpath.table_spacing", "log", "one of"),
    ("fastpath.glow", "whole", "one of"),
    ("reference.sampling", "guided", "one of"),
    ("reference.passes", 3, "multiple of passes"),
    ("reference.seed", -1, "integer"),
])
def test_a_bad_setting_is_refused_with_its_path(tiny_scene, path, value, allowed):
    field = "reference.spp" if allowed == "multiple of passes" else path
    with pytest.raises(SceneError) as err:
        scene.with_overrides(tiny_scene, {path: value})
    assert str(err.value).startswith(field) and allowed in str(err.value)


def test_the_whole_ray_glow_has_no_multiple_scattering(tiny_scene):
    with pytest.raises(SceneError, match="sun2005"):
        scene.with_overrides(scene.with_fragment(tiny_scene, "ms-octaves"), {"fastpath.glow": "sun2005"})


def test_a_former_render_block_loads_into_the_new_blocks_and_hashes_alike(tiny_scene):
    text = scene.dumps(tiny_scene)
    assert "[render]" not in text and "[fastpath]" in text and "[reference]" in text
    body = "\n".join(line for line in text.splitlines())
    start = body.index("[fastpath]")
    old = body[:start] + FORMER_RENDER_BLOCK
    s = scene.loads(old)
    assert (s.fastpath.table_size, s.fastpath.transmittance, s.reference.spp) == (64, "raymarch", 64)
    assert scene.scene_hash(s) == scene.scene_hash(tiny_scene)
    with pytest.raises(SceneError, match="given twice"):
        scene.loads(old + "\n[fastpath]\nepsilon = 0.3\n")


def test_an_override_in_the_former_spelling_sets_the_new_field(tiny_scene):
    # results recorded their commands with --set render.*: they still run
    s = scene.with_overrides(tiny_scene, {"render.epsilon": 0.1, "render.spp": 128, "render.c_dist": 0.2})
    assert (s.fastpath.epsilon, s.reference.spp, s.fastpath.impostors.c_dist) == (0.1, 128, 0.2)


def test_new_settings_at_their_defaults_keep_the_hash_and_others_change_it(tiny_scene):
    same = scene.with_overrides(tiny_scene, {"fastpath.kernels.shells": 32, "reference.passes": 4})
    assert scene.scene_hash(same) == scene.scene_hash(tiny_scene)
    for path, value in (("fastpath.kernels.shells", 16), ("reference.integrator", "equiangular"),
                        ("fastpath.multiple_scattering.sky", True)):
        assert scene.scene_hash(scene.with_overrides(tiny_scene, {path: value})) != scene.scene_hash(tiny_scene)
    assert scene.physical_hash(scene.with_fragment(tiny_scene, "ms-diffusion")) == scene.physical_hash(tiny_scene)


def test_the_presets_hash_as_before_the_settings_moved(fig5_scene):
    # the hash the fig5 preset had with its former [render] block (results and references made before),
    # with the haze and stroke it had before issue #30 (experiments.regression.FIG5_STORED)
    before = {"air.haze_beta_550": 0.3, "strokes.0.start": [0.6, -0.4, 3.2]}
    assert scene.scene_hash(scene.with_overrides(fig5_scene, before)) == "03bd4468cfabf281"
