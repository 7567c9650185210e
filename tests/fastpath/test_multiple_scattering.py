"""The octave approximation of the cloud's multiple scattering (fastpath.multiple_scattering)."""

import numpy as np
import pytest

from fastpath.cloud_light import gather, source_term_oracle
from fastpath.multiple_scattering import OctaveSettings, octave_factor, octave_oracle
from fastpath.octree import build_octree
from fastpath.transmittance import optical_depth_oracle
from scene.optics import phase_hg


def test_octave_factor_matches_the_oracle():
    o = OctaveSettings(n=5, a=0.3, b=0.6, c=0.4)
    rng = np.random.default_rng(2)
    tau, cos = rng.uniform(0, 30, 50), rng.uniform(-1, 1, 50)
    got = octave_factor(tau, cos, 0.85, o)
    want = [octave_oracle(t, c, 0.85, o) for t, c in zip(tau, cos)]
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-12)


def test_one_octave_is_single_scattering():
    tau, cos = np.array([0.0, 1.0, 7.0]), np.array([0.9, -0.2, 0.3])
    np.testing.assert_allclose(octave_factor(tau, cos, 0.85, OctaveSettings(n=1)),
                               np.exp(-tau) * phase_hg(cos, 0.85), rtol=1e-6)
    np.testing.assert_allclose(octave_factor(tau, cos, 0.85, None), octave_factor(tau, cos, 0.85, OctaveSettings(n=1)))


def test_octaves_only_add_light():
    tau, cos = np.linspace(0, 40, 9), np.zeros(9)
    one = octave_factor(tau, cos, 0.85, OctaveSettings(n=1))
    four = octave_factor(tau, cos, 0.85, OctaveSettings(n=4))
    assert np.all(four >= one) and four[-1] > 1e3 * one[-1]  # deep in the cloud the higher orders dominate


@pytest.mark.parametrize("bad", [{"n": 0}, {"n": 17}, {"a": 0.0}, {"b": 1.5}, {"c": -0.1}])
def test_bad_octaves(bad):
    with pytest.raises(ValueError, match="octaves"):
        OctaveSettings(**bad)


def test_gather_with_octaves_matches_the_oracle(tiny_storm):
    """The gather (float32, per level) against the per-metaball sum in float64, ε = 0."""
    from fastpath import lod
    st = tiny_storm
    tree = build_octree(st.field)
    eye = np.asarray(st.scene.camera.position)
    cuts = [lod.select(tree, p, i, 0.0) for p, i in zip(st.sources.position, st.sources.intensity)]
    lv = tree.leaves
    taus = [optical_depth_oracle(p, lv.centres, lv.centres, lv.q, lv.radius, st.cloud.kappa) for p in st.sources.position]
    o = OctaveSettings(n=4, a=0.4, b=0.7, c=0.5)
    got = gather(tree, st, cuts, taus, eye, octaves=o)
    want = source_term_oracle(st, eye, lv.centres, lv.radius, np.array(taus), octaves=o)
    np.testing.assert_allclose(got, want, rtol=2e-5, atol=1e-7 * want.max())
    assert got.sum() > 1.5 * gather(tree, st, cuts, taus, eye).sum()


def test_octave_glow_table_is_the_sum_of_its_octaves(tiny_storm):
    """One table holds the octave sum of the glow (the lookup is linear in J): octave i of the air has
    σ_t × aⁱ, σ_s × bⁱ and the haze's g × cⁱ; N = 1 is the paper's table."""
    from fastpath.glow_table import build_octave_table, build_table, octave_air
    air = tiny_storm.air
    o = OctaveSettings(n=3, a=0.3, b=0.5, c=0.2)
    tab = build_octave_table(air, 5.0, o, 16, 16)
    parts = [build_table(octave_air(air, i, o), 5.0, 16, 16).plain() for i in range(3)]
    np.testing.assert_allclose(tab.J, sum(parts), rtol=1e-12)
    a2 = octave_air(air, 2, o)
    np.testing.assert_allclose(a2.sigma_t, air.sigma_t * 0.09)
    np.testing.assert_allclose(a2.sigma_s, air.sigma_s * 0.25)
    assert a2.haze_g == pytest.approx(air.haze_g * 0.04)
    np.testing.assert_allclose(build_octave_table(air, 5.0, OctaveSettings(n=1), 16, 16).J,
                               build_table(air, 5.0, 16, 16).plain())


def test_octaves_in_the_frame(gl_ctx, tiny_storm):
    from fastpath.multiple_scattering import CLOUD_OCTAVES, GLOW_OCTAVES
    from fastpath.renderer import FastRenderer
    r = FastRenderer(ctx=gl_ctx)
    plain = r.render(tiny_storm, 32, 24)
    ms = r.render(tiny_storm, 32, 24, octaves=CLOUD_OCTAVES, glow_ms=GLOW_OCTAVES)
    assert ms.info["multiple_scattering"] == vars(CLOUD_OCTAVES)
    assert np.all(ms.layers["view"] >= plain.layers["view"] - 1e-6 * plain.layers["view"].max())
    assert ms.layers["view"].sum() > 1.2 * plain.layers["view"].sum()  # measured 1.50 (tiny, 32×24)
    assert np.array_equal(ms.layers["strokes"], plain.layers["strokes"])  # the channels themselves are unchanged


def test_named_models():
    from fastpath.glow_transport import TransportSettings
    from fastpath.multiple_scattering import DEFAULT_MS_MODEL, MS_MODELS, describe, ms_model
    assert DEFAULT_MS_MODEL in MS_MODELS
    assert isinstance(ms_model("transport")["glow_ms"], TransportSettings)
    assert describe(ms_model("octaves"))["glow_ms"]["model"] == "octaves"
    assert ms_model("diffusion")["octaves"] is not None and not ms_model("diffusion")["diffusion"].eye_emission
    assert "octaves" not in ms_model("diffusion-cloud") and ms_model("diffusion-cloud")["diffusion"].eye_emission
    assert describe(ms_model("diffusion"))["diffusion"]["model"] == "diffusion"
    with pytest.raises(ValueError, match="multiple scattering = 'photons'"):
        ms_model("photons")


def test_ablations_leave_out_one_part():
    """diffusion-unshadowed is diffusion with the isotropic glow (no shadow from the sources), nothing else."""
    from fastpath.multiple_scattering import ABLATIONS, MS_MODELS, ms_ablation, ms_model
    assert not set(ABLATIONS) & set(MS_MODELS)
    a, d = ms_ablation("diffusion-unshadowed"), ms_model("diffusion")
    assert d["diffusion"].direct_shadow and not a["diffusion"].direct_shadow
    assert {k: v for k, v in a.items() if k != "diffusion"} == {k: v for k, v in d.items() if k != "diffusion"}
    assert vars(a["diffusion"]) == {**vars(d["diffusion"]), "direct_shadow": False}
    with pytest.raises(ValueError, match="ablation = 'x'"):
        ms_ablation("x")
