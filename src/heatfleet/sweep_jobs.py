"""The finished jobs of a Hydra multirun of one stage (``python -m heatfleet.sweep -m
stage=<stage> …``, README): each job folder holds the stage's ``reports/<folder>/evaluation.json``
and Hydra's ``.hydra/config.yaml`` and ``overrides.yaml``, which label it."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from heatfleet.errors import InputError
from heatfleet.io import read_yaml_mapping

SEED = "seed="
"""The override that names a job's seed (training seed, task stream: the repeat of a variant)."""
SHARED = ("stage=",)
"""Overrides every job of a stage's sweep has (not part of a variant's name)."""


@dataclass(frozen=True)
class Job:
    """One finished sweep job: its folder, its overrides, its config's section of the stage
    and its ``evaluation.json``."""

    folder: Path
    overrides: tuple[str, ...]
    section: dict[str, Any]
    results: dict[str, Any]

    @property
    def label(self) -> str:
        """Its overrides, or the job folder's name."""
        return " ".join(self.overrides) or self.folder.name


def collect_jobs(sweep_dir: str | Path, report: str, section: str, stage: str) -> list[Job]:
    """Every job under ``sweep_dir`` with a ``reports/<report>/evaluation.json`` (sorted by
    folder), with its config's ``section``.

    Raises:
        InputError: naming the folder when it holds no finished job of ``stage``, or a job whose
            Hydra files are missing or whose config lacks ``section``.
    """
    root = Path(sweep_dir)
    jobs = []
    for ev in sorted(root.rglob(f"reports/{report}/evaluation.json")):
        folder = ev.parents[2]
        hydra = folder / ".hydra"
        config = read_yaml_mapping(hydra / "config.yaml", "not a Hydra job folder")
        overrides_path = hydra / "overrides.yaml"
        if not overrides_path.is_file():
            raise InputError(overrides_path, "missing: not a Hydra job folder")
        overrides = yaml.safe_load(overrides_path.read_text()) or []
        if section not in config:
            raise InputError(hydra / "config.yaml", f"has no {section} section")
        results = json.loads(ev.read_text())
        jobs.append(Job(folder, tuple(str(o) for o in overrides), config[section], results))
    if not jobs:
        raise InputError(root, f"no finished {stage} job (no reports/{report}/evaluation.json)")
    return jobs


def variant(job: Job) -> str:
    """A job's overrides but its seed and the stage (``default`` when it has no other): the
    jobs of one variant differ in their seed only."""
    rest = [o for o in job.overrides if not o.startswith((SEED, *SHARED))]
    return " ".join(rest) or "default"


def spread(values: list[float]) -> dict[str, float]:
    """``mean``, sample standard deviation ``sd`` (0 for one value), ``min``, ``max`` and
    ``n`` of a variant's values over its seeds."""
    v = np.asarray(values, dtype=np.float64)
    sd = float(v.std(ddof=1)) if v.size > 1 else 0.0
    return {"mean": float(v.mean()), "sd": sd, "min": float(v.min()), "max": float(v.max()),
            "n": int(v.size)}  # fmt: skip


def spread_cell(s: dict[str, float], varies: bool = True) -> str:
    """``mean ± sd [min – max]`` of :func:`spread` (the mean alone for one value, or when the
    figure does not vary with the seed: ``varies`` False)."""
    if not varies or s["n"] == 1:
        return f"{s['mean']:.3f}"
    return f"{s['mean']:.3f} ± {s['sd']:.3f} [{s['min']:.3f} – {s['max']:.3f}]"
