"""The cloud's diffusion (fastpath.beyond.cloud_diffusion): closed forms, the solver against a direct solve, energy."""

import math

import numpy as np
import pytest

import scene
from fastpath.beyond import cloud_diffusion as cd
from fastpath.paper.cloud_light import incident_light, light_transport
from fastpath.oracles.cloud_diffusion import solve_oracle
from scene.settings import DiffusionSettings
from fastpath.renderer import FastRenderer


def uniform_cube(n: int, h: float, sigma_t: float, albedo: float, g: float = 0.0) -> cd.DiffusionGrid:
    """n³ inside cells of one σ_t and a ring of outside cells."""
    st = np.zeros((n + 2,) * 3)
    inside = np.zeros_like(st, dtype=bool)
    inside[1:-1, 1:-1, 1:-1] = True
    st[inside] = sigma_t
    return cd.DiffusionGrid(sigma_t=st, inside=inside, origin=np.zeros(3), h=np.full(3, h),
                            albedo=np.full(3, albedo), g=g, coarsen=1)


def test_point_source_in_a_homogeneous_medium_matches_the_closed_form():
    # φ = P e^{−r/L} / (4π D r), L = √(D/σ_a): measured 3.5 % at r = 4h, 1.6 % at 6h, 0.8 % at 8h (the
    # source is one cell); −1.2 % at 12h, where the box's boundary (20h away) starts to show
    n, h, sig, w = 41, 0.05, 20.0, 0.99
    grid = uniform_cube(n, h, sig, w)
    c = (n + 2) // 2
    Q0 = np.zeros((3,) + grid.sigma_t.shape)
    Q0[:, c, c, c] = 1.0 / h ** 3                                  # P = 1 W
    phi = cd.solve(grid, Q0, None, rtol=1e-10).phi[1]
    D, sa = 1.0 / (3.0 * sig), (1.0 - w) * sig
    L = math.sqrt(D / sa)
    for k, tol in ((4, 0.045), (6, 0.025), (8, 0.015), (12, 0.02)):
        r = k * h
        want = math.exp(-r / L) / (4 * math.pi * D * r)
        assert phi[c + k, c, c] == pytest.approx(want, rel=tol), k
        assert phi[c, c - k, c] == pytest.approx(phi[c + k, c, c], rel=1e-9)  # symmetric


def test_conjugate_gradients_match_a_direct_solve_and_conserve_energy():
    rng = np.random.default_rng(3)
    n = 10
    grid = uniform_cube(n, 0.1, 1.0, 0.95, g=0.6)
    st = grid.sigma_t.copy()
    st[grid.inside] = rng.uniform(2.0, 40.0, int(grid.inside.sum()))   # a heterogeneous cloud
    grid = cd.DiffusionGrid(sigma_t=st, inside=grid.inside, origin=grid.origin, h=grid.h,
                            albedo=np.array([0.9, 0.95, 0.99]), g=0.6, coarsen=1)
    Q0 = np.where(grid.inside, rng.uniform(0, 1, (3,) + st.shape), 0.0)
    Q1 = np.where(grid.inside, rng.normal(0, 0.3, (3, 3) + st.shape), 0.0)
    sol = cd.solve(grid, Q0, Q1, rtol=1e-10)
    sol.q1 = Q1
    np.testing.assert_allclose(sol.phi, solve_oracle(grid, Q0, Q1), rtol=1e-7, atol=1e-9)
    # what the cloud does not absorb leaves through its boundary faces (Marshak flux + the first moment's)
    _, _, power = cd.escaping_faces(grid, sol)
    V = float(np.prod(grid.h))
    for ch in range(3):
        sa, _ = grid.coefficients(ch)
        absorbed = float((sa * sol.phi[ch])[grid.inside].sum()) * V
        assert absorbed + power[:, ch].sum() == pytest.approx(float(Q0[ch][grid.inside].sum()) * V, rel=1e-8)


def test_exitant_radiance_carries_the_flux():
    """L(μ) = j (1 + 3μ/2) / 2π: its projected integral over the hemisphere, 2π ∫ L μ dμ, is j (quadrature)."""
    mu, wq = np.polynomial.legendre.leggauss(16)
    mu, wq = 0.5 * (mu + 1.0), 0.5 * wq
    assert 2 * math.pi * float(np.sum(wq * cd.exitant_radiance(3.0, mu) * mu)) == pytest.approx(3.0, rel=1e-12)


