"""Which results no longer match the scene their command makes today.

A result records the scene hash it was made from and the command that made it
(``provenance.command``). :func:`stale_results` re-resolves each command's scene
(the preset or file with its ``--set`` overrides and aliased flags, exactly as the
verb would) and compares the hashes: a result whose scene has changed since is
stale, and regenerating it is its own command.
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import scene


def command_of(data: dict) -> str | None:
    """The command line a result JSON records."""
    prov = data.get("provenance") if isinstance(data.get("provenance"), dict) else {}
    return data.get("command") or prov.get("command")


def scene_hashes_of_command(command: str, parser=None) -> list[str] | None:
    """The hashes of the scene ``command`` would render today, or None when the command names no scene (or no
    longer parses): the resolved scene's, and the same with the file's own ``[reference]`` block (a reference's
    ``--spp``, ``--integrator``, … became scene fields after results recorded hashes without them; the
    reference's own key records them), and last the resolved scene's physical hash (what a study that
    records only ``physical_hash`` was measured on)."""
    from dataclasses import replace

    from .presets import load_scene
    from .errors import UserError
    from .verbs.common import resolve
    argv = shlex.split(command)
    if argv[:3] != ["python", "-m", "experiments"]:
        return None
    if parser is None:
        from .cli import build_parser
        parser = build_parser()
    try:
        args = parser.parse_args(argv[3:])
    except SystemExit:
        return None
    if not isinstance(getattr(args, "scene", None), str):
        return None
    try:
        resolved = resolve(args)
        own = load_scene(args.scene).reference
    except (scene.SceneError, UserError):
        return None
    return [scene.scene_hash(resolved), scene.scene_hash(replace(resolved, reference=own)),
            scene.physical_hash(resolved)]


def stale_results(results: Path) -> list[dict]:
    """Every JSON under ``results`` whose recorded ``scene_hash`` (or, where it records only that,
    ``physical_hash``: a study measured against references) differs from its command's scene today:
    (path relative to ``results``, recorded hash, current hash, command)."""
    from .cli import build_parser
    parser = build_parser()
    out = []
    for p in sorted(results.rglob("*.json")):
        try:
            data = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if not isinstance(data, dict) or not command_of(data):
            continue
        key = "scene_hash" if "scene_hash" in data else "physical_hash" if "physical_hash" in data else None
        now = scene_hashes_of_command(command_of(data), parser) if key else None
        if now is None:
            continue
        current = now[2] if key == "physical_hash" else now[0]
        if data[key] not in (now[:2] if key == "scene_hash" else now[2:]):
            out.append({"path": str(p.relative_to(results)), "recorded": data[key], "current": current,
                        "command": command_of(data)})
    return out
