"""The cloud's multiple scattering by diffusion (beyond the paper; :mod:`fastpath.beyond.cloud_diffusion`).

The reduced light of the point sources, Eq. (9)'s I_k e^{−τ_kj − σ r} / r² over the cuts of Eq. (12), feeds a
diffusion solve on a grid over the cloud. Two products:

* the cloud's look (``eye_emission``): S_j^ms = ω_c φ_d(x_j) / 4π per leaf, W km⁻² sr⁻¹, added to S_j;
* the air lit by the cloud (``air_sources``): virtual point sources where the light leaves it, and the
  channel's sources' captured share and shadow maps, which the view pass's glow takes (:mod:`.view`).

The solve does not depend on the eye: it is cached per lighting and settings, and a later frame only takes
φ_d at its emission points. The grid and the leaves' optics are cached per physical scene.
"""

from __future__ import annotations

import time

import numpy as np

from scene import Storm
from scene.settings import DiffusionSettings

from fastpath.beyond import cloud_diffusion as cd
from fastpath.paper.octree import Octree
from fastpath.beyond.sky import has_sky_pass
from .cache import PrecomputeCache
from .cloud import kernel
from .frame import FrameContext
from .sun_sky import air_light, sun_sky_tau


def diffusion_grid(cache: PrecomputeCache, storm: Storm, settings: DiffusionSettings):
    """The cloud's diffusion grid and its matrices (:func:`fastpath.beyond.cloud_diffusion.build_grid`), cached per
    physical scene and grid."""
    key = (storm.physical_hash, settings.coarsen, settings.density, settings.min_optical_size)
    c = storm.cloud
    return cache.get("diffusion_grid", key, lambda: cd.build_grid(storm.field, c.kappa, c.albedo, c.g, settings))[0]


def leaf_optics(cache: PrecomputeCache, storm: Storm, tree: Octree) -> tuple[np.ndarray, np.ndarray]:
    """σ_t(c_j) = κ ρ_c(c_j) at every leaf's centre (km⁻¹) and its chord's reach per face
    (:func:`fastpath.beyond.cloud_diffusion.leaf_reach`), cached per physical scene."""
    def build():
        lv = tree.leaves
        sigma = storm.cloud.kappa * storm.field.density(lv.centres)
        return sigma, cd.leaf_reach(storm.field, storm.cloud.kappa, lv.centres, lv.index)
    return cache.get("leaf_optics", storm.physical_hash, build)[0]


def diffusion_term(fc: FrameContext, transport) -> tuple[np.ndarray | None, object, dict]:
    """S_j^ms per leaf (None without ``eye_emission``), the :class:`fastpath.beyond.cloud_diffusion.DiffusionSolution`
    and a record of the solve (unknowns, iterations, residual, escaping power, seconds). ``transport``: this
    lighting's cuts and incident light (:class:`fastpath.paper.cloud_light.LightTransport`)."""
    storm, tree, settings = fc.storm, fc.tree, fc.diffusion
    grid = diffusion_grid(fc.cache, storm, settings)
    sigma, reach = leaf_optics(fc.cache, storm, tree)
    key = (fc.lighting_key, settings.key(), bool(fc.sky_ms), fc.eye_emission, fc.air_sources)
    (sol, record), _ = fc.cache.get("diffusion", key, lambda: _solve(fc, transport, grid, sigma, reach))
    if not fc.eye_emission:
        return None, sol, record
    pts = tree.leaves.centres
    if settings.look != "centre":
        pts = cd.emission_points(pts, fc.eye, reach, storm.field.radius, float(np.min(tree.spacing)))
    s_ms = cd.emission(grid, sol, storm.cloud.albedo, pts)
    if settings.look == "exitant":
        e = np.asarray(fc.eye, dtype=np.float64)[None, :] - tree.leaves.centres
        e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-12)
        s_ms = cd.exitant_look(grid, sol, grid.cell_of_lattice(tree.leaves.index), e, s_ms)
    return s_ms, sol, record


