"""The integration tests' shared fixture: the tiny DAG, run once through DVC."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.integration import tiny_run


@pytest.fixture(scope="session")
def tiny_dvc() -> Path:
    """The tiny DAG as a user runs it (``.ci/tiny``: ``dvc exp run -S profile=tiny`` in a
    standalone copy of the working tree with no ``../shared`` beside it, then the dvc status,
    metrics and plots checks). Returns the copy's folder (tests only read its outputs).

    One run for the whole pytest invocation, started in the background when the tests were
    collected (:mod:`tests.integration.tiny_run`); the tests that use it are collected last and
    wait here for it to end."""
    return tiny_run.wait()
