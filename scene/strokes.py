"""Lightning strokes as line segments (paper §3; Reed & Wyvill, SIGGRAPH 1994 [1]).

Growth: the main channel starts with one segment from ``start``; new segments
are spawned at the end point of the previous one, with a random length in
[0.5, 1.5] × ``segment_length`` and a direction turned from the previous one
by an angle |N(angle_mean_deg, angle_sd_deg)| about a uniformly random axis
(Reed & Wyvill: a mean turn of about 16°). The turned direction is then pulled
toward a goal with weight ``aim`` — the ``target`` when one is given (the
channel ends exactly on it), else the initial heading (which keeps a free
channel from wandering off as a random walk of directions). At each joint a
branch is started with probability ``branch_probability``, turned by about
``branch_angle_deg``, with ``branch_length_ratio`` of its parent's remaining
length; branches branch again up to ``branch_levels``. Width and intensity
are multiplied by ``ratio`` per branching level (paper §3: "decreasing the
widths and intensities of the line segments according to a specified ratio").
Growth stops at z = ``stop_z`` (the ground), where the segment is clipped.

Deterministic: one ``numpy.random.Generator`` seeded by ``StrokeSpec.seed``,
consumed in a fixed order (breadth-first over branches).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from .colour_space import linear_srgb_to_samples
from .errors import SceneError
from .spec import StrokeSpec

MAX_SEGMENTS = 200_000


@dataclass(frozen=True)
class Segments:
    """All line segments of a scene's strokes (N segments)."""

    p0: np.ndarray
    """(N, 3) start points, km."""
    p1: np.ndarray
    """(N, 3) end points, km."""
    level: np.ndarray
    """(N,) branching level, 0 = main channel."""
    stroke: np.ndarray
    """(N,) index of the stroke in ``Scene.strokes``."""
    parent: np.ndarray
    """(N,) index of the segment this one grows from, −1 for a stroke's first segment."""
    width_px: np.ndarray
    """(N,) line width in pixels."""
    intensity: np.ndarray
    """(N, 3) linear radiant intensity per wavelength sample, W sr⁻¹ km⁻¹."""

    @property
    def lengths(self) -> np.ndarray:
        """(N,) segment lengths, km."""
        return np.linalg.norm(self.p1 - self.p0, axis=1)

    def __len__(self) -> int:
        return len(self.p0)

    @staticmethod
    def concatenate(parts: list["Segments"]) -> "Segments":
        offs = np.cumsum([0] + [len(p) for p in parts[:-1]])
        return Segments(
            p0=np.concatenate([p.p0 for p in parts]),
            p1=np.concatenate([p.p1 for p in parts]),
            level=np.concatenate([p.level for p in parts]),
            stroke=np.concatenate([p.stroke for p in parts]),
            parent=np.concatenate([np.where(p.parent >= 0, p.parent + o, -1) for p, o in zip(parts, offs)]),
            width_px=np.concatenate([p.width_px for p in parts]),
            intensity=np.concatenate([p.intensity for p in parts]),
        )


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _turn(d: np.ndarray, angle: float, rng: np.random.Generator) -> np.ndarray:
    """Rotate unit vector d by ``angle`` (radians) about a uniformly random perpendicular axis."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = _unit(np.cross(d, helper))
    e2 = np.cross(d, e1)
    phi = rng.uniform(0.0, 2.0 * np.pi)
    return _unit(np.cos(angle) * d + np.sin(angle) * (np.cos(phi) * e1 + np.sin(phi) * e2))


def grow_stroke(spec: StrokeSpec, stroke_index: int = 0) -> Segments:
    """Grow one stroke (main channel and branches) from its spec."""
    rng = np.random.default_rng(spec.seed)
    colour = linear_srgb_to_samples(spec.color)
    d0 = _unit(np.asarray(spec.direction, dtype=np.float64))
    target = None if spec.target is None else np.asarray(spec.target, dtype=np.float64)
    mean_a, sd_a = np.radians(spec.angle_mean_deg), np.radians(spec.angle_sd_deg)
    seg_len = spec.segment_length

    p0, p1, level, parent = [], [], [], []
    # queue item: (position, direction, length budget, level, parent segment, is main channel)
    queue = deque([(np.asarray(spec.start, dtype=np.float64), d0, spec.length, 0, -1, True)])
    while queue:
        pos, d, budget, lev, prev, main = queue.popleft()
        goal_dir = d.copy()
        grown = 0.0
        while True:
            if len(p0) >= MAX_SEGMENTS:
                raise SceneError("segment_length", spec.segment_length,
                                 f"grows more than {MAX_SEGMENTS} segments; use a larger segment_length")
            aimed = main and target is not None
            ell = seg_len * rng.uniform(0.5, 1.5)
            if aimed:
                to_t = target - pos
                dist = float(np.linalg.norm(to_t))
                if dist <= 1.5 * seg_len:
                    end, done = target.copy(), True
                else:
                    d = _unit((1.0 - spec.aim) * _turn(d, abs(rng.normal(mean_a, sd_a)), rng)
                              + spec.aim * to_t / dist)
                    end, done = pos + ell * d, False
            else:
                ell = min(ell, budget - grown)
                if ell <= 1e-9:
                    break
                d = _unit((1.0 - spec.aim) * _turn(d, abs(rng.normal(mean_a, sd_a)), rng) + spec.aim * goal_dir)
                end, done = pos + ell * d, False
            if end[2] <= spec.stop_z and pos[2] > spec.stop_z:
                t = (spec.stop_z - pos[2]) / (end[2] - pos[2])
                end, done = pos + t * (end - pos), True
            p0.append(pos)
            p1.append(end)
            level.append(lev)
            parent.append(prev)
            idx = len(p0) - 1
            grown += float(np.linalg.norm(end - pos))
            if done:
                break
            if lev < spec.branch_levels and rng.random() < spec.branch_probability:
                remaining = (float(np.linalg.norm(target - end)) if aimed else budget - grown)
                bd = _turn(d, abs(rng.normal(np.radians(spec.branch_angle_deg), sd_a)), rng)
                queue.append((end, bd, spec.branch_length_ratio * remaining, lev + 1, idx, False))
            pos, prev = end, idx

    level_a = np.asarray(level, dtype=np.int32)
    scale = spec.ratio ** level_a
    return Segments(
        p0=np.asarray(p0, dtype=np.float64).reshape(-1, 3),
        p1=np.asarray(p1, dtype=np.float64).reshape(-1, 3),
        level=level_a,
        stroke=np.full(len(p0), stroke_index, dtype=np.int32),
        parent=np.asarray(parent, dtype=np.int64),
        width_px=spec.width_px * scale,
        intensity=spec.intensity * scale[:, None] * colour[None, :],
    )


def grow_strokes(specs) -> Segments:
    """All strokes of a scene, concatenated in order."""
    return Segments.concatenate([grow_stroke(s, i) for i, s in enumerate(specs)])
