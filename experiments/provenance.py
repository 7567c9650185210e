"""What every result sidecar records: machine, versions, git commit, command."""

from __future__ import annotations

import platform
import shlex
import subprocess
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

PACKAGES = ("numpy", "scipy", "mitsuba", "drjit", "moderngl", "glcontext", "OpenEXR", "colour-science",
            "matplotlib")


OUTPUTS = ("results", "tests/references")
"""Folders of the testbed's outputs: a change there is a result rewritten, not a change to the code that made
it, so it does not make the commit '+dirty' (a verb that regenerates tracked results would otherwise record
its own outputs as uncommitted changes)."""


def git_commit() -> str:
    """HEAD's commit id, with '+dirty' when tracked files outside :data:`OUTPUTS` have uncommitted changes;
    'unknown' outside git."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".",
                                *(f":(exclude){d}" for d in OUTPUTS)], cwd=REPO,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return head.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for p in PACKAGES:
        try:
            out[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            out[p] = "absent"
    return out


def machine() -> dict[str, str | int]:
    import os
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"host": platform.node(), "os": platform.platform(), "cpu": cpu, "cores": os.cpu_count() or 0}


def command_line(command: list[str] | None = None) -> str:
    """This run's command line (``command``: the one given instead) as ``python -m experiments ...``."""
    return shlex.join(command if command is not None else ["python", "-m", "experiments", *sys.argv[1:]])


def provenance(command: list[str] | None = None) -> dict:
    """The provenance block of a result sidecar."""
    return {
        "command": command_line(command),
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "git_commit": git_commit(),
        "versions": versions(),
        "machine": machine(),
    }
