"""The sun's and the sky's multiple scattering in a bounded atmosphere (beyond the paper; the sunset of Fig. 6e,f).

The sky pass (:mod:`fastpath.beyond.sky`) integrates the sun's and the sky's *single*
scattering along each pixel (σ_s p_air E_s(x), and L_sky K of
:mod:`fastpath.beyond.sky_light`). The air also scatters that light again:
in the box of :mod:`scene.atmosphere`, whose horizontal extent (hundreds of
km) dwarfs its height, the sunlight's higher orders depend to first order on
the altitude z alone. :func:`sun_source` estimates their emission once per
channel by a photon Monte Carlo of the slab bottom ≤ z ≤ top: photons enter
through the top along −ω_s carrying E_s,0 sin(elevation) per unit horizontal
area, fly e^{−σ_t s}, scatter by the mixture phase with the channel's albedo
as a weight, and leave through the top or the bottom (a Lambertian ground of
albedo ρ reflects them instead); a collision estimator tallies, per altitude
shell, every emission after a photon's first collision (the first is the
pass's single scattering already):

    J̄_{≥2}(z) = (1/4π) ω_a Σ w E_s,0 sin(el) / (N Δz),          W km⁻³ sr⁻¹,

the direction-averaged source (isotropic: the higher orders are close to
it; measured against the reference instead). The sky's light is tallied the
same way (``sky``): photons enter through the top, and through an open
bottom (no ground), with cosine-distributed directions, carrying π L_sky per
unit area each way; its first collisions are the pass's L_sky K. The pass adds
∫ e^{−σ_t t} J̄_{≥2}(z(t)) dt along each pixel, with the same midpoint steps.

Checked on fig6e's air alone against a hybrid reference
(``tests/experiments/test_sky_vs_reference.py``; docs/method.md).

Not modelled: the cloud in the photons' way (its shadow, and the sunlight
it reflects into the air), and the box's walls (a photon is never lost
sideways).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scene import Storm

from fastpath.beyond.photons import russian_roulette, sample_phase_direction


@dataclass(frozen=True)
class SunSource:
    """J̄_{≥2}(z) per channel on altitude shells: the sunlight's and the skylight's orders ≥ 2."""

    z_edges: np.ndarray
    """(n_z + 1,) shell edges, km (the air box's bottom to its top)."""
    J: np.ndarray
    """(n_z, 3) the direction-averaged emission of the orders ≥ 2, W km⁻³ sr⁻¹."""
    stderr: np.ndarray
    """(n_z, 3) its standard error (8 batches of photons)."""

    def __call__(self, z) -> np.ndarray:
        """J̄ at altitudes z (...,), linear between shell centres, (..., 3)."""
        c = 0.5 * (self.z_edges[1:] + self.z_edges[:-1])
        z = np.clip(np.asarray(z, dtype=np.float64), c[0], c[-1])
        return np.stack([np.interp(z, c, self.J[:, k]) for k in range(3)], axis=-1)


def _cosine_directions(rng: np.random.Generator, n: int, up: bool) -> np.ndarray:
    """(n, 3) directions cosine-distributed about +z (``up``) or −z: a uniform radiance's flux through a plane."""
    u1, u2 = rng.random(n), rng.random(n)
    r, phi = np.sqrt(u1), 2.0 * np.pi * u2
    return np.stack([r * np.cos(phi), r * np.sin(phi), (1.0 if up else -1.0) * np.sqrt(1.0 - u1)], axis=1)


def _slab_channel(sigma_t: float, albedo: float, rayleigh_fraction: float, g: float, entry,
                  bottom: float, top: float, ground_albedo: float | None, n_z: int, photons: int, seed: int,
                  first_order: bool) -> tuple[np.ndarray, np.ndarray]:
    """Σ w per shell, per unit (incident flux per unit area / N): (mean, standard error) over 8 batches, (n_z,)
    each. ``entry``: the unit direction of the sun's photons (through the top), or "top" / "bottom" for the sky's
    (cosine-distributed, through that face)."""
    rng = np.random.default_rng(seed)
    batches = 8
    per = max(1, photons // batches)
    tallies = np.zeros((batches, n_z))
    dz = (top - bottom) / n_z
    for b in range(batches):
        if isinstance(entry, str):
            z = np.full(per, float(top if entry == "top" else bottom))
            d = _cosine_directions(rng, per, up=entry == "bottom")
        else:
            z = np.full(per, float(top))
            d = np.tile(np.asarray(entry, dtype=np.float64), (per, 1))
        w = np.ones(per)
        fresh = np.ones(per, dtype=bool)             # not yet scattered (nor reflected)
        while len(w):
            zn = z + (-np.log1p(-rng.random(len(w))) / sigma_t) * d[:, 2]
            below = zn < bottom
            ground = below if ground_albedo is not None else np.zeros_like(below)
            # a Lambertian ground at the bottom reflects (weight × ρ, a cosine direction up): those photons fly
            # again next round, without a collision now; through the top (or an open bottom) they leave
            k = np.flatnonzero(ground)
            bounced = (np.full(len(k), bottom), _cosine_directions(rng, len(k), up=True),
                       w[k] * (ground_albedo if ground_albedo is not None else 0.0), np.zeros(len(k), dtype=bool))
            hit = ~below & (zn <= top)
            zc, dc, wc, fc = zn[hit], d[hit], w[hit], fresh[hit]
            tally = fc if first_order else ~fc
            idx = np.minimum(((zc[tally] - bottom) / dz).astype(int), n_z - 1)
            tallies[b] += np.bincount(idx, weights=wc[tally], minlength=n_z)
            if first_order:
                break  # every photon has had its first collision (or left): the single scattering is tallied
            dc = sample_phase_direction(rng, dc, rayleigh_fraction, g)
            wc, (zc, dc) = russian_roulette(rng, wc * albedo, zc, dc)
            z, d, w = (np.concatenate([zc, bounced[0]]), np.concatenate([dc, bounced[1]]),
                       np.concatenate([wc, bounced[2]]))
            fresh = np.zeros(len(w), dtype=bool)
    per_batch = tallies / per
    return per_batch.mean(axis=0), per_batch.std(axis=0, ddof=1) / np.sqrt(batches)


def sun_source(storm: Storm, n_z: int = 64, photons: int = 100_000, seed: int = 0,
               first_order: bool = False, sky: bool = True) -> SunSource:
    """J̄_{≥2}(z) of the storm's sun (where ``sun.enabled``), and of its sky (``sky``, where
    ``atmosphere.sky_radiance`` > 0), in its bounded air (``first_order``: the first collisions instead, the
    single scattering's direction averages σ_s E_s(z) / 4π and σ_s L_sky ∫ e^{−σ_t ℓ} dω / 4π: the checks of
    the normalisation). Each light's photons have seeds of their own, so the sum is linear light by light."""
    sc = storm.scene
    has_sky = sky and max(sc.atmosphere.sky_radiance) > 0.0
    if not (sc.atmosphere.bounded and (sc.sun.enabled or has_sky)):
        raise ValueError("sun_source needs atmosphere.bounded = true and a sun or a sky")
    if not 8 <= n_z <= 256:  # the sky pass holds them in a uniform array (GL guarantees 1024 components)
        raise ValueError(f"n_z = {n_z!r}: must be in [8, 256]")
    air = storm.air
    lo, hi = sc.atmosphere.box()
    bottom, top = float(lo[2]), float(hi[2])
    ground = sc.ground.albedo if sc.ground.enabled else None
    if sc.ground.enabled:
        bottom = float(sc.ground.height)
    sun_dir = np.asarray(sc.sun.direction(), dtype=np.float64)
    L_sky = np.asarray(sc.atmosphere.sky_radiance, dtype=np.float64) if sky else np.zeros(3)
    # (entry, incident flux per unit horizontal area per channel, seed offset): the sun through the top, the sky
    # through the top and, with no ground to hide it, through the bottom
    entries = [(-sun_dir, np.asarray(sc.sun.irradiance) * sun_dir[2], 0)] if sc.sun.enabled else []
    if L_sky.max() > 0.0:
        entries.append(("top", np.pi * L_sky, 1))
        if ground is None:
            entries.append(("bottom", np.pi * L_sky, 2))
    edges = np.linspace(bottom, top, n_z + 1)
    dz = (top - bottom) / n_z
    J = np.zeros((n_z, 3))
    var = np.zeros((n_z, 3))
    for c in range(3):
        st, ss = float(air.sigma_t[c]), float(air.sigma_s[c])
        if st <= 0.0:
            continue
        ga = None if ground is None else float(ground[c])
        for entry, flux, off in entries:
            m, e = _slab_channel(st, ss / st, float(air.rayleigh_fraction[c]), float(air.haze_g), entry,
                                 bottom, top, ga, n_z, photons, seed + 7919 * c + 104729 * off, first_order)
            k = (ss / st) * flux[c] / (4.0 * np.pi * dz)
            J[:, c] += m * k
            var[:, c] += (e * k) ** 2
    return SunSource(edges, J, np.sqrt(var))