def _solve(fc: FrameContext, transport, grid, sigma: np.ndarray, reach: np.ndarray):
    """(solution, record) of this lighting. The reduced light is the point sources' cut (Eq. 9 without the
    phase) and, under a sun and for the cloud's look only, the sun's and the sky's (with the sky's multiple
    scattering, the air's light in place of the sky's)."""
    storm, tree, settings = fc.storm, fc.tree, fc.diffusion
    t0 = time.perf_counter()
    means = cd.node_means(tree, sigma)
    chords = [m * float(np.min(tree.spacing)) for m in means]    # x = σ_t h per node
    sums = [m * lv.count for m, lv in zip(means, tree.levels)]   # Σ σ_t over a node's leaves
    reaches = cd.node_means(tree, reach)
    captured = None
    if settings.captured_directions:
        march, _ = kernel(fc.cache, storm, "raymarch")
        captured = cd.captured_solid_angle(storm.sources.position, storm.field.bounds(), march.optical_depth_pairs,
                                           storm.cloud.kappa, settings.captured_directions)
    phi, flux = cd.reduced_light(tree, transport.incident, chords, reaches, sums, captured, storm.sources,
                                 storm.air.sigma_t)
    # the air takes the cloud's light of the channel's sources only: the sunlight's higher orders in the air
    # are the sky pass's (fastpath.beyond.sky_transport), which knows no cloud; the sun and the sky feed the cloud's
    # look alone (the equation is linear: a second solve)
    sol = air = cd.solve_cloud(grid, tree, storm, settings, sigma, phi, flux)
    if has_sky_pass(storm) and fc.eye_emission:
        sol = _add_sun_sky(fc, grid, sigma, reach, chords[0], air)
    record = {"unknowns": int(grid.inside.sum()), "cell_km": grid.h.tolist(), "iterations": sol.iterations,
              "residual": sol.residual}
    if fc.air_sources:
        record.update(_air_sources(fc, grid, sol, air, captured))
    record["solve_s"] = time.perf_counter() - t0
    return sol, record


def _add_sun_sky(fc: FrameContext, grid, sigma, reach, chord, air):
    """``air`` (the point sources' solution) plus the solve of the sun's and the sky's reduced light."""
    from fastpath.beyond.air_light import air_light_reduced
    from fastpath.beyond.sunlight import sun_sky_reduced_light
    storm, tree = fc.storm, fc.tree
    lit = air_light(fc.cache, storm, tree, fc.sky_ms, {})
    p2, f2 = sun_sky_reduced_light(storm, tree.leaves.centres, sun_sky_tau(fc.cache, storm, tree), chord, reach,
                                   sky=lit is None)
    if lit is not None:
        pa, fa = air_light_reduced(tree.leaves.centres, lit[1], lit[0], chord, reach)
        p2, f2 = p2 + pa, f2 + fa
    sun = cd.solve_cloud(grid, tree, storm, fc.diffusion, sigma, p2, f2)
    return cd.DiffusionSolution(phi=air.phi + sun.phi, q1=None if air.q1 is None else air.q1 + sun.q1,
                                iterations=[a + b for a, b in zip(air.iterations, sun.iterations)],
                                residual=[max(a, b) for a, b in zip(air.residual, sun.residual)])


def _air_sources(fc: FrameContext, grid, sol, air, captured) -> dict:
    """The virtual sources of the light leaving the cloud (from the point sources' solution ``air``), and with
    ``direct_shadow`` the sources' shadow maps, stored on ``sol``; their part of the record."""
    storm = fc.storm
    fp, fs, fw = cd.escaping_faces(grid, air)
    sol.virtual = cd.virtual_sources(fp, fs, fw, fc.air_sources, float(np.max(grid.h)))
    sol.captured = captured
    if fc.diffusion.direct_shadow:
        from fastpath.beyond.source_shadow import build_shadow_maps
        march, _ = kernel(fc.cache, storm, "raymarch")
        sol.shadow_maps = build_shadow_maps(storm.sources.position, storm.field.bounds(), march.optical_depth_pairs,
                                            storm.cloud.kappa)
    return {"escaping_power_w": fw.sum(axis=0).tolist(), "air_sources": len(sol.virtual[0])}
