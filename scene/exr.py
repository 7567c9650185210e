"""Linear HDR images as OpenEXR files, shared by both renderers and the experiments.

Images are float32 arrays (height, width, 3) in the sample space of
:data:`scene.optics.WAVELENGTHS_NM` stored as channels R, G, B (R = 675 nm,
G = 520 nm, B = 460 nm), row 0 at the top. Extra layers are stored as
``<layer>.R`` … (e.g. ``variance.R``). Writes are atomic.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import OpenEXR

from .atomic import write_via


def write_exr(path: str | os.PathLike, image: np.ndarray, layers: dict[str, np.ndarray] | None = None,
              metadata: dict | None = None) -> Path:
    """Write ``image`` (H, W, 3) and optional named layers; ``metadata`` goes into the header as JSON."""
    channels = {"RGB": np.ascontiguousarray(image, dtype=np.float32)}
    for name, arr in (layers or {}).items():
        channels[f"{name}.RGB"] = np.ascontiguousarray(arr, dtype=np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    if metadata:
        header["testbed"] = json.dumps(metadata, sort_keys=True)
    return write_via(path, lambda p: OpenEXR.File(header, channels).write(str(p)))


def read_exr(path: str | os.PathLike) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(image, layers) of a file written by :func:`write_exr` (or any RGB EXR)."""
    with OpenEXR.File(str(path)) as f:
        ch = f.channels()
        image = np.asarray(ch["RGB"].pixels, dtype=np.float32)
        layers = {k[:-4]: np.asarray(v.pixels, dtype=np.float32) for k, v in ch.items() if k.endswith(".RGB")}
    return image, layers


def read_exr_metadata(path: str | os.PathLike) -> dict:
    """The JSON metadata :func:`write_exr` put in the header ({} when there is none)."""
    with OpenEXR.File(str(path), header_only=True) as f:
        text = f.header().get("testbed")
    return json.loads(text) if text else {}
