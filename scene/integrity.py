"""Cache integrity shared by both renderers: content checksums, moving a damaged entry aside, a lock per key.

A cached artefact is written atomically (:mod:`scene.atomic`) with the SHA-256 of its bytes in a sidecar,
and verified when it is read: a mismatch, a file that does not parse or one made for another key is
reported on the ``testbed`` logger, moved into a ``corrupt/`` folder beside it (kept for inspection, never
read again) and made anew by the caller. A lock file per key serialises the processes that would make the
same entry: the second waits, then finds the first one's result.
"""

from __future__ import annotations

import fcntl
import json
import logging
import os
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator

from .atomic import write_json, write_via
from .hashing import file_digest

log = logging.getLogger("testbed")


def quarantine(paths: list[Path], reason: str) -> None:
    """Move the files of one damaged entry (those that exist) into ``corrupt/`` beside them, time-stamped,
    and report it once."""
    stamp = f"{time.strftime('%Y%m%dT%H%M%S')}-{os.getpid()}-{time.monotonic_ns()}"
    moved = []
    for path in map(Path, paths):
        if path.exists():
            dest = path.parent / "corrupt" / f"{path.name}.{stamp}"
            dest.parent.mkdir(parents=True, exist_ok=True)
            os.replace(path, dest)
            moved.append(dest)
    if moved:
        log.warning("%s: %s; moved to %s and made again", paths[0], reason, moved[0].parent)


def checksum_path(path: Path) -> Path:
    """The checksum sidecar of a cached file: ``<name>.sha256.json`` beside it."""
    return path.with_name(path.name + ".sha256.json")


def write_checked(path: Path, writer: Callable[[Path], None], meta: dict | None = None) -> Path:
    """Write ``path`` atomically through ``writer``, then its checksum sidecar (with ``meta``)."""
    write_via(path, writer)
    write_json(checksum_path(path), {"sha256": file_digest(path), **(meta or {})})
    return path


def read_checked(path: Path, reader: Callable[[Path], Any], meta: dict | None = None) -> Any | None:
    """``reader(path)`` when ``path`` matches its checksum sidecar (and the sidecar holds ``meta``);
    None when it is absent. A damaged or foreign entry is moved aside (with its sidecar) and None returned."""
    path = Path(path)
    if not path.is_file():
        return None
    problem = None
    try:
        side = json.loads(checksum_path(path).read_text())
        if any(side.get(k) != v for k, v in (meta or {}).items()):
            problem = "made for other settings"
        elif side.get("sha256") != file_digest(path):
            problem = "checksum mismatch"
        else:
            return reader(path)
    except FileNotFoundError:
        problem = "no checksum sidecar"
    except Exception as e:  # noqa: BLE001 - any failure to parse the sidecar or the file means a damaged entry
        problem = f"unreadable ({type(e).__name__}: {e})"
    quarantine([path, checksum_path(path)], problem)
    return None


def read_json(path: Path) -> Any | None:
    """A resumable run's JSON row: its content, or None when it is absent or does not parse (a damaged row is
    moved aside, so that the run makes it again)."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        quarantine([path], f"unreadable ({type(e).__name__}: {e})")
        return None


@contextmanager
def file_lock(path: Path, what: str) -> Iterator[None]:
    """Hold an exclusive lock on ``path`` (created if absent) for the block; report when it must wait."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            log.warning("waiting for another process that is making %s", what)
            fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)
