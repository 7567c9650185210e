"""Where references and precomputed tables are kept: ``$TESTBED_CACHE`` if set, else the repository's ``cache/``."""

from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def cache_dir(kind: str) -> Path:
    """The folder of one kind of cached data ('references', 'tables'), not created."""
    return Path(os.environ.get("TESTBED_CACHE", REPO / "cache")) / kind
