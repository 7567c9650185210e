"""Preset scenes shipped in ``experiments/scenes/`` and how a SCENE argument resolves."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import scene

from .errors import UserError

SCENES_DIR = Path(str(resources.files("experiments") / "scenes"))


def preset_names() -> list[str]:
    return sorted(p.stem for p in SCENES_DIR.glob("*.toml"))


def scene_path(name_or_path: str) -> Path:
    """A preset name (``fig5``) or a path to a TOML file."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise UserError(f"scene file {p} {'is not a file' if p.exists() else 'does not exist'}")
        return p
    preset = SCENES_DIR / f"{name_or_path}.toml"
    if not preset.is_file():
        raise UserError(f"unknown scene {name_or_path!r}: give a .toml path or one of {', '.join(preset_names())}")
    return preset


def load_scene(name_or_path: str) -> scene.Scene:
    return scene.load(scene_path(name_or_path))