def test_exitant_look_shows_the_escaping_power():
    """A uniformly lit cube seen along a face's normal shows that face's L(1) = 1.25 j/π; seen along the
    cube's diagonal, the three faces toward the eye give Σ L(μ) μ / Σ|e_i| with μ = 1/√3; a leaf whose cell
    shows the eye no open face keeps the fallback. The faces' fluxes are those of escaping_faces."""
    grid = uniform_cube(6, 0.1, 30.0, 0.99, g=0.85)
    Q0 = np.where(grid.inside, 1.0, 0.0)[None].repeat(3, axis=0)
    sol = cd.solve(grid, Q0, None, rtol=1e-10)
    faces = cd.face_fluxes(grid, sol)
    corner, interior = np.array([1, 1, 1]), np.array([3, 3, 3])
    j = {f: faces[f][1][:, 1, 1, 1] for f in (1, 3, 5)}                 # its −x, −y, −z faces are open
    cells = np.array([corner, corner, interior])
    e = np.array([[-1.0, 0.0, 0.0], -np.ones(3) / math.sqrt(3), [-1.0, 0.0, 0.0]])
    fallback = np.full((3, 3), -7.0)
    out = cd.exitant_look(grid, sol, cells, e, fallback)
    np.testing.assert_allclose(out[0], cd.exitant_radiance(j[1], 1.0))
    mu = 1.0 / math.sqrt(3)
    want = sum(cd.exitant_radiance(j[f], mu) * mu for f in (1, 3, 5)) / math.sqrt(3)
    np.testing.assert_allclose(out[1], want)
    np.testing.assert_array_equal(out[2], fallback[2])
    _, _, power = cd.escaping_faces(grid, sol)
    area = 0.1 * 0.1
    assert power[:, 1].sum() == pytest.approx(sum(float(jj[1][m].sum()) for m, jj in faces) * area, rel=1e-12)


def test_the_chord_mean_telescopes_along_a_beam():
    # a uniform medium sampled at the centres of chords of optical length x: the deposits add up to the
    # power the beam loses, 1 − e^{−N x}
    x, N = 2.5, 12
    tau = (np.arange(N) + 0.5) * x
    dep = np.exp(-tau) * cd.mean_chord_factor(tau, np.full(N, x)) * x
    assert dep.sum() == pytest.approx(1.0 - math.exp(-N * x), rel=1e-12)
    assert cd.mean_chord_factor(np.array([3.0]), np.array([0.0]))[0] == 1.0
    # a reach beyond the source is cut at the source: the first chord takes at most the whole beam
    assert cd.mean_chord_factor(np.array([0.2]), np.array([4.0]), np.array([3.0]))[0] * 4.0 * math.exp(-0.2) <= 1.0


def ball_pairs(radius: float, sigma: float):
    """optical_depth_pairs of a uniform ball at the origin (the chord length inside it, in closed form)."""
    def pairs(a, b, kappa):
        d = b - a
        L = np.maximum(np.linalg.norm(d, axis=1), 1e-300)   # a ray that misses the box ends where it starts
        u = d / L[:, None]
        bq = np.einsum("ij,ij->i", a, u)
        disc = bq * bq - (np.einsum("ij,ij->i", a, a) - radius ** 2)
        s = np.sqrt(np.maximum(disc, 0.0))
        t0, t1 = np.clip(-bq - s, 0, L), np.clip(-bq + s, 0, L)
        return kappa * sigma * np.where(disc > 0, t1 - t0, 0.0)
    return pairs


def test_captured_solid_angle_of_a_ball():
    a, sig = 1.0, 2.0
    bounds = (np.full(3, -1.5), np.full(3, 1.5))
    at_centre, far = cd.captured_solid_angle(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -4.0]]), bounds,
                                             ball_pairs(a, 1e3), 1.0, 4096)
    assert at_centre == pytest.approx(4 * math.pi, rel=1e-9)             # opaque: all of it
    assert far == pytest.approx(2 * math.pi * (1 - math.sqrt(1 - (a / 4.0) ** 2)), rel=0.02)  # its solid angle
    (c,) = cd.captured_solid_angle(np.zeros((1, 3)), bounds, ball_pairs(a, sig), 1.0, 1024)
    assert c == pytest.approx(4 * math.pi * (1 - math.exp(-sig * a)), rel=1e-9)


def test_virtual_sources_keep_the_power_and_sit_outside():
    rng = np.random.default_rng(1)
    pos = rng.uniform(0, 2, (500, 3))
    side = rng.integers(0, 6, 500)
    pw = rng.uniform(0, 1, (500, 3))
    for m in (1, 6, 40, 1000):
        vp, vi, vn = cd.virtual_sources(pos, side, pw, m, 0.1)
        assert len(vp) <= max(m, 6) and vn.shape == vp.shape
        np.testing.assert_allclose(vi.sum(axis=0) * 4 * math.pi, pw.sum(axis=0), rtol=1e-12)
        # each source lies half a cell out from its faces' power-weighted centre, along their normal
        for s in range(6):
            mine = np.all(vn == cd.FACE_NORMALS[s], axis=1)
            faces = side == s
            c = (pw[faces, 1, None] * pos[faces]).sum(axis=0) / pw[faces, 1].sum()
            np.testing.assert_allclose((vi[mine, 1, None] * (vp[mine] - 0.05 * cd.FACE_NORMALS[s])).sum(axis=0)
                                       / vi[mine, 1].sum(), c, atol=1e-12)


