"""The multiple-scattering glow table from a point source's radiative transfer (fastpath.beyond.glow_transport)."""

import numpy as np
import pytest

from fastpath.paper.glow_table import build_table, glow_lookup
from fastpath.beyond.glow_transport import (AirBuildup, air_buildup, air_source_functions,
                                     azimuthal_phase, build_transport_table, cached_transport, source_function,
                                     source_slab)
from fastpath.renderer import FastRenderer
import scene
from scene.optics import phase_hg, phase_rayleigh
from scene.settings import TransportSettings

FAST = TransportSettings(photons=40_000, n_tau=48)


def _mixture(cos, w_r, g):
    return w_r * phase_rayleigh(cos) + (1 - w_r) * phase_hg(cos, g)


def test_first_collisions_match_the_single_scattering_closed_form():
    """The tally of the photons' first collisions is ĵ_1 = ω p(μ) e^{−τ} / τ² (shell-averaged): the
    normalisation (4π / N per photon), the shell volumes and p̄ at ν = 1 in one check."""
    w_r, g, om = 0.05, 0.7, 0.9
    fn = source_function(om, w_r, g, 6.0, TransportSettings(photons=100_000, n_tau=24), first_order=True)
    e = fn.tau_edges
    shell = 4 * np.pi * (np.exp(-e[:-1]) - np.exp(-e[1:])) / (4 * np.pi / 3 * (e[1:] ** 3 - e[:-1] ** 3))
    want = om * shell[:, None] * _mixture(fn.mu, w_r, g)[None, :]
    z = (fn.j - want) / np.maximum(fn.stderr, 1e-300)
    near = slice(0, 12)  # τ < 3: enough photons per shell for the batch error to be meaningful
    assert np.all(np.abs(z[near]) < 5.0), np.abs(z[near]).max()  # measured 2.8
    np.testing.assert_allclose(fn.j[:6], want[:6], rtol=0.03)    # τ < 1.5; measured 1.8 %


def test_a_slab_loses_the_first_collisions_beyond_its_top_by_the_shell_share_above_it():
    """A photon that leaves the air is lost: with the top a optical depths above the source (and no bottom),
    a shell of radius τ > a keeps the share (1 + a/τ) / 2 of its first collisions (the zone z ≤ a of its
    sphere), and a shell inside the slab keeps them all."""
    st = TransportSettings(photons=200_000, n_tau=24)
    a = 1.5
    free = source_function(0.9, 0.05, 0.7, 6.0, st, first_order=True)
    slab = source_function(0.9, 0.05, 0.7, 6.0, st, first_order=True, slab=(1e9, a))
    c = 0.5 * (free.tau_edges[1:] + free.tau_edges[:-1])
    inside = free.tau_edges[1:] <= a
    np.testing.assert_array_equal(slab.j[inside], free.j[inside])  # the same photons, none lost yet
    share = np.where(c > a, 0.5 * (1 + a / c), 1.0)
    ratio = slab.j[:, -1] / free.j[:, -1]
    beyond = (free.tau_edges[:-1] >= a) & (c < 4.0)  # enough photons per shell
    np.testing.assert_allclose(ratio[beyond], share[beyond], rtol=0.06)  # measured 3.2 %


def test_a_slab_wider_than_every_path_is_unbounded_air():
    st = TransportSettings(photons=20_000, n_tau=16)
    free = source_function(0.9, 0.05, 0.7, 3.0, st)
    wide = source_function(0.9, 0.05, 0.7, 3.0, st, slab=(1e9, 1e9))
    np.testing.assert_array_equal(wide.j, free.j)
    thin = source_function(0.9, 0.05, 0.7, 3.0, st, slab=(0.05, 0.2))
    assert thin.emitted < 0.2 * free.emitted  # the thin air keeps few of the higher orders (measured 0.05)
    with pytest.raises(ValueError, match="slab"):
        source_function(0.9, 0.05, 0.7, 3.0, st, slab=(-1.0, 1.0))


def test_source_slab_is_the_air_under_and_over_the_sources(tiny_scene):
    import scene
    assert source_slab(scene.build_storm(tiny_scene)) is None  # unbounded air
    s = scene.with_overrides(tiny_scene, {"atmosphere.bounded": True, "atmosphere.top": 12.0,
                                          "atmosphere.bottom": -1.0})
    st = scene.build_storm(s)
    z = np.average(st.sources.position[:, 2], weights=st.sources.intensity.sum(axis=1))
    assert source_slab(st) == pytest.approx((z + 1.0, 12.0 - z))


