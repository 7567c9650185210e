"""Small validators used by the spec dataclasses' ``__post_init__``.

Each raises :class:`scene.errors.SceneError` naming the field, the value and
the allowed range. Field names here are local; the loader prefixes the path.
"""

from __future__ import annotations

import math
from typing import Sequence

from .errors import SceneError


def finite(name: str, value: float) -> float:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise SceneError(name, value, "must be a finite number")
    return float(value)


def in_range(name: str, value: float, lo: float | None = None, hi: float | None = None,
             lo_open: bool = False, hi_open: bool = False) -> float:
    """Check ``lo <(=) value <(=) hi``; open ends are marked with ``*_open``."""
    v = finite(name, value)
    bad = (lo is not None and (v < lo or (lo_open and v == lo))) or \
          (hi is not None and (v > hi or (hi_open and v == hi)))
    if bad:
        left = "(" if lo_open or lo is None else "["
        right = ")" if hi_open or hi is None else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise SceneError(name, value, f"must be in {left}{lo_s}, {hi_s}{right}")
    return v


def positive_int(name: str, value: int, lo: int = 1, hi: int | None = None) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < lo or (hi is not None and value > hi):
        rng = f"[{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise SceneError(name, value, f"must be an integer {rng}")
    return value


def vec(name: str, value: Sequence[float], n: int = 3, lo: float | None = None,
        lo_open: bool = False) -> tuple[float, ...]:
    if not isinstance(value, (tuple, list)) or len(value) != n:
        raise SceneError(name, value, f"must be a list of {n} numbers")
    for i, x in enumerate(value):
        in_range(f"{name}[{i}]", x, lo=lo, lo_open=lo_open)
    return tuple(float(x) for x in value)


def nonzero_vec(name: str, value: Sequence[float]) -> tuple[float, ...]:
    v = vec(name, value)
    if math.sqrt(sum(x * x for x in v)) < 1e-12:
        raise SceneError(name, value, "must be a non-zero vector")
    return v


def one_of(name: str, value: str, allowed: Sequence[str]) -> str:
    if value not in allowed:
        raise SceneError(name, value, f"must be one of {', '.join(map(repr, allowed))}")
    return value