def test_virtual_sources_go_where_the_power_leaves():
    """The median cut gives an orientation sources in proportion to its power and puts them where its power
    is: a bright patch of the cloud's base gets most of them, and no source is left in the dark (measured: 31
    of 32 under the base, all within 1.06 km of the spot's centre; the top's faint light gets its one)."""
    rng = np.random.default_rng(4)
    base = np.column_stack([rng.uniform(-3, 3, 2000), rng.uniform(-3, 3, 2000), np.full(2000, 2.0)])
    top = np.column_stack([rng.uniform(-3, 3, 2000), rng.uniform(-3, 3, 2000), np.full(2000, 8.0)])
    pb = np.exp(-np.sum(base[:, :2] ** 2, axis=1) / 0.5)[:, None] * np.ones(3)   # a bright spot under the base
    pos = np.concatenate([base, top])
    side = np.concatenate([np.full(2000, 5), np.full(2000, 4)])                    # −z below, +z on top
    pw = np.concatenate([pb, np.full((2000, 3), 1e-4)])
    vp, vi, vn = cd.virtual_sources(pos, side, pw, 32, 0.05)
    down = vn[:, 2] < 0
    assert down.sum() >= 28 and (~down).sum() >= 1
    # the base's sources sit within the bright spot, a half cell below the base
    assert np.all(np.linalg.norm(vp[down, :2], axis=1) < 1.5)
    np.testing.assert_allclose(vp[down, 2], 2.0 - 0.025)


def test_deposits_take_the_power_the_cloud_captures(gl_ctx, tiny_scene):
    # without air, the leaves' deposits Σ σ_t ⟨φ_ri⟩ V are I_k Ω_k summed over the sources, at any ε; without
    # the scaling they miss part of the metaballs' fringe (measured on tiny at ε = 0: 55.4 of 69.7 W)
    storm = scene.build_storm(scene.with_overrides(tiny_scene, {"air.density": 0.0}))
    r = FastRenderer(gl_ctx)
    tree, _ = r.octree(storm)
    kernel, _ = r.kernel(storm, "raymarch")
    sigma, reach = r.leaf_optics(storm, tree)
    chords = cd.node_means(tree, sigma * float(np.min(tree.spacing)))
    reaches = cd.node_means(tree, reach)
    sums = [m * lv.count for m, lv in zip(cd.node_means(tree, sigma), tree.levels)]
    cap = cd.captured_solid_angle(storm.sources.position, storm.field.bounds(), kernel.optical_depth_pairs,
                                  storm.cloud.kappa, 1024)
    V = float(np.prod(tree.spacing))
    want = float((cap * storm.sources.intensity[:, 1]).sum())
    for eps in (0.0, 0.2):
        tr = light_transport(tree, storm, kernel, eps)
        inc = incident_light(storm, tr.cuts, tr.taus)
        phi, _ = cd.reduced_light(tree, inc, chords, reaches, sums, cap, storm.sources, storm.air.sigma_t)
        assert float((sigma * phi[:, 1]).sum()) * V == pytest.approx(want, rel=1e-6)
        raw, _ = cd.reduced_light(tree, inc, chords, reaches)
        assert 0.5 * want < float((sigma * raw[:, 1]).sum()) * V < 0.9 * want
    # the air's buildup multiplies Eq. (9)'s light, and the scaling to I_k Ω_k leaves it in: a factor of 2
    # everywhere doubles the deposits (and the gather's light) exactly
    def twice(r):
        return np.full(np.shape(r) + (3,), 2.0)
    tr = light_transport(tree, storm, kernel, 0.2)
    one = incident_light(storm, tr.cuts, tr.taus)
    two = incident_light(storm, tr.cuts, tr.taus, twice)
    np.testing.assert_array_equal(two.irradiance, 2 * one.irradiance)
    np.testing.assert_array_equal(one.buildup, 1.0)
    p1, f1 = cd.reduced_light(tree, one, chords, reaches, sums, cap, storm.sources, storm.air.sigma_t)
    p2, f2 = cd.reduced_light(tree, two, chords, reaches, sums, cap, storm.sources, storm.air.sigma_t)
    np.testing.assert_allclose(p2, 2 * p1, rtol=1e-6)
    np.testing.assert_allclose(f2, 2 * f1, rtol=1e-6, atol=1e-12 * np.abs(f1).max())