def test_emitted_power_of_the_higher_orders_is_conserved():
    """In an absorbing medium every order n ≥ 2 emits 4π ωⁿ W per W sr⁻¹: in all 4π ω²/(1 − ω)
    (photons followed far enough that none leaves; measured 0.99988 of it)."""
    fn = source_function(0.5, 0.0, 0.0, 40.0, TransportSettings(photons=50_000, kill_margin=10.0))
    assert fn.emitted == pytest.approx(4 * np.pi * 0.25 / 0.5, rel=0.01)


def test_photons_beyond_the_kill_radius_carry_little():
    """Dropping photons 6 rather than 12 optical depths past τ_max changes ĵ inside by < 1 % (measured 0.3 %)."""
    a = source_function(0.904, 0.048, 0.7, 7.0, TransportSettings(photons=60_000, kill_margin=6.0, seed=1))
    b = source_function(0.904, 0.048, 0.7, 7.0, TransportSettings(photons=60_000, kill_margin=12.0, seed=1))
    r2 = (0.5 * (a.tau_edges[1:] + a.tau_edges[:-1])) ** 2
    ratio = (b.j * r2[:, None]).sum() / (a.j * r2[:, None]).sum()
    assert ratio == pytest.approx(1.0, abs=0.01)


def test_azimuthal_phase_is_the_phase_where_one_direction_is_radial():
    mu = np.linspace(-1, 1, 9)
    got = azimuthal_phase(np.array([1.0, -1.0]), mu, 0.3, 0.6)
    np.testing.assert_allclose(got[0], _mixture(mu, 0.3, 0.6), rtol=1e-12)
    np.testing.assert_allclose(got[1], _mixture(-mu, 0.3, 0.6), rtol=1e-12)
    # normalised over the sphere of ω for any ν: 2π ∫ p̄ dμ = 1
    fine = np.linspace(-1, 1, 4001)
    p = azimuthal_phase(np.array([0.3]), fine, 0.3, 0.6)[0]
    assert 2 * np.pi * np.trapezoid(p, fine) == pytest.approx(1.0, rel=2e-3)


def test_table_adds_the_ray_integral_of_the_higher_orders(tiny_storm):
    """The table less the paper's (Eq. 5) against a direct quadrature in u of v ∫ σ_t³ ĵ(σ_t s, −u/s)
    e^{−σ_t (u − u_eye)} du at interior nodes, from the same ĵ."""
    air, T = tiny_storm.air, 4.0
    fns = air_source_functions(air, T, FAST)
    tab = build_transport_table(air, T, 33, 33, settings=FAST, functions=fns)
    base = build_table(air, T, 33, 33)
    ms = tab.J - base.plain()
    assert np.all(ms[0] == 0.0)                          # v = 0: the higher orders' integrand is finite
    assert np.all(ms >= 0.0) and ms.max() > 0.0
    u_nodes, v_nodes = tab.u_nodes(), tab.v_nodes()
    for iv, iu in ((1, 5), (4, 16), (10, 20), (20, 2), (32, 31)):
        v, u_eye = v_nodes[iv], u_nodes[iu]
        u = np.linspace(u_eye, T, 20001)
        s = np.sqrt(u * u + v * v)
        for c in range(3):
            sig = air.sigma_t[c]
            f = sig ** 3 * fns[c](sig * s, -u / s) * np.exp(-sig * (u - u_eye))
            want = v * np.trapezoid(f, u)
            assert ms[iv, iu, c] == pytest.approx(want, rel=5e-3, abs=1e-9), (iv, iu, c)  # measured 0.09 %


def test_higher_orders_brighten_the_glow_more_in_blue(tiny_storm):
    """Rayleigh's λ⁻⁴ makes the blue air optically thicker: its higher orders add more (the reference's
    multiple/single ratio on tiny's air is 2.5 / 3.5 / 4.4, results/ms-study/tiny-air-only)."""
    air = tiny_storm.air
    tab = build_transport_table(air, 15.0, 33, 33, settings=FAST)
    base = build_table(air, 15.0, 33, 33)
    eye, dirs = np.zeros(3), np.array([[1.0, 0.0, 0.0], [0.6, 0.8, 0.0]])
    light, inten = np.array([[3.0, 0.5, 0.0]]), np.ones((1, 3))
    ratio = glow_lookup(tab, eye, dirs, light, inten) / glow_lookup(base, eye, dirs, light, inten)
    assert np.all(ratio > 1.0)
    assert np.all(np.diff(ratio, axis=1) > 0)            # R < G < B


