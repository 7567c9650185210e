"""TOML <-> :class:`scene.spec.Scene`, strict about keys and types.

Unknown keys, wrong types and out-of-range values raise
:class:`scene.errors.SceneError` with the full dotted field path. A relative
``cloud.path`` is resolved against the directory of the scene file.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
import types
import typing
from pathlib import Path
from typing import Any

import tomli_w

from .errors import SceneError
from .settings import LEGACY_RENDER, MultipleScatteringSettings, fragment, migrate_render_block
from .spec import Scene

_NONE = type(None)


def _coerce(tp: Any, value: Any, name: str) -> Any:
    """Convert a TOML value to the annotated type ``tp`` or raise SceneError."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not _NONE]
        if value is None:
            return None
        return _coerce(args[0], value, name)
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, dict):
            raise SceneError(name, value, "must be a table")
        return from_dict(tp, value, name)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise SceneError(name, value, "must be a list")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(args[0], v, f"{name}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise SceneError(name, value, f"must be a list of {len(args)} values")
        return tuple(_coerce(a, v, f"{name}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(name, value, "must be a number")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(name, value, "must be an integer")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise SceneError(name, value, "must be true or false")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise SceneError(name, value, "must be a string")
        return value
    raise TypeError(f"unsupported annotation {tp!r} for {name}")


def from_dict(cls: type, data: dict, prefix: str = "") -> Any:
    """Build dataclass ``cls`` from a plain dict, validating keys, types and ranges."""
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        path = f"{prefix}.{unknown[0]}" if prefix else unknown[0]
        raise SceneError(path, data[unknown[0]], f"unknown key; allowed keys here: {', '.join(names)}")
    kwargs = {}
    for n in names:
        if n in data:
            path = f"{prefix}.{n}" if prefix else n
            kwargs[n] = _coerce(hints[n], data[n], path)
    try:
        return cls(**kwargs)
    except SceneError as e:
        raise (e.under(prefix) if prefix else e) from None


def to_dict(obj: Any) -> dict:
    """A plain dict of a spec dataclass (None fields omitted: TOML has no null)."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if v is None:
            continue
        if dataclasses.is_dataclass(v):
            v = to_dict(v)
        elif isinstance(v, tuple) and v and dataclasses.is_dataclass(v[0]):
            v = [to_dict(x) for x in v]
        elif isinstance(v, tuple):
            v = list(v)
        out[f.name] = v
    return out


def loads(text: str, base_dir: str | os.PathLike | None = None) -> Scene:
    """Parse a scene from TOML text; relative ``cloud.path`` resolves against ``base_dir``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError("<toml>", "", f"is not valid TOML: {e}") from None
    data = migrate_render_block(data)
    cloud = data.get("cloud")
    if base_dir is not None and isinstance(cloud, dict) and isinstance(cloud.get("path"), str) and cloud["path"]:
        p = Path(cloud["path"])
        if not p.is_absolute():
            cloud["path"] = str((Path(base_dir) / p).resolve())
    return from_dict(Scene, data)


def load(path: str | os.PathLike) -> Scene:
    """Load a scene file."""
    path = Path(path)
    if not path.is_file():
        raise SceneError("<scene file>", str(path), "must be an existing .toml file")
    try:
        return loads(path.read_text(), base_dir=path.parent)
    except SceneError as e:
        if e.field == "<toml>":
            raise SceneError("<scene file>", str(path), e.allowed) from None
        raise
    except UnicodeDecodeError:
        raise SceneError("<scene file>", str(path), "is not a UTF-8 TOML text") from None


def dumps(scene: Scene) -> str:
    """The scene as TOML text (round-trips through :func:`loads`)."""
    return tomli_w.dumps(to_dict(scene))


def save(scene: Scene, path: str | os.PathLike) -> None:
    """Write the scene as TOML, atomically (temporary file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(dumps(scene))
    os.replace(tmp, path)


def with_overrides(scene: Scene, overrides: dict[str, Any]) -> Scene:
    """A copy of ``scene`` with dotted-path overrides, e.g. ``{"fastpath.epsilon": 0.1}``.

    Values are validated exactly as if they came from the file.
    """
    data = to_dict(scene)
    for key, value in overrides.items():
        parts = key.split(".")
        if parts[0] == "render" and len(parts) == 2 and parts[1] in LEGACY_RENDER:
            parts = list(LEGACY_RENDER[parts[1]])  # the former spelling, in the commands results recorded
        node = data
        for i, p in enumerate(parts[:-1]):
            if p.isdigit() and isinstance(node, list):
                if int(p) >= len(node):
                    where = ".".join(parts[:i]) or key
                    raise SceneError(key, value, f"index {p} out of range: {where} has {len(node)} entries "
                                                 f"(0 to {len(node) - 1})")
                node = node[int(p)]
            elif isinstance(node, dict) and p in node:
                node = node[p]
            else:
                raise SceneError(key, value, "unknown field path")
        last = parts[-1]
        if not isinstance(node, dict):
            raise SceneError(key, value, "unknown field path")
        if value is None:
            node.pop(last, None)
        else:
            node[last] = value
    return from_dict(Scene, data)


def _merge(base: dict, part: dict) -> dict:
    """``base`` with ``part``'s entries set, recursively into tables."""
    out = dict(base)
    for k, v in part.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def with_fragment(scene: Scene, name: str) -> Scene:
    """A copy of ``scene`` with the named fragment of ``scene/fragments/`` applied (e.g. 'ms-diffusion':
    :func:`scene.settings.fragment`), validated as if from the file."""
    return from_dict(Scene, _merge(to_dict(scene), fragment(name)))


def multiple_scattering_model(name: str) -> MultipleScatteringSettings:
    """The fast path's named multiple-scattering model (fragment ``ms-<name>``); 'none' is the paper's single
    scattering."""
    if name == "none":
        return MultipleScatteringSettings()
    return with_fragment(Scene(), f"ms-{name}").fastpath.multiple_scattering
