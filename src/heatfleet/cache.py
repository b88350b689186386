"""The user's cache of derived inputs (built worlds, composed configs), keyed by content, and
the freshness of numba's caches of heatfleet's own functions.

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


NUMBA_STAMP = PACKAGE / "__pycache__" / "numba-source.sha256"
"""The source fingerprint numba's caches beside heatfleet's modules were compiled from."""


def sync_numba_caches() -> None:
    """Drop numba's on-disk caches of heatfleet's functions when heatfleet's source changed
    since they were written (at import, before anything compiles). numba keys a cached function
    by its own file alone, so a function that inlines another module's (the fields' solver,
    the planning kernel's updates) would keep the old code after only that module is edited.
    A package that cannot be written to (an installed wheel) is left as it is."""
    fingerprint = code_fingerprint()
    try:
        if NUMBA_STAMP.read_text() == fingerprint:
            return
    except OSError:
        pass
    try:
        for path in PACKAGE.rglob("__pycache__/*.nb[ic]"):
            path.unlink(missing_ok=True)
        NUMBA_STAMP.parent.mkdir(exist_ok=True)
        tmp = NUMBA_STAMP.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(fingerprint)
        os.replace(tmp, NUMBA_STAMP)
    except OSError:
        return