@pytest.mark.parametrize("bad", [{"photons": 10}, {"n_tau": 4}, {"n_nu": 2000}, {"n_mu": 3}, {"kill_margin": 0.5}])
def test_bad_transport_settings(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        TransportSettings(**bad)


def test_renderer_uses_the_transport_table(gl_ctx, tiny_storm):
    r = FastRenderer(ctx=gl_ctx)
    single = r.render(tiny_storm, 32, 24).layers["view"]
    ms = scene.MultipleScatteringSettings(glow="transport", transport=FAST)
    multi = r.render(scene.with_fastpath(tiny_storm, multiple_scattering=ms), 32, 24)
    assert multi.info["glow_multiple_scattering"]["model"] == "transport"
    assert multi.layers["view"].sum() > 1.2 * single.sum()


def test_the_table_is_cached_on_disk(tiny_storm, tmp_path, monkeypatch):
    from fastpath.beyond.glow_transport import cached_transport_table
    monkeypatch.setenv("TESTBED_CACHE", str(tmp_path))
    a, hit_a = cached_transport_table(tiny_storm.air, 3.0, 17, 17, settings=FAST)
    b, hit_b = cached_transport_table(tiny_storm.air, 3.0, 17, 17, settings=FAST)
    c, hit_c = cached_transport_table(tiny_storm.air, 3.0, 17, 17, settings=TransportSettings(photons=40_000, n_tau=48,
                                                                                             seed=1))
    assert (hit_a, hit_b, hit_c) == (False, True, False)
    np.testing.assert_array_equal(a.J, b.J)
    assert b.T == 3.0 and b.spacing == "uniform" and not np.array_equal(a.J, c.J)
    assert len(list((tmp_path / "tables").glob("*.npz"))) == 2 and not list(tmp_path.rglob("*.tmp*"))


def test_the_flux_tally_of_the_first_collisions_is_the_direct_flux():
    """The collision estimator of the net radial flux (Σ w ν per shell) against the direct light's own: the
    ratio is 1 for the first collisions (measured within 1.8 % for τ < 2, the shells with photons enough)."""
    fn = source_function(0.9, 0.05, 0.7, 4.0, TransportSettings(photons=100_000, n_tau=16), first_order=True)
    np.testing.assert_allclose(fn.flux_ratio[:8], 1.0, rtol=0.03)


def test_the_buildup_of_a_conservative_medium_is_e_to_the_tau():
    """Without absorption (ω = 1) every photon leaves any sphere about the source once, net: the flux of all
    orders through it is the source's power, so B(τ) = e^{τ} (measured within 1.9 % for τ ≤ 2.5). With
    absorption B e^{−τ}, the power not yet absorbed, falls with τ; a slab loses light through its faces (measured:
    at most 0.53 of the unbounded orders ≥ 2 beyond τ = 0.6 in a slab ±0.3)."""
    st = TransportSettings(photons=100_000, n_tau=24)
    fn = source_function(1.0, 0.05, 0.7, 3.0, st)
    centres = 0.5 * (fn.tau_edges[1:] + fn.tau_edges[:-1])
    near = centres <= 2.5
    np.testing.assert_allclose(1.0 + fn.flux_ratio[near], np.exp(centres[near]), rtol=0.04)
    ab = source_function(0.8, 0.05, 0.7, 3.0, st)
    kept = (1.0 + ab.flux_ratio) * np.exp(-centres)
    assert np.all(np.diff(kept[near]) < 0) and kept[0] < 1.0
    thin = source_function(1.0, 0.05, 0.7, 3.0, st, slab=(0.3, 0.3))
    assert np.all(thin.flux_ratio[near][4:] < 0.8 * fn.flux_ratio[near][4:])


def test_air_buildup_interpolates_the_flux_ratio_per_channel(tiny_storm):
    fns = air_source_functions(tiny_storm.air, 5.0, FAST)
    b = air_buildup(tiny_storm.air, fns)
    assert isinstance(b, AirBuildup)
    np.testing.assert_allclose(b(0.0), 1.0)
    r = np.array([0.5, 1.0, 2.0, 4.0])
    got = b(r)
    assert got.shape == (4, 3) and np.all(np.diff(got, axis=0) > 0) and np.all(got > 1.0)
    for c, fn in enumerate(fns):
        centres = 0.5 * (fn.tau_edges[1:] + fn.tau_edges[:-1])
        np.testing.assert_allclose(got[:, c], np.interp(tiny_storm.air.sigma_t[c] * r, centres, 1 + fn.flux_ratio))


def test_the_cached_buildup_is_the_tables_photons(tiny_storm, tmp_path, monkeypatch):
    monkeypatch.setenv("TESTBED_CACHE", str(tmp_path))
    tab, bup, hit = cached_transport(tiny_storm.air, 3.0, 17, 17, settings=FAST)
    tab2, bup2, hit2 = cached_transport(tiny_storm.air, 3.0, 17, 17, settings=FAST)
    assert (hit, hit2) == (False, True)
    want = air_buildup(tiny_storm.air, air_source_functions(tiny_storm.air, 3.0, FAST))
    for got in (bup, bup2):
        np.testing.assert_array_equal(got.factor, want.factor)
        np.testing.assert_array_equal(got.tau, want.tau)
    np.testing.assert_array_equal(tab.J, tab2.J)
