"""Fail unless `dvc metrics show --json` (on stdin) has every metrics file of dvc.yaml, read
without error and non-empty (DVC itself exits 0 when a metrics file is missing)."""

import json
import sys
from pathlib import Path

import yaml

stages = yaml.safe_load(Path("dvc.yaml").read_text())["stages"]
declared = sorted(
    next(iter(m)) if isinstance(m, dict) else m
    for spec in stages.values()
    for m in spec.get("metrics", [])
)
shown = json.load(sys.stdin).get("", {}).get("data", {})
bad = []
for path in declared:
    entry = shown.get(path)
    if entry is None:
        bad.append(f"{path}: not shown")
    elif "error" in entry:
        bad.append(f"{path}: {entry['error'].get('msg', entry['error'])}")
    elif not entry.get("data"):
        bad.append(f"{path}: empty")
if bad:
    sys.exit("dvc metrics show: " + "; ".join(bad))
print(f"dvc metrics show: {len(declared)} metrics files, all read")
