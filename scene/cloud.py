"""Cloud density grids: the procedural thundercloud and ``.npy`` files.

The grid is the paper's voxel density (§4.2, "defined on three-dimensional
voxels"); metaballs at the voxel centres turn it into the continuous field of
:mod:`scene.field`.

The procedural generator builds a cumulonimbus from two implicit shapes in box
coordinates X, Y ∈ [−1, 1], Z ∈ [0, 1]: a tower (a column narrowing slightly
with height, with a rounded base) and an anvil (a flat, wide disk near the top,
stretched downwind along +X), united by a smooth maximum and perturbed by
seeded fractal value noise (5 octaves). Density = density_scale ·
smoothstep((shape + noise − 0.5) / 0.25); voxels under 10⁻³ of the peak are
zero (empty: no metaball).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .errors import SceneError
from .memory import check_cloud
from .spec import CloudSpec

EMPTY_THRESHOLD = 1e-3
"""Voxels below this fraction of the peak density are set to zero (no metaball)."""


def _value_noise(shape: tuple[int, int, int], rng: np.random.Generator, octaves: int = 5,
                 base_cells: int = 4) -> np.ndarray:
    """Fractal value noise in [−1, 1] (approximately), smooth (cubic-spline interpolated lattices)."""
    out = np.zeros(shape, dtype=np.float64)
    amp, total = 1.0, 0.0
    for o in range(octaves):
        cells = base_cells * 2**o
        lattice = rng.uniform(-1.0, 1.0, size=(cells + 3,) * 3)
        coords = [np.linspace(1.0, cells + 1.0, n) for n in shape]
        grid = np.meshgrid(*coords, indexing="ij")
        out += amp * ndimage.map_coordinates(lattice, grid, order=3, mode="nearest")
        total += amp
        amp *= 0.5
    return out / total


def thundercloud(spec: CloudSpec) -> np.ndarray:
    """The procedural cumulonimbus grid of ``spec`` (nx, ny, nz) float32, deterministic in ``spec.seed``."""
    nx, ny, nz = spec.resolution
    rng = np.random.default_rng(spec.seed)
    x = (np.arange(nx) + 0.5) / nx * 2.0 - 1.0
    y = (np.arange(ny) + 0.5) / ny * 2.0 - 1.0
    z = (np.arange(nz) + 0.5) / nz
    X, Y, Z = np.meshgrid(x, y, z, indexing="ij")
    s = spec.size
    # Tower: radius 0.35·size at the base shrinking to 0.28·size at the top, rising from Z=0.05 to 0.8.
    r_tower = s * (0.35 - 0.07 * Z)
    rho = np.sqrt(X**2 + Y**2) / r_tower
    base = np.clip((Z - 0.05) / 0.08, 0.0, 1.0)
    top = np.clip((0.85 - Z) / 0.1, 0.0, 1.0)
    # Penalties (not factors) cut the column off, so that the shape stays negative outside it.
    tower = (1.0 - rho**2) - 3.0 * (1.0 - base) - 3.0 * (1.0 - top)
    # Anvil: a disk centred at Z = 0.82, half-thickness 0.1, radius 0.7·size, shifted downwind (+X).
    ax = (X - 0.15 * s) / (0.7 * s)
    ay = Y / (0.55 * s)
    az = (Z - 0.82) / 0.1
    anvil = 1.0 - (ax**2 + ay**2) ** 2 - az**2
    shape = np.logaddexp(6.0 * tower, 6.0 * anvil) / 6.0  # smooth maximum
    noise = _value_noise((nx, ny, nz), rng)
    t = np.clip((shape + 0.9 * noise - 0.05) / 0.25, 0.0, 1.0)
    dens = spec.density_scale * t * t * (3.0 - 2.0 * t)
    dens[dens < EMPTY_THRESHOLD * spec.density_scale] = 0.0
    return dens.astype(np.float32)


def _npy_shape(path: str) -> tuple[int, ...]:
    """The array shape in a .npy file's header (nothing else is read)."""
    try:
        return np.load(path, mmap_mode="r", allow_pickle=False).shape
    except (OSError, ValueError) as e:
        raise SceneError("cloud.path", path, f"must be a readable .npy array ({e})") from None


def load_grid(path: str) -> np.ndarray:
    """A density grid from a .npy file: 3-D, finite, non-negative."""
    try:
        a = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as e:
        raise SceneError("cloud.path", path, f"must be a readable .npy array ({e})") from None
    if a.ndim != 3 or min(a.shape) < 1:
        raise SceneError("cloud.path", path, f"must hold a 3-D array (nx, ny, nz); got shape {a.shape}")
    if not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
        raise SceneError("cloud.path", path, f"must hold real numbers (float or integer); got dtype {a.dtype}")
    if not np.all(np.isfinite(a)):
        raise SceneError("cloud.path", path, "must hold finite numbers")
    if np.any(a < 0):
        raise SceneError("cloud.path", path, f"densities must be >= 0; minimum is {float(a.min()):g}")
    return a.astype(np.float32)


def density_grid(spec: CloudSpec) -> np.ndarray:
    """The cloud's voxel densities as specified (zeros for generator 'none'), refused before it is made
    when it would not fit in memory (:func:`scene.memory.check_cloud`)."""
    if spec.generator == "thundercloud":
        check_cloud(spec.resolution)
        return thundercloud(spec)
    if spec.generator == "file":
        check_cloud(_npy_shape(spec.path), field="cloud.path")
        return load_grid(spec.path)
    return np.zeros(spec.resolution, dtype=np.float32)
