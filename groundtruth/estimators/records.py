"""Flat float32 records appended from a Dr.Jit symbolic loop, read back in a fixed order.

A symbolic loop cannot grow a Python list, so lanes append through an atomic counter into a buffer held by
an object (which the loop scatters into instead of carrying). The slots lanes get are in no fixed order;
:meth:`Records.read` sorts by key fields, so what is built from them does not depend on the scheduling.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np


class Records:
    """Up to ``cap`` records of ``fields`` float32 values each (an integer field is exact below 2²⁴)."""

    def __init__(self, fields: int, cap: int):
        self.fields, self.cap = int(fields), int(cap)
        self.count = dr.zeros(mi.UInt32, 1)
        self.data = dr.zeros(mi.Float, self.cap * self.fields)

    def add(self, values, active):
        """Append one record per ``active`` lane (``values``: ``fields`` Dr.Jit arrays); a lane past ``cap`` is
        counted and not stored (:meth:`overflowed`)."""
        slot = dr.scatter_inc(self.count, mi.UInt32(0), active)
        ok = active & (slot < self.cap)
        base = slot * self.fields
        for i, v in enumerate(values):
            dr.scatter(self.data, mi.Float(v), base + i, ok)

    def needed(self) -> int:
        """The records appended, stored or not."""
        return int(self.count[0])

    def overflowed(self) -> bool:
        """Whether some record found no room (append them again into a larger buffer)."""
        return self.needed() > self.cap

    def read(self, *keys: int) -> np.ndarray:
        """The stored records (N, fields) as float64, sorted by the fields ``keys`` (the last the primary)."""
        n = min(self.needed(), self.cap)
        rec = np.asarray(self.data, dtype=np.float64).reshape(self.cap, self.fields)[:n]
        return rec[np.lexsort(tuple(rec[:, k] for k in keys))] if keys else rec
