"""Point light sources on the strokes (paper §3, Fig. 1, Eq. 6).

Sources are placed at spacing Δl along the strokes' arc length, the segments
taken in order as one curve of total length L: at arc lengths (i + ½) Δl,
i = 0 … n − 1. With ``count`` n given, Δl = L / n (exactly n sources); with
``spacing`` given, n = round(L / Δl) and Δl is adjusted to L / n so that the
sources cover the strokes evenly. Each source represents the channel length
Δl around it, so its intensity is

    I_k(λ) = (linear intensity of its segment, W sr⁻¹ km⁻¹) × Δl     [W sr⁻¹],

which is the paper's I_k Δl of Eq. 6 (here folded into I_k), and the total
Σ_k I_k equals ∫ (linear intensity) dl over the strokes when the intensity is
uniform (exactly) or piecewise constant (up to one Δl per segment boundary).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .spec import SourcesSpec
from .strokes import Segments


@dataclass(frozen=True)
class PointSources:
    """n isotropic point sources."""

    position: np.ndarray
    """(n, 3) positions, km."""
    intensity: np.ndarray
    """(n, 3) radiant intensity I_k(λ) per wavelength sample, W sr⁻¹."""
    segment: np.ndarray
    """(n,) index of the segment each source lies on."""
    spacing: float
    """Δl, km."""

    def __len__(self) -> int:
        return len(self.position)


def place_sources(segments: Segments, spec: SourcesSpec) -> PointSources:
    lengths = segments.lengths
    total = float(lengths.sum())
    n = spec.count if spec.count is not None else max(1, int(round(total / spec.spacing)))
    dl = total / n
    s = (np.arange(n) + 0.5) * dl
    ends = np.cumsum(lengths)
    seg = np.minimum(np.searchsorted(ends, s, side="right"), len(lengths) - 1)
    start = ends[seg] - lengths[seg]
    t = np.divide(s - start, lengths[seg], out=np.zeros(n), where=lengths[seg] > 0)[:, None]
    pos = segments.p0[seg] + t * (segments.p1[seg] - segments.p0[seg])
    return PointSources(position=pos, intensity=segments.intensity[seg] * dl, segment=seg, spacing=dl)
