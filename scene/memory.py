"""Memory estimates made before the large allocations, so that what will not fit is refused up front.

Each estimate is the peak resident memory a stage adds, per element, measured on
this testbed's 2-core CPU machines (``/usr/bin/time``-style ``ru_maxrss`` of one
stage over a range of sizes, minus the interpreter's base). A request above
:data:`HEADROOM` of the memory available now raises :class:`MemoryEstimateError`
(a :class:`scene.SceneError`) naming the field, what it would need and what fits.
"""

from __future__ import annotations

import math
import os

from .errors import SceneError

CLOUD_BYTES_PER_VOXEL = 200
"""Peak of :func:`scene.build_storm` per voxel of the cloud grid (noise, field, metaballs, octree input)."""
TABLE_BYTES_PER_NODE = 64
"""Peak of a glow table per (u, v) node: three wavelengths in float64 and the float32 texture (its
quadrature runs in blocks of bounded size)."""
FRAME_BYTES_PER_PIXEL = 200
"""Peak of a fast-path frame per pixel (float32 RGBA targets, read-back and the layers' NumPy copies)."""
REFERENCE_BYTES_PER_PIXEL = 200
"""Peak of a reference pass and its merge per pixel (the film's nine channels, float64 moments)."""
HEADROOM = 0.8
"""The share of the available memory one request may take."""


class MemoryEstimateError(SceneError):
    """A request that would not fit in memory; ``field`` names the setting to lower."""


def available_bytes() -> int:
    """Memory available to a new allocation now: ``MemAvailable`` of ``/proc/meminfo``, else physical pages."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def _gb(n: float) -> str:
    return f"{n / 2**30:.1f} GB"


def require(field: str, value: object, count: float, bytes_per: float, what: str, fits: str) -> None:
    """Raise :class:`MemoryEstimateError` unless ``count`` elements of ``bytes_per`` bytes fit.

    ``fits(limit)`` phrases the largest setting that would fit, given the element count that fits."""
    free = available_bytes()
    budget = HEADROOM * free
    need = count * bytes_per
    if need > budget:
        limit = budget / bytes_per
        raise MemoryEstimateError(field, value, f"needs about {_gb(need)} for {what}, more than the {_gb(budget)} "
                                                f"one request may take ({HEADROOM:.0%} of the {_gb(free)} free); "
                                                f"{fits.format(limit=limit)}")


def check_cloud(resolution: tuple[int, int, int], field: str = "cloud.resolution") -> None:
    """The cloud grid of ``resolution`` voxels (procedural or read from a file)."""
    n = math.prod(resolution)
    require(field, list(resolution), n, CLOUD_BYTES_PER_VOXEL, f"the {n:,}-voxel cloud grid",
            "at most {limit:,.0f} voxels fit (e.g. " + f"{_cube_hint(CLOUD_BYTES_PER_VOXEL)})")


def _cube_hint(bytes_per: float) -> str:
    side = int((HEADROOM * available_bytes() / bytes_per) ** (1 / 3))
    return f"[{side}, {side}, {side}]"


def check_table(n_u: int, n_v: int, field: str = "fastpath.table_size") -> None:
    """A glow lookup table of n_u × n_v nodes."""
    require(field, max(n_u, n_v), n_u * n_v, TABLE_BYTES_PER_NODE, f"the {n_u}×{n_v} glow table",
            "a table of at most {limit:,.0f} nodes fits (table_size ≤ " +
            f"{int((HEADROOM * available_bytes() / TABLE_BYTES_PER_NODE) ** 0.5)})")


def check_frame(width: int, height: int, field: str = "camera.width") -> None:
    """A fast-path frame of width × height pixels."""
    require(field, width, width * height, FRAME_BYTES_PER_PIXEL, f"a {width}×{height} fast-path frame",
            "at most {limit:,.0f} pixels fit")


def check_reference(width: int, height: int, field: str = "camera.width") -> None:
    """A reference image of width × height pixels."""
    require(field, width, width * height, REFERENCE_BYTES_PER_PIXEL, f"a {width}×{height} reference",
            "at most {limit:,.0f} pixels fit")
