"""The octave approximation of the cloud's multiple scattering (fastpath.beyond.multiple_scattering)."""

import numpy as np
import pytest

from fastpath.paper.cloud_light import gather
from fastpath.oracles.cloud_light import source_term_oracle
from fastpath.beyond.multiple_scattering import OctaveSettings, octave_factor
from fastpath.oracles.multiple_scattering import octave_oracle
from fastpath.paper.octree import build_octree
from fastpath.oracles.transmittance import optical_depth_oracle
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
    with pytest.raises(ValueError, match=next(iter(bad))):
        OctaveSettings(**bad)


def test_gather_with_octaves_matches_the_oracle(tiny_storm):
    """The gather (float32, per level) against the per-metaball sum in float64, ε = 0."""
    from fastpath.paper import lod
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
    from fastpath.paper.glow_table import build_octave_table, build_table, octave_air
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
    import scene
    from fastpath.renderer import FastRenderer
    from scene.settings import CLOUD_OCTAVES
    r = FastRenderer(ctx=gl_ctx)
    plain = r.render(tiny_storm, 32, 24)
    octaves = scene.MultipleScatteringSettings(cloud="octaves", glow="octaves")
    ms = r.render(scene.with_fastpath(tiny_storm, multiple_scattering=octaves), 32, 24)
    assert ms.info["multiple_scattering"] == vars(CLOUD_OCTAVES)
    assert np.all(ms.layers["view"] >= plain.layers["view"] - 1e-6 * plain.layers["view"].max())
    assert ms.layers["view"].sum() > 1.2 * plain.layers["view"].sum()  # measured 1.50 (tiny, 32×24)
    assert np.array_equal(ms.layers["strokes"], plain.layers["strokes"])  # the channels themselves are unchanged


def test_the_frame_records_its_models(gl_ctx, tiny_storm):
    """A named model's frame records what it ran: the diffusion's record says whether it gave the cloud's look
    and how many air sources it placed."""
    import scene
    from fastpath.renderer import FastRenderer
    r = FastRenderer(ctx=gl_ctx)
    f = r.render(scene.with_fastpath(tiny_storm, multiple_scattering=scene.multiple_scattering_model("diffusion")),
                 24, 18)
    assert f.info["glow_multiple_scattering"]["model"] == "transport" and f.info["sky_multiple_scattering"]
    assert f.info["cloud_diffusion"]["eye_emission"] is False and f.info["cloud_diffusion"]["air_sources"] == 16
    assert f.info["truncation_km"] == 15.0
