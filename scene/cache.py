"""Where references and precomputed tables are kept: ``$TESTBED_CACHE`` if set, else ``cache/`` in the
current working directory (the CLI's ``--cache`` sets it)."""

from __future__ import annotations

import os
from pathlib import Path

def cache_dir(kind: str) -> Path:
    """The folder of one kind of cached data ('references', 'tables'), not created."""
    return Path(os.environ.get("TESTBED_CACHE") or Path.cwd() / "cache") / kind
