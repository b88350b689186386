"""The user's cache of derived inputs (built worlds, composed configs), keyed by content.

Entries live under ``$HEATFLEET_CACHE`` (default ``~/.cache/heatfleet``); a key always covers
heatfleet's own source (:func:`code_fingerprint`), so an upgrade or an edit misses the cache
instead of reading what older code made.
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent


def cache_root() -> Path:
    """The cache folder: ``$HEATFLEET_CACHE``, else ``~/.cache/heatfleet``."""
    return Path(os.environ.get("HEATFLEET_CACHE") or Path.home() / ".cache" / "heatfleet")


@functools.cache
def code_fingerprint() -> str:
    """SHA-256 of heatfleet's source files (their paths and bytes, in path order)."""
    h = hashlib.sha256()
    for path in sorted(PACKAGE.rglob("*.py")):
        h.update(path.relative_to(PACKAGE).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()
