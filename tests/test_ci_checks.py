"""The CI's check on `dvc metrics show` fails on a missing, unreadable or empty metrics file."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]


def declared() -> list[str]:
    stages = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]
    return [
        next(iter(m)) if isinstance(m, dict) else m
        for s in stages.values()
        for m in s.get("metrics", [])
    ]


def check(shown: dict) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(REPO / ".ci" / "check_metrics.py")],
        input=json.dumps({"": {"data": shown}}),
        capture_output=True,
        text=True,
        cwd=REPO,
        check=False,
    )


def test_all_metrics_read_passes() -> None:
    res = check({p: {"data": {"x": 1}} for p in declared()})
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        (None, "not shown"),
        ({"error": {"type": "FileNotFoundError", "msg": "No such file"}}, "No such file"),
        ({"data": {}}, "empty"),
    ],
)
def test_a_missing_or_empty_metrics_file_fails(entry: dict | None, message: str) -> None:
    paths = declared()
    shown = {p: {"data": {"x": 1}} for p in paths}
    if entry is None:
        del shown[paths[3]]
    else:
        shown[paths[3]] = entry
    res = check(shown)
    assert res.returncode != 0 and f"{paths[3]}: {message}" in res.stderr