def _ms(storm, model: str | None = None, **fields):
    """``storm`` under a named multiple-scattering model, or under the settings ``fields``."""
    ms = scene.multiple_scattering_model(model) if model else scene.MultipleScatteringSettings(**fields)
    return scene.with_fastpath(storm, multiple_scattering=ms)


@pytest.mark.parametrize("bad", [{"coarsen": 0}, {"coarsen": 9}, {"density": "mass"}, {"min_optical_size": -1.0},
                                 {"rtol": 0.5}, {"air_sources": -1}, {"air_sources": 8, "captured_directions": 0},
                                 {"captured_directions": 70000}, {"air_glow_scale": 0}, {"look": "skin"},
                                 {"direct_shadow": 1}, {"air_buildup": 1}, {"air_profile": "lambert"}])
def test_bad_settings(bad):
    with pytest.raises(ValueError, match=list(bad)[-1]):
        DiffusionSettings(**bad)


def test_frames_with_the_cloud_diffusion(gl_ctx, tiny_storm):
    r = FastRenderer(gl_ctx)
    w, h = 32, 24
    single = r.render(tiny_storm, w, h).layers["view"]
    look = r.render(_ms(tiny_storm, cloud="diffusion"), w, h)
    record = look.info["cloud_diffusion_solve"]
    assert record["unknowns"] > 100 and max(record["residual"]) < 1e-5
    assert look.layers["view"].sum() > single.sum()                     # orders ≥ 2 only add light
    air = r.render(_ms(tiny_storm, cloud="octaves", cloud_lights_air=True), w, h).layers["view"]
    octaves = r.render(_ms(tiny_storm, cloud="octaves"), w, h).layers["view"]
    assert np.all(np.isfinite(air)) and not np.allclose(air, octaves)   # the cloud lights the air


def test_under_a_sun_the_air_takes_only_the_channel_sources_light_from_the_cloud(gl_ctx, tiny_scene):
    """The sunlight's higher orders in the air are the sky pass's: the sun feeds the diffusion's look of the
    cloud (a second solve), never its virtual sources."""
    from tests.fastpath.beyond.test_sky import SUNSET
    sunset = scene.build_storm(scene.with_overrides(tiny_scene, SUNSET))
    night = scene.build_storm(scene.with_overrides(sunset.scene, {"sun.enabled": False,
                                                                  "atmosphere.sky_radiance": [0.0, 0.0, 0.0]}))
    r = FastRenderer(gl_ctx)
    rec = {name: {k: r.render(_ms(s, k), 32, 24).info["cloud_diffusion_solve"]
                  for k in ("diffusion", "diffusion-cloud")} for name, s in (("sunset", sunset), ("night", night))}
    for k in ("diffusion", "diffusion-cloud"):
        np.testing.assert_allclose(rec["sunset"][k]["escaping_power_w"], rec["night"][k]["escaping_power_w"],
                                   rtol=1e-6)
    # the look's solve adds the sun's: twice the iterations under a sun
    assert sum(rec["sunset"]["diffusion-cloud"]["iterations"]) > sum(rec["night"]["diffusion-cloud"]["iterations"])


def test_the_diffusion_models_parts_change_the_frame_where_they_should(gl_ctx, tiny_storm):
    """The parts of ``diffusion`` that the ablations take out each change the frame: the buildup brightens the
    cloud's look (the light the air scatters on the way); the exitant profile and the spread shadow move the
    air's light; none of them touches the paper's single scattering."""
    from dataclasses import replace

    r = FastRenderer(gl_ctx)
    w, h = 32, 24
    ms = scene.multiple_scattering_model("diffusion")
    base = r.render(_ms(tiny_storm, "diffusion"), w, h)
    T = base.layers["transmittance"][..., 0] < 0.5
    frames = {k: r.render(scene.with_fastpath(tiny_storm, multiple_scattering=replace(
                  ms, diffusion=replace(ms.diffusion, **v))), w, h).layers["view"]
              for k, v in (("buildup", {"air_buildup": True}), ("iso_air", {"air_profile": "isotropic"}),
                           ("iso_ho", {"higher_orders": "isotropic"}))}
    v = base.layers["view"]
    assert frames["buildup"][T].sum() > 1.02 * v[T].sum()
    # measured on tiny at 32×24: the isotropic air sources move 3.2 % of the frame's light, the isotropic
    # higher orders 0.97 % (tiny's channel is mostly under the cloud's edge, in the open)
    for k, least in (("iso_air", 0.01), ("iso_ho", 0.004)):
        assert np.abs(frames[k] - v).sum() > least * v.sum(), k
    assert base.info["air_sources"] == 16
    single = r.render(tiny_storm, w, h).layers["view"]
    np.testing.assert_array_equal(single, FastRenderer(gl_ctx).render(tiny_storm, w, h).layers["view"])
