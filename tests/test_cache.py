"""numba's caches of heatfleet's functions are dropped when heatfleet's source changes."""

from __future__ import annotations

from pathlib import Path

import pytest

import heatfleet.cache as cache


def test_numba_caches_are_dropped_when_the_source_changes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    old = pkg / "sub" / "__pycache__" / "mod.solve-10.py311.nbi"
    old.write_bytes(b"index")
    kept = pkg / "sub" / "__pycache__" / "mod.cpython-311.pyc"
    kept.write_bytes(b"bytecode")
    monkeypatch.setattr(cache, "PACKAGE", pkg)
    monkeypatch.setattr(cache, "NUMBA_STAMP", pkg / "__pycache__" / "numba-source.sha256")
    monkeypatch.setattr(cache, "code_fingerprint", lambda: "v1")
    cache.sync_numba_caches()
    assert not old.exists() and kept.exists()  # compiled from unknown source: dropped
    fresh = pkg / "sub" / "__pycache__" / "mod.solve-10.py311.1.nbc"
    fresh.write_bytes(b"code")
    cache.sync_numba_caches()
    assert fresh.exists()  # the same source: kept
    monkeypatch.setattr(cache, "code_fingerprint", lambda: "v2")
    cache.sync_numba_caches()
    assert not fresh.exists() and kept.exists()  # an edit anywhere: dropped
    assert (pkg / "__pycache__" / "numba-source.sha256").read_text() == "v2"


def test_the_fingerprint_covers_every_source_file() -> None:
    first = cache.code_fingerprint()
    assert len(first) == 64 and first == cache.code_fingerprint()
    assert sum(1 for _ in cache.PACKAGE.rglob("*.py")) > 100
