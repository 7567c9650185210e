"""``list``: list the preset scenes."""

from __future__ import annotations

from ..presets import preset_names


def run(args) -> int:
    for name in preset_names():
        print(name)
    return 0


def add_options(sp) -> None:
    pass
