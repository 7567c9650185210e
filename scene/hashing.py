"""A stable content hash of a scene, used to key cached reference renders.

The hash covers every field of the spec (canonical JSON: sorted keys, floats
written by ``repr``, which round-trips exactly) and, for a cloud read from a
file, the file's bytes instead of its path, so that moving a scene directory
keeps its references valid. ``HASH_SCHEME`` is part of the hashed text: bump it
when the meaning of any field changes, so old cache entries stop matching.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from .settings import LEGACY_RENDER, FastpathSettings, ReferenceSettings
from .spec import Scene
from .tomlio import to_dict

HASH_SCHEME = "lightning-scene-v1"


def _canonical(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _canonical(v) for k, v in sorted(obj.items())}
    if isinstance(obj, (list, tuple)):
        return [_canonical(v) for v in obj]
    if isinstance(obj, float):
        return repr(obj)
    return obj


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def canonical_json(data: dict) -> str:
    """Canonical JSON text of a plain dict (sorted keys, exact float reprs)."""
    return json.dumps(_canonical(data), sort_keys=True, separators=(",", ":"))


def _non_default(data: dict, default: dict) -> dict:
    """The entries of ``data`` that differ from ``default`` (recursively into tables)."""
    out = {}
    for k, v in data.items():
        d = default.get(k)
        if isinstance(v, dict) and isinstance(d, dict):
            v = _non_default(v, d)
            if v:
                out[k] = v
        elif v != d:
            out[k] = v
    return out


_DEFAULTS = {"fastpath": to_dict(FastpathSettings()), "reference": to_dict(ReferenceSettings())}
"""The settings blocks at their defaults (what the hash leaves out)."""


def _settings_as_hashed(data: dict) -> dict:
    """The ``fastpath`` and ``reference`` blocks as the hash sees them: the fields of the former ``render``
    block under ``render`` (:data:`scene.settings.LEGACY_RENDER`), the others only where they differ from
    their defaults, so that a scene hashes as it did before the settings moved into these blocks."""
    blocks = {"fastpath": data.pop("fastpath", {}), "reference": data.pop("reference", {})}
    render = {}
    for key, path in LEGACY_RENDER.items():
        node = blocks
        for p in path[:-1]:
            node = node.get(p, {})
        if path[-1] in node:
            render[key] = node.pop(path[-1])
    data["render"] = render
    for name, block in blocks.items():
        rest = _non_default(block, _DEFAULTS[name])
        if rest:
            data[name] = rest
    return data


def scene_hash(scene: Scene, *, exclude: tuple[str, ...] = ("name", "description")) -> str:
    """16 hex digits identifying the physical content of ``scene``.

    ``exclude`` lists top-level fields left out (by default the name and the
    description, which do not change any image).
    """
    data = _settings_as_hashed(to_dict(scene))
    for key in exclude:
        data.pop(key, None)
    if not data.get("animation", {}).get("keyframes"):
        data.pop("animation", None)  # no camera path: the scene hashes as it did before paths existed
    if not data.get("flashes", {}).get("count"):
        data.pop("flashes", None)  # no flashes: the scene hashes as it did before flashes existed
    if not data.get("ground", {}).get("enabled"):
        data.pop("ground", None)  # no ground: the scene hashes as it did before the ground existed
    if not data.get("atmosphere", {}).get("bounded"):
        data.pop("atmosphere", None)  # unbounded air: the scene hashes as it did before bounds existed
    if not data.get("sun", {}).get("enabled"):
        data.pop("sun", None)
    cloud = data.get("cloud", {})
    if cloud.get("generator") == "file":
        cloud["path"] = "sha256:" + file_digest(cloud["path"])
    text = HASH_SCHEME + "\n" + canonical_json(data)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def physical_hash(scene: Scene) -> str:
    """The hash of what a physically based reference depends on: everything but name, description and
    the renderers' settings (fast-path tunables such as ε or the table size must not invalidate references)
    and the ``animation`` and ``flashes`` (a frame is rendered as the scene with that frame's camera and
    strokes)."""
    return scene_hash(scene, exclude=("name", "description", "render", "fastpath", "reference", "animation",
                                      "flashes"))
